"""The rig operator: runs activities on the virtual KKS as an action.

Action
    /experiment/run_activity (knee_msgs/action/RunActivity): home, preload and
    settle, run N cycles, return; feedback with phase, cycle and flexion;
    cancel holds the rig.
Publishes
    /kks/setpoint_schedule (knee_msgs/ActuatorSchedule): the activity's
        setpoint schedule of every channel in one message, each change stamped
        with the simulation time it starts, sent before the run so every
        controller replays it exactly.
Subscribes (through its companion node ``experiment_monitor``)
    /kks/rig_state (knee_msgs/RigState), /knee/kinematics (knee_msgs/KneeKinematics).
    The rig state's liveliness (``knee_solver.ros.liveliness``) tells it within a second
    that the solver is gone: a goal then aborts naming the solver, and the bag is closed.
Calls
    /kks/set_run_state (knee_msgs/SetRunState): resume at the start, hold at the end.
Starts (when the goal asks to record)
    ``ros2 run knee_bags recorder`` as a child process, with the run's
    provenance (specimen, rig, activity, controller and camera configuration,
    mesh hashes, seed, software revision) so the bag can re-run the run.

The activity itself (waveforms, phases, schedules) is kks_rig.core.activity;
the statistics of the summary are kks_rig.core.run_monitor.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import rclpy
import yaml
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from knee_msgs.action import RunActivity
from knee_msgs.msg import ActuatorSetpoint, ActuatorState, KneeKinematics, NamedValue, RigState, ActuatorSchedule
from knee_msgs.srv import SetRunState
from knee_solver.revision import git_revision
from knee_solver.ros.liveliness import LEASE_S, LivelinessWatch, with_liveliness
from knee_solver.ros.spin import lockstep_executor, spin_until_shutdown

from ..core.activity import ActivityError, activity_path_problem, load_activity
from ..core.flexion_loop import (TARGET_NAME, FlexionLoopConfigError, load_flexion_loop_gains,
                                 measured_knee_flexion_from_encoders)
from ..core.run_monitor import RunMonitor
from .controller_node import LOCKSTEP_QOS, SCHEDULE_QOS

STATE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                       history=HistoryPolicy.KEEP_LAST, depth=50)
RECORD_TOPICS = ("/clock", "/kks/rig_state", "/kks/actuator_command", "/kks/setpoint", "/kks/setpoint_schedule",
                 "/knee/kinematics",
                 "/knee/body_states", "/knee/ligaments", "/knee/contact", "/knee/solver_status",
                 "/optotrak/frame", "/optotrak/kinematics")
UNITS = {"hip_is": "N", "ankle_ml": "N", "quadriceps": "m"}


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _time_msg(t_s: float):
    from builtin_interfaces.msg import Time
    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _quadriceps_moment_arm_m(profile) -> float:
    """Moment arm of the profile's flexion feedforward on the quadriceps channel (0 if none)."""
    from ..core.activity import FlexionFeedforward, Scaled
    channel = profile.channels.get("quadriceps")
    wave = channel.waveform if channel is not None else None
    while isinstance(wave, Scaled):
        wave = wave.inner
    return wave.moment_arm_m if isinstance(wave, FlexionFeedforward) else 0.0


