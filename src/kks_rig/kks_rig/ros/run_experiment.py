"""Run a complete virtual experiment: the whole graph as separate processes.

``ros2 run kks_rig run_experiment [--activity deep_knee_bend] [--specimen ps_tka] ...``

Starts the solver, one controller per actuated channel, the Optotrak camera
and the experiment node (which starts the recorder), each with ``ros2 run``
in its own process group; sends one RunActivity goal; prints the summary and
the bag's path; and stops every process it started, also on Ctrl-C or
SIGTERM. This is what a launch file would do, written out because the launch
package is not available here. ``--rig composed`` runs the solver and the
controllers in one process (``kks_rig composed_rig``) instead: same nodes,
same lockstep, same results, less DDS traffic.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

CONTROLLED = ("hip_is", "quadriceps", "ankle_flexion", "ankle_ie", "ankle_ml")


class Process:
    def __init__(self, name: str, argv: list[str], log_dir: Path):
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        self._log = open(self.log_path, "wb")
        self.popen = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                      start_new_session=True)

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_for(self, text: str, timeout_s: float, count: int = 1) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.output().count(text) >= count:
                return
            if self.popen.poll() is not None:
                raise RuntimeError(f"{self.name} exited with {self.popen.returncode} before it was ready; "
                                   f"last lines of {self.log_path}:\n" + "\n".join(self.output().splitlines()[-15:]))
            time.sleep(0.05)
        raise RuntimeError(f"{self.name} not ready after {timeout_s:.0f} s; see {self.log_path}")

    def stop(self, timeout_s: float = 10.0) -> None:
        if self.popen.poll() is None:
            for sig, wait in ((signal.SIGINT, timeout_s), (signal.SIGKILL, 5.0)):
                try:
                    os.killpg(self.popen.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.popen.wait(timeout=wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
        self._log.close()


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="ros2 run kks_rig run_experiment", description=__doc__.split("\n\n")[0])
    parser.add_argument("--activity", default="deep_knee_bend", help="bundled activity name or profile path")
    parser.add_argument("--specimen", default="ps_tka", help="bundled specimen name or directory")
    parser.add_argument("--cycles", type=int, default=1)
    parser.add_argument("--seed", type=int, default=1, help="seed of every random draw (camera noise)")
    parser.add_argument("--bag", default="", help="output bag directory (default bags/<activity>_<time>)")
    parser.add_argument("--no-record", action="store_true", help="do not record a bag")
    parser.add_argument("--mode", default="lockstep", choices=["lockstep", "free_running"])
    parser.add_argument("--rig", default="distributed", choices=["distributed", "composed"],
                        help="solver and controllers as separate processes (default) or composed in one")
    parser.add_argument("--record-topics", nargs="+", default=None, help="topics to record (default: all of the run)")
    parser.add_argument("--compare-with", default="auto",
                        help="reference bag to compare the run with ('auto': bags/reference/<specimen>_<activity>; 'none')")
    parser.add_argument("--controller-config", default="",
                        help="controller YAML for every controller (default kks_rig/config/controllers.yaml)")
    parser.add_argument("--rig-config", default="",
                        help="rig YAML the solver runs (default knee_solver/config/kks_rig.yaml)")
    parser.add_argument("--timeout-s", type=float, default=1800.0, help="wall-time limit of the whole run")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.signals import SignalHandlerOptions

    from knee_msgs.action import RunActivity

    bag = Path(args.bag) if args.bag else Path("bags") / f"{Path(args.activity).stem}_{time.strftime('%Y%m%d-%H%M%S')}"
    log_dir = Path(str(bag) + ".logs")
    log_dir.mkdir(parents=True, exist_ok=True)
    processes: list[Process] = []

    def stop_all(*_):
        for proc in reversed(processes):
            proc.stop()

    def on_signal(signum, _frame):
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, on_signal)
    ros_args = ["--ros-args", "-p", f"specimen:={args.specimen}"]
    # Ctrl-C is ours: rclpy's own SIGINT handler would shut the context down under a
    # spin that is still running, which then fails ("failed to create timer") instead
    # of raising KeyboardInterrupt, and the run exited 1 with the rig half stopped.
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("run_experiment")
    try:
        print(f"kneesim: starting the rig (logs in {log_dir}/)", flush=True)
        controller_args = ["-p", f"config_path:={args.controller_config}"] if args.controller_config else []
        rig_args = ["-p", f"rig_config:={Path(args.rig_config).resolve()}"] if args.rig_config else []
        if args.rig == "composed":
            # solver and controllers in one process (kks_rig composed_rig): same nodes, same lockstep
            solver = Process("rig", ["ros2", "run", "kks_rig", "composed_rig", *ros_args, "-p", f"mode:={args.mode}",
                                     *rig_args, *controller_args], log_dir)
            processes.append(solver)
        else:
            solver = Process("solver", ["ros2", "run", "knee_solver", "solver_node", *ros_args,
                                        "-p", f"mode:={args.mode}", *rig_args], log_dir)
            processes.append(solver)
            for channel in CONTROLLED:
                processes.append(Process(f"{channel}_controller", ["ros2", "run", "kks_rig", f"{channel}_controller",
                                                                   *(["--ros-args", *controller_args]
                                                                     if controller_args else [])], log_dir))
        processes.append(Process("optotrak", ["ros2", "run", "kks_rig", "optotrak_node", *ros_args,
                                              "-p", f"seed:={args.seed}"], log_dir))
        experiment_args = [*ros_args, "-p", f"bag_dir:={bag.parent}", *controller_args, *rig_args]
        if Path(args.activity).suffix:
            # the profile the operator named on this command line is on the experiment node's
            # activity path (the node refuses files outside it, from any other sender)
            here = Path.cwd()
            experiment_args += ["-p", f"activity_path:={here}{os.pathsep}{Path(args.activity).resolve().parent}"]
        if args.record_topics:
            experiment_args += ["-p", "record_topics:=[" + ",".join(f"'{t}'" for t in args.record_topics) + "]"]
        experiment = Process("experiment", ["ros2", "run", "kks_rig", "experiment_node", *experiment_args], log_dir)
        processes.append(experiment)
        solver.wait_for("loaded", timeout_s=900)
        if args.rig == "composed":
            solver.wait_for("joined lockstep", timeout_s=120, count=len(CONTROLLED))
        else:
            for proc in processes[1:1 + len(CONTROLLED)]:
                proc.wait_for("joined lockstep", timeout_s=120)
        experiment.wait_for("ready", timeout_s=120)

        client = ActionClient(node, RunActivity, "/experiment/run_activity")
        if not client.wait_for_server(timeout_sec=60.0):
            raise RuntimeError("/experiment/run_activity did not appear")
        goal = RunActivity.Goal(activity=args.activity, cycles=args.cycles, record=not args.no_record,
                                bag_path=str(bag), seed=args.seed)
        last_line = [0.0]

        def feedback_callback(feedback_msg):
            fb = feedback_msg.feedback
            if time.monotonic() - last_line[0] > 1.0:
                last_line[0] = time.monotonic()
                print(f"  t = {fb.sim_time_s:6.2f} s  {fb.phase:<8} cycle {fb.cycle}  "
                      f"flexion {math.degrees(fb.flexion_rad):6.1f} deg", flush=True)

        wall0 = time.monotonic()
        send = client.send_goal_async(goal, feedback_callback=feedback_callback)
        rclpy.spin_until_future_complete(node, send, timeout_sec=60.0)
        handle = send.result()
        if handle is None or not handle.accepted:
            raise RuntimeError("the experiment node rejected the goal")
        result_future = handle.get_result_async()
        deadline = time.monotonic() + args.timeout_s
        while not result_future.done():
            rclpy.spin_once(node, timeout_sec=0.1)
            if time.monotonic() > deadline:
                handle.cancel_goal_async()
                raise RuntimeError(f"run did not finish within {args.timeout_s:.0f} s")
            for proc in processes:
                if proc.popen.poll() is not None:
                    raise RuntimeError(f"{proc.name} died during the run; see {proc.log_path}")
        result = result_future.result().result
        wall = time.monotonic() - wall0
        print_summary(result, wall)
        if result.success and result.bag_path:
            compare_with_reference(Path(result.bag_path), args)
        return 0 if result.success else 1
    except KeyboardInterrupt:
        print("\nkneesim: interrupted; stopping the rig", file=sys.stderr)
        return 130
    except RuntimeError as exc:
        print(f"kneesim: {exc}", file=sys.stderr)
        return 1
    finally:
        stop_all()
        node.destroy_node()
        rclpy.try_shutdown()


def print_summary(result, wall_s: float) -> None:
    print()
    print(f"run: {'complete' if result.success else 'FAILED'} ({result.message})")
    print(f"  flexion range reached     {math.degrees(result.flexion_min_rad):6.1f} to "
          f"{math.degrees(result.flexion_max_rad):6.1f} deg")
    print(f"  peak quadriceps load      {result.peak_quadriceps_load_n:8.1f} N")
    flexion = {item.name: item.value for item in result.tracking_rms if item.name.startswith("knee_flexion")}
    if flexion:
        print(f"  knee flexion vs target      {math.degrees(flexion['knee_flexion']):6.2f} deg RMS, "
              f"{math.degrees(flexion['knee_flexion_max']):.2f} deg max (run phase)")
    print("  controller tracking RMS (run phase):")
    for item in result.tracking_rms:
        if item.name.startswith("knee_flexion"):
            continue
        value, unit = item.value, item.unit
        if unit == "m":
            value, unit = value * 1e3, "mm"
        print(f"    {item.name:<14} {value:10.3f} {unit}")
    print(f"  real-time factor          {result.real_time_factor:8.2f} (simulated s per wall s, run phase)")
    print(f"  wall time                 {wall_s:8.1f} s")
    if result.bag_path:
        print(f"  bag                       {result.bag_path}")


def reference_bag_path(specimen: str, activity: str) -> Path:
    """bags/reference/<specimen>_<activity> of this checkout."""
    return Path("bags") / "reference" / f"{Path(specimen).name}_{Path(activity).stem}"


def compare_with_reference(bag: Path, args) -> None:
    """Print the Table 7.1-style comparison of the fresh run with the reference experiment."""
    if args.compare_with == "none":
        return
    reference = reference_bag_path(args.specimen, args.activity) if args.compare_with == "auto" else Path(args.compare_with)
    if not (reference / "metadata.yaml").is_file():
        print(f"\n(no reference bag at {reference}; scripts/make_reference_bags.sh makes them)")
        return
    from knee_bags.core.compare import ComparisonError, compare_bags, format_table
    from knee_bags.core.bagio import BagError, BagReader
    # a rig reference is measured by the virtual camera; an imported measurement (e.g. in
    # vivo fluoroscopy, bags/reference/real/) carries /experiment/kinematics
    measured = "/optotrak/kinematics"
    try:
        if measured not in BagReader(reference).topics:
            measured = "/experiment/kinematics"
        table = compare_bags([bag], [reference], model_kinematics_topic="/knee/kinematics",
                             experiment_kinematics_topic=measured)
    except (ComparisonError, BagError) as exc:
        print(f"\ncomparison with {reference} failed: {exc}")
        return
    how = "measured by the camera" if measured == "/optotrak/kinematics" else "imported measurement"
    print(f"\nmodel (this run, ground-truth kinematics) vs experiment ({reference}, {how}):")
    print(format_table(table))


if __name__ == "__main__":
    sys.exit(main())
