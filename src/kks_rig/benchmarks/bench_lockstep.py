"""The floor of the lockstep protocol: one tick's round trip to N controller processes, no physics.

    python src/kks_rig/benchmarks/bench_lockstep.py [--controllers 1 5] [--ticks 1000] [--repeats 2]

A "solver" process publishes a ``RigState`` (seven ``ActuatorState`` entries,
as the solver node does) and publishes the next tick as soon as each of N
"controller" processes has answered with an ``ActuatorCommand`` for this
tick; each controller picks its channel out of the state and answers at once.
Nothing else runs: no integration, no camera, no recorder. The time per tick
is therefore the least any lockstep run with N separate controller processes
can take on this machine, and ``control period / that time`` the highest
real-time factor such a run can reach (issue 4 asks 5x with five controllers
at the 5 ms tick). For comparison, the same N controller nodes are also run
on one executor in one process (a component container's layout).

Each configuration is measured with the project's Fast DDS profile
(``config/fastdds_profiles.xml``: Fast DDS's built-in transports, shared
memory and UDPv4) and with UDPv4 alone, alternately, ``--repeats`` times,
since this machine is shared and its speed drifts within minutes: read the
ratios of one run. Needs the environment of ``scripts/env.sh``.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHANNELS = ("hip_is", "quadriceps", "ankle_flexion", "ankle_ie", "ankle_ml", "ankle_vv", "hip_flexion")
CONTROL_PERIOD_S = 0.005
#: Ticks run before timing starts (discovery settled, caches warm).
WARMUP_TICKS = 100
#: The project's service reply profile, with participants on UDPv4 only (no shared memory).
UDP_ONLY_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
<transport_descriptors><transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type>
</transport_descriptor></transport_descriptors>
<participant profile_name="udp_only" is_default_profile="true"><rtps>
<userTransports><transport_id>udp</transport_id></userTransports><useBuiltinTransports>false</useBuiltinTransports>
</rtps></participant>
<publisher profile_name="service"><qos><reliability><max_blocking_time><sec>5</sec></max_blocking_time>
</reliability></qos></publisher></profiles></dds>
"""


def _qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=100)


def run_controllers(prefix: str, channels: list[str]) -> None:
    """One controller node per channel, all on one executor in this process."""
    import rclpy
    from knee_msgs.msg import ActuatorCommand, RigState
    from rclpy.node import Node
    from knee_solver.ros.spin import lockstep_executor, spin_until_shutdown

    rclpy.init()
    executor = lockstep_executor()
    nodes = []
    for channel in channels:
        node = Node(f"bench_controller_{channel}")
        pub = node.create_publisher(ActuatorCommand, f"{prefix}/command", _qos())

        def answer(msg: RigState, channel=channel, pub=pub) -> None:
            state = next(a for a in msg.actuators if a.name == channel)
            pub.publish(ActuatorCommand(name=channel, tick=msg.tick, mode=state.mode, command=0.5 * state.load,
                                        setpoint=0.0))

        node.create_subscription(RigState, f"{prefix}/state", answer, _qos())
        executor.add_node(node)
        nodes.append(node)
    try:
        spin_until_shutdown(executor)
    except KeyboardInterrupt:
        pass
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        rclpy.try_shutdown()


def run_solver(prefix: str, n_controllers: int, ticks: int) -> None:
    """Runs ``WARMUP_TICKS + ticks`` ticks; prints ``<mean s per tick> <p90 s per tick>``."""
    import rclpy
    from knee_msgs.msg import ActuatorCommand, ActuatorState, RigState
    from rclpy.node import Node
    from knee_solver.ros.spin import lockstep_executor

    rclpy.init()
    node = Node("bench_solver")
    pub = node.create_publisher(RigState, f"{prefix}/state", _qos())
    st = {"tick": 0, "answered": set(), "t_tick": 0.0, "t0": 0.0, "done": False}
    durations: list[float] = []

    def send() -> None:
        msg = RigState(tick=st["tick"], control_period_s=CONTROL_PERIOD_S, run_state=RigState.RUN_RUNNING)
        for name in CHANNELS:
            msg.actuators.append(ActuatorState(name=name, mode=ActuatorState.MODE_LOAD, load=1.0, position=0.01))
        pub.publish(msg)

    def on_command(msg: ActuatorCommand) -> None:
        if msg.tick != st["tick"] or st["done"]:
            return
        st["answered"].add(msg.name)
        if len(st["answered"]) < n_controllers:
            return
        now = time.perf_counter()
        if st["tick"] == WARMUP_TICKS:
            st["t0"] = now
        elif st["tick"] > WARMUP_TICKS:
            durations.append(now - st["t_tick"])
        st["t_tick"] = now
        st["answered"] = set()
        st["tick"] += 1
        if st["tick"] > WARMUP_TICKS + ticks:
            st["done"] = True
            durations.sort()
            print(f"{(now - st['t0']) / ticks:.9f} {durations[int(0.9 * len(durations))]:.9f}", flush=True)
            return
        send()

    node.create_subscription(ActuatorCommand, f"{prefix}/command", on_command, _qos())
    last = {"tick": -1}

    def resend() -> None:
        # a tick sent before every controller's reader had matched is lost: send it again
        if last["tick"] == st["tick"] and not st["done"]:
            send()
        last["tick"] = st["tick"]

    deadline = time.monotonic() + 60.0
    while (pub.get_subscription_count() < n_controllers
           or node.count_publishers(f"{prefix}/command") < n_controllers):
        if time.monotonic() > deadline:
            raise SystemExit("bench_lockstep: the controllers did not match within 60 s")
        time.sleep(0.02)
    node.create_timer(0.2, resend)
    executor = lockstep_executor()
    executor.add_node(node)
    send()
    while not st["done"]:
        executor.spin_once(timeout_sec=0.1)
    executor.remove_node(node)
    node.destroy_node()
    rclpy.try_shutdown()