class ExperimentNode(Node):
    """Runs activity profiles through the controllers, like the rig's operator."""

    def __init__(self):
        super().__init__("experiment")
        d = self.declare_parameter
        d("specimen", "ps_tka", ParameterDescriptor(
            description="Specimen the solver runs (for the bag's provenance)", read_only=True))
        d("rig_config", "", ParameterDescriptor(description="Rig YAML the solver runs (provenance)", read_only=True))
        d("bag_dir", "bags", ParameterDescriptor(description="Directory for recorded runs", read_only=True))
        d("record_topics", list(RECORD_TOPICS), ParameterDescriptor(
            description="Topics the recorder records when a goal asks to record", read_only=True))
        d("controller_config", "", ParameterDescriptor(
            description="Controller YAML the quadriceps controller runs (its flexion_loop section; "
                        "empty = kks_rig/config/controllers.yaml)", read_only=True))
        d("activity_path", "", ParameterDescriptor(
            description="Directories (separated by the OS path separator) whose .yaml/.csv activity files a goal "
                        "may name; bundled names are always allowed; empty = the node's working directory",
            read_only=True))
        d("feedback_period_s", 0.2, ParameterDescriptor(description="Wall time between feedback messages [s]",
                                                        read_only=True))
        self.specimen = self.get_parameter("specimen").value
        self.rig_config = self.get_parameter("rig_config").value
        self.bag_dir = Path(self.get_parameter("bag_dir").value)
        self.feedback_period_s = float(self.get_parameter("feedback_period_s").value)
        self.activity_dirs = [p for p in str(self.get_parameter("activity_path").value).split(os.pathsep) if p] \
            or [os.getcwd()]
        self.record_topics = tuple(self.get_parameter("record_topics").value)
        # the flexion the rig measures needs the mounting flexion of the controllers' file
        self.flexion_at_mounting_rad = load_flexion_loop_gains(
            self.get_parameter("controller_config").value or None).flexion_at_mounting_rad

        group = ReentrantCallbackGroup()
        self.lock = threading.Lock()
        # set by the /kks/rig_state callback when the run's end time has come or the rig
        # faulted: the goal's loop sleeps on it instead of polling every tick
        self.run_over = threading.Event()
        self.run_end_s = math.inf
        self.latest_rig: RigState | None = None
        self.latest_kinematics: KneeKinematics | None = None
        self.monitor: RunMonitor | None = None
        self.profile = None
        self.t_start_s = math.nan
        self.last_monitored_tick = -1
        self.last_kinematics_s = -math.inf

        self.schedule_pub = self.create_publisher(ActuatorSchedule, "/kks/setpoint_schedule", SCHEDULE_QOS)
        # The two tick-rate topics (400 messages per simulated second) are taken by a node of
        # their own that main() spins on the C++ events executor in a thread of its own: on
        # the multi-threaded executor the action needs, they cost this node 40 % of a core.
        self.monitor_node = Node(f"{self.get_name()}_monitor")
        self.solver_watch = LivelinessWatch()
        self.monitor_node.create_subscription(
            RigState, "/kks/rig_state", self.rig_state_callback, with_liveliness(LOCKSTEP_QOS),
            event_callbacks=SubscriptionEventCallbacks(liveliness=self.solver_liveliness_callback))
        self.monitor_node.create_subscription(KneeKinematics, "/knee/kinematics", self.kinematics_callback,
                                              STATE_QOS)
        self.run_state_client = self.create_client(SetRunState, "/kks/set_run_state", callback_group=group)
        self.action_server = ActionServer(self, RunActivity, "/experiment/run_activity",
                                          execute_callback=self.execute_callback, goal_callback=self.goal_callback,
                                          cancel_callback=self.cancel_callback, callback_group=group)
        self.busy = False
        self.get_logger().info("ready: send a goal to /experiment/run_activity")

    # ---------------------------------------------------------------- topics
    def rig_state_callback(self, msg: RigState) -> None:
        with self.lock:
            self.latest_rig = msg
            if (_stamp_s(msg.header.stamp) >= self.run_end_s
                    or msg.run_state in (RigState.RUN_FAULT, RigState.RUN_ESTOP)):
                self.run_over.set()
            monitor, profile = self.monitor, self.profile
            if monitor is None or msg.run_state != RigState.RUN_RUNNING:
                return
            # every tick once (the solver re-sends a tick it waits on; callbacks may run
            # concurrently), so the summary is the same for the same run
            if msg.tick <= self.last_monitored_tick:
                return
            self.last_monitored_tick = msg.tick
            t = _stamp_s(msg.header.stamp) - self.t_start_s
            if profile.phase_at(t).name != "run":
                return
            monitor.mark(_stamp_s(msg.header.stamp), time.monotonic())
            for a in msg.actuators:
                if a.mode == ActuatorState.MODE_LOAD:
                    monitor.add_tracking(a.name, a.setpoint, a.load, UNITS.get(a.name, "N m"))
                elif a.mode == ActuatorState.MODE_POSITION:
                    monitor.add_tracking(a.name, a.setpoint, a.position, UNITS.get(a.name, "rad"))
                if a.name == "quadriceps":
                    monitor.add_quadriceps_load(a.load)

    def solver_liveliness_callback(self, info) -> None:
        """The solver's writer of /kks/rig_state came or went (DDS liveliness)."""
        change = self.solver_watch.on_change(info)
        if change == "lost":
            self.get_logger().error(f"the solver is gone: /kks/rig_state has had no live writer for {LEASE_S:.1f} s")
        elif change == "back":
            with self.lock:   # what the old solver said is no longer the rig's state
                self.latest_rig = None
                self.latest_kinematics = None
            self.get_logger().info("the solver is back: /kks/rig_state has a live writer again")
        self.run_over.set()

    def kinematics_callback(self, msg: KneeKinematics) -> None:
        with self.lock:
            self.latest_kinematics = msg
            monitor, profile, t_start_s = self.monitor, self.profile, self.t_start_s
            stamp_s = _stamp_s(msg.header.stamp)
            if monitor is None or not msg.valid or not math.isfinite(t_start_s) or stamp_s <= self.last_kinematics_s:
                return
            self.last_kinematics_s = stamp_s
            # the flexion range of the activity's cycles (run phase), like the tracking
            # statistics: home, preload and return move from and to the mounting pose
            t_profile_s = stamp_s - t_start_s
            if profile.phase_at(t_profile_s).name == "run":
                monitor.add_flexion(msg.tibiofemoral.flexion_rad)
                if "flexion_rad" in profile.targets:
                    # evaluation of the run (the summary), not a control input
                    monitor.add_flexion_tracking(profile.target("flexion_rad", t_profile_s),
                                                 msg.tibiofemoral.flexion_rad)

    # ---------------------------------------------------------------- action
    def goal_callback(self, goal) -> GoalResponse:
        if self.busy:
            self.get_logger().warning("rejected goal: an activity is already running")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def cancel_callback(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def _set_run_state(self, request: int, reason: str = "") -> SetRunState.Response | None:
        if not self.run_state_client.wait_for_service(timeout_sec=10.0):
            return None
        future = self.run_state_client.call_async(SetRunState.Request(request=request, reason=reason))
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        return future.result() if future.done() else None

    def _fail(self, goal_handle, message: str) -> RunActivity.Result:
        self.get_logger().error(message)
        goal_handle.abort()
        return RunActivity.Result(success=False, message=message)

    def execute_callback(self, goal_handle) -> RunActivity.Result:
        self.busy = True
        try:
            return self._execute(goal_handle)
        finally:
            self.busy = False

    def _execute(self, goal_handle) -> RunActivity.Result:
        goal = goal_handle.request
        refused = activity_path_problem(goal.activity or "deep_knee_bend", self.activity_dirs)
        if refused:
            return self._fail(goal_handle, refused)
        try:
            profile = load_activity(goal.activity or "deep_knee_bend").with_cycles(max(1, goal.cycles or 1))
        except (ActivityError, OSError) as exc:
            return self._fail(goal_handle, f"activity '{goal.activity}': {exc}")
        deadline = time.monotonic() + 30.0
        while (self.latest_rig is None or self.latest_kinematics is None) and time.monotonic() < deadline:
            time.sleep(0.01)
        if self.latest_rig is None or self.latest_kinematics is None:
            return self._fail(goal_handle, "no /kks/rig_state or /knee/kinematics from the solver within 30 s")
        if self.solver_watch.lost:
            return self._fail(goal_handle, self._solver_gone_message(0.0))
        side = "left" if self.latest_kinematics.side == KneeKinematics.SIDE_LEFT else "right"
        profile = profile.for_side(side)
        # Re-reference the quadriceps feedforward travel to where the rig is now: the
        # knee flexion the hip and ankle encoders measure at the current quadriceps travel.
        flexion0 = self._measured_flexion_rad(self.latest_rig)
        if flexion0 is None:
            return self._fail(goal_handle, "/kks/rig_state has no hip_flexion or ankle_flexion actuator: "
                                           "the measured knee flexion needs both encoders")
        quad = next((a for a in self.latest_rig.actuators if a.name == "quadriceps"), None)
        arm = _quadriceps_moment_arm_m(profile)
        q0 = quad.position if quad is not None else 0.0
        profile = profile.with_flexion_at_zero_travel(flexion0 + (q0 / arm if arm else 0.0))

        recorder = None
        bag_path = ""
        try:
            rig = self.latest_rig   # the rig is idle: its time stands still until the run resumes
            period = rig.control_period_s
            t0 = _stamp_s(rig.header.stamp) + period
            if goal.record:
                bag_path, recorder = self._start_recorder(goal, profile, (t0, t0 + profile.duration_s))
            schedules = profile.setpoint_schedules(t_start_s=t0)
            if profile.flexion_loop_channels:
                schedules[TARGET_NAME] = profile.target_schedule("flexion_rad", t_start_s=t0)
            schedule = ActuatorSchedule()
            schedule.header.stamp = rig.header.stamp
            for channel, changes in schedules.items():
                for change in changes:
                    msg = ActuatorSetpoint(name=channel, value=float(change.value),
                                           ramp_time_s=float(change.ramp_time_s))
                    msg.header.stamp = _time_msg(change.t_start_s)
                    schedule.changes.append(msg)
            # every controlled channel's controller must have matched the topic before the run
            # starts (the topic is transient local, so the recorder gets the schedule whenever
            # it matches)
            controlled = sum(a.mode in (ActuatorState.MODE_LOAD, ActuatorState.MODE_POSITION) for a in rig.actuators)
            deadline = time.monotonic() + 10.0
            while self.schedule_pub.get_subscription_count() < controlled and time.monotonic() < deadline:
                time.sleep(0.01)
            if self.schedule_pub.get_subscription_count() < controlled:
                return self._fail(goal_handle, f"/kks/setpoint_schedule: {self.schedule_pub.get_subscription_count()} "
                                               f"subscriber(s) after 10 s, {controlled} controlled channels need one each")
            self.schedule_pub.publish(schedule)
            if not self.schedule_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10.0)):
                return self._fail(goal_handle, "controllers did not acknowledge the setpoint schedule within 10 s")
            end_s = t0 + profile.duration_s
            with self.lock:
                self.t_start_s = t0
                self.profile = profile
                self.monitor = RunMonitor()
                self.last_monitored_tick = -1
                self.last_kinematics_s = -math.inf
                self.run_end_s = end_s
                self.run_over.clear()
            response = self._set_run_state(SetRunState.Request.RESUME, f"activity {profile.name}")
            if response is None or not response.success:
                return self._fail(goal_handle, "the solver refused to run: "
                                  + (response.message if response else "/kks/set_run_state not available"))
            self.get_logger().info(f"running '{profile.name}' x{profile.cycles} ({profile.duration_s:.1f} s "
                                   f"simulated) from t = {t0:.3f} s")
            next_feedback = 0.0
            while True:
                rig = self.latest_rig
                now_s = _stamp_s(rig.header.stamp)
                if self.solver_watch.lost:
                    result = self._result(False, self._solver_gone_message(now_s - t0), bag_path)
                    self.get_logger().error(result.message)
                    goal_handle.abort()
                    return result
                if recorder is not None and recorder.poll() is not None:
                    self._set_run_state(SetRunState.Request.HOLD, "the recorder exited")
                    result = self._result(False, f"the recorder exited (code {recorder.returncode}) at "
                                                 f"t = {now_s - t0:.3f} s of the activity: the rig holds, and the "
                                                 f"bag {bag_path} ends there (its log: {bag_path}.recorder.log)",
                                          bag_path)
                    recorder = None
                    self.get_logger().error(result.message)
                    goal_handle.abort()
                    return result
                if goal_handle.is_cancel_requested:
                    self._set_run_state(SetRunState.Request.HOLD, "activity canceled")
                    goal_handle.canceled()
                    return self._result(False, "canceled", bag_path)
                if rig.run_state in (RigState.RUN_FAULT, RigState.RUN_ESTOP):
                    result = self._result(False, f"run stopped: {rig.fault_reason}", bag_path)
                    goal_handle.abort()
                    return result
                if now_s >= end_s:
                    break
                if time.monotonic() >= next_feedback:
                    next_feedback = time.monotonic() + self.feedback_period_s
                    phase = profile.phase_at(now_s - t0)
                    fb = RunActivity.Feedback(
                        phase="hold" if rig.run_state == RigState.RUN_HOLD else phase.name,
                        cycle=max(phase.cycle, 0) + 1,
                        cycle_fraction=(phase.cycle_time_s / profile.cycle_s) if phase.cycle >= 0 else 0.0,
                        flexion_rad=self.latest_kinematics.tibiofemoral.flexion_rad,
                        sim_time_s=now_s - t0)
                    goal_handle.publish_feedback(fb)
                # wake at the run's end or fault, for feedback, and often enough to see a cancel
                self.run_over.wait(timeout=max(0.0, min(next_feedback - time.monotonic(), 0.05)))
            self._set_run_state(SetRunState.Request.HOLD, "activity complete")
            goal_handle.succeed()
            return self._result(True, "activity complete", bag_path)
        finally:
            with self.lock:
                self.monitor = None
                self.t_start_s = math.nan
                self.run_end_s = math.inf
            if recorder is not None:
                self._stop_recorder(recorder)

    def _solver_gone_message(self, t_s: float) -> str:
        return (f"the solver is gone: /kks/rig_state has had no live writer for {LEASE_S:.1f} s (its liveliness "
                f"lease) at t = {t_s:.3f} s of the activity; the run is over and the bag ends there. "
                f"Restart the solver node to run again")

    def _measured_flexion_rad(self, rig: RigState) -> float | None:
        """Knee flexion from the hip and ankle flexion encoders (what the rig measures), rad; None without them."""
        return measured_knee_flexion_from_encoders({a.name: a.position for a in rig.actuators},
                                                   self.flexion_at_mounting_rad)

    def _result(self, success: bool, message: str, bag_path: str) -> RunActivity.Result:
        monitor = self.monitor or RunMonitor()
        result = RunActivity.Result(success=success, message=message, bag_path=bag_path,
                                    flexion_min_rad=monitor.flexion_min_rad if math.isfinite(monitor.flexion_min_rad) else math.nan,
                                    flexion_max_rad=monitor.flexion_max_rad if math.isfinite(monitor.flexion_max_rad) else math.nan,
                                    peak_quadriceps_load_n=monitor.peak_quadriceps_load_n,
                                    real_time_factor=monitor.real_time_factor)
        result.tracking_rms = [NamedValue(name=c, value=v, unit=u) for c, (v, u) in monitor.tracking_rms().items()]
        if monitor.flexion_samples:
            result.tracking_rms.append(NamedValue(name="knee_flexion", value=monitor.flexion_error_rms_rad,
                                                  unit="rad"))
            result.tracking_rms.append(NamedValue(name="knee_flexion_max", value=monitor.flexion_error_max_rad,
                                                  unit="rad"))
        return result

    # ---------------------------------------------------------------- recording
    def _start_recorder(self, goal, profile, window_s: tuple[float, float]):
        stamp = time.strftime("%Y%m%d-%H%M%S")
        bag = Path(goal.bag_path) if goal.bag_path else self.bag_dir / f"{profile.name}_{stamp}"
        bag.parent.mkdir(parents=True, exist_ok=True)
        provenance = self._provenance(goal, profile, bag, window_s)
        argv = ["ros2", "run", "knee_bags", "recorder", "-o", str(bag), "--use-sim-time", "--stamp-source",
                "header", "--provenance", str(provenance), *self.record_topics]
        log = open(str(bag) + ".recorder.log", "wb")
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        # Wait until the recorder subscribes to the topics of the run, never a fixed sleep.
        deadline = time.monotonic() + 30.0
        probe = "/kks/rig_state" if "/kks/rig_state" in self.record_topics else self.record_topics[0]
        base = self.count_subscribers(probe)
        while self.count_subscribers(probe) <= base and time.monotonic() < deadline:
            if proc.poll() is not None:
                raise RuntimeError(f"recorder exited ({proc.returncode}); see {log.name}")
            time.sleep(0.02)
        self.get_logger().info(f"recording to {bag}")
        return str(bag), proc

    def _stop_recorder(self, proc) -> None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=30)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(proc.pid, signal.SIGKILL)

    def _provenance(self, goal, profile, bag: Path, window_s: tuple[float, float]) -> Path:
        from knee_solver.core.rig import default_rig_config_path
        from knee_solver.ros.solver_node import resolve_specimen_path
        from ..core.channels import default_config_path
        from ..core.activity import bundled_activity_path
        specimen_dir = resolve_specimen_path(self.specimen)
        run_s = profile.phase_bounds()["run"]
        activity_file = Path(goal.activity) if goal.activity and Path(goal.activity).exists() else \
            bundled_activity_path(goal.activity or "deep_knee_bend")
        rig_file = Path(self.rig_config) if self.rig_config else default_rig_config_path()
        optotrak = Path(__file__).resolve().parents[1] / "config" / "optotrak.yaml"
        description = {
            "run_id": bag.name, "activity": profile.name, "seed": int(goal.seed),
            "software_revision": git_revision(),
            "configs": {"specimen": str(specimen_dir / "specimen.yaml"), "rig": str(rig_file),
                        "activity": str(activity_file),
                        "controllers": str(self.get_parameter("controller_config").value or default_config_path()),
                        "optotrak": str(optotrak)},
            "meshes": sorted(str(p) for p in (specimen_dir / "meshes").glob("*")),
            # the activity's simulation-time window: comparisons take its cycle from it
            # (knee_bags.core.compare.activity_window_s), not from the first and last samples
            "extra": {"specimen_dir": str(specimen_dir), "cycles": str(profile.cycles),
                      "activity_start_s": repr(window_s[0]), "activity_end_s": repr(window_s[1]),
                      # the run phase alone (the cycles), for comparisons with a measured
                      # cycle that has no home, preload or return phases (compare.cycle_window_s)
                      "cycle_start_s": repr(window_s[0] + run_s[0]),
                      "cycle_end_s": repr(window_s[0] + run_s[1])},
        }
        path = Path(tempfile.mkdtemp(prefix="kneesim-run-")) / "provenance.yaml"
        path.write_text(yaml.safe_dump(description, sort_keys=False))
        return path


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    executor = monitor_executor = monitor_thread = None
    stop_monitor = threading.Event()
    try:
        node = ExperimentNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        monitor_executor = lockstep_executor()
        monitor_executor.add_node(node.monitor_node)
        monitor_thread = threading.Thread(target=spin_until_shutdown, args=(monitor_executor,),
                                          kwargs={"stop": stop_monitor}, name="monitor", daemon=True)
        monitor_thread.start()
        executor.spin()
    except FlexionLoopConfigError as exc:
        print(f"experiment: {exc}", file=sys.stderr)
        raise SystemExit(2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if monitor_thread is not None:
            stop_monitor.set()
            monitor_thread.join(timeout=5.0)
        if monitor_executor is not None:
            monitor_executor.remove_node(node.monitor_node)
            monitor_executor.shutdown()
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.monitor_node.destroy_node()
            node.destroy_node()
        rclpy.try_shutdown()