def measure(n_controllers: int, ticks: int, env: dict, *, one_process: bool = False) -> tuple[float, float]:
    prefix = f"/bench_lockstep_{os.getpid()}_{time.monotonic_ns()}"
    me = [sys.executable, str(Path(__file__).resolve())]
    groups = [CHANNELS[:n_controllers]] if one_process else [[c] for c in CHANNELS[:n_controllers]]
    controllers = [subprocess.Popen(me + ["--role", "controllers", "--prefix", prefix, "--channels", *group], env=env,
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                   for group in groups]
    try:
        solver = subprocess.run(me + ["--role", "solver", "--prefix", prefix, "--n", str(n_controllers),
                                      "--ticks", str(ticks)], env=env, capture_output=True, text=True,
                                stdin=subprocess.DEVNULL, timeout=600)
    finally:
        for p in controllers:
            p.send_signal(signal.SIGINT)
        for p in controllers:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    if solver.returncode != 0 or not solver.stdout.strip():
        raise SystemExit(f"bench_lockstep: solver failed (exit {solver.returncode}):\n{solver.stderr[-3000:]}")
    mean_s, p90_s = map(float, solver.stdout.split()[-2:])
    return mean_s, p90_s


def _form(n: int, one_process: bool) -> str:
    if one_process:
        return f"{n} nodes in one process"
    return f"{n} process{'es' if n > 1 else ''}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", type=int, nargs="+", default=[1, 5])
    parser.add_argument("--ticks", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--role", choices=("controllers", "solver"), help=argparse.SUPPRESS)
    parser.add_argument("--prefix", help=argparse.SUPPRESS)
    parser.add_argument("--channels", nargs="+", help=argparse.SUPPRESS)
    parser.add_argument("--n", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "controllers":
        run_controllers(args.prefix, args.channels)
        return 0
    if args.role == "solver":
        run_solver(args.prefix, args.n, args.ticks)
        return 0
    if any(not 1 <= n <= len(CHANNELS) for n in args.controllers):
        parser.error(f"--controllers: each between 1 and {len(CHANNELS)}")
    project = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")
    if not project:
        raise SystemExit("bench_lockstep: FASTRTPS_DEFAULT_PROFILES_FILE is not set; source scripts/env.sh")
    with tempfile.TemporaryDirectory(prefix="bench_lockstep_") as tmp:
        udp_only = Path(tmp) / "udp_only.xml"
        udp_only.write_text(UDP_ONLY_PROFILE)
        profiles = {"SHM+UDP (project)": project, "UDPv4 only": str(udp_only)}
        configs = [(n, label, path, False) for n in args.controllers for label, path in profiles.items()]
        configs += [(n, "SHM+UDP (project)", project, True) for n in args.controllers if n > 1]
        results: dict[tuple[int, bool, str], list[tuple[float, float]]] = {}
        for i in range(args.repeats):
            for n, label, path, one_process in configs:
                env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=path)
                mean_s, p90_s = measure(n, args.ticks, env, one_process=one_process)
                results.setdefault((n, one_process, label), []).append((mean_s, p90_s))
                print(f"  run {i + 1}/{args.repeats}  {_form(n, one_process):<22} {label:<18} "
                      f"{mean_s * 1e3:6.3f} ms/tick  p90 {p90_s * 1e3:6.3f} ms", flush=True)
    print()
    print(f"lockstep round trip, no physics, {args.ticks} ticks per run, {args.repeats} run(s) each")
    print(f"{'controllers':<22} {'transport':<18} {'ms/tick median':>14} {'p90 ms':>7} {'RTF ceiling':>11}")
    for (n, one_process, label), rs in sorted(results.items()):
        mean_s = statistics.median(r[0] for r in rs)
        p90_s = statistics.median(r[1] for r in rs)
        print(f"{_form(n, one_process):<22} {label:<18} {mean_s * 1e3:14.3f} {p90_s * 1e3:7.3f} "
              f"{CONTROL_PERIOD_S / mean_s:11.2f}")
    print(f"RTF ceiling = {CONTROL_PERIOD_S * 1e3:.0f} ms control period / time per tick "
          f"(issue 4 target: 5x with five controllers, physics included)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
