"""The solver node: owns simulation time, integrates knee and rig, talks to the controllers.

Publishes
    /clock (rosgraph_msgs/Clock): simulation time, every control tick.
    /kks/rig_state (knee_msgs/RigState): sensor state of every tick (lockstep request).
    /knee/body_states (knee_msgs/BodyStates): ground-truth poses, every tick.
    /knee/kinematics (knee_msgs/KneeKinematics, source "solver"): ground truth, every tick.
    /knee/ligaments (knee_msgs/LigamentState), /knee/contact (knee_msgs/ContactState):
        every ``detail_every_ticks`` ticks.
    /knee/solver_status (knee_msgs/SolverStatus): every ``status_every_ticks`` ticks.
Subscribes
    /kks/actuator_command (knee_msgs/ActuatorCommand): the controllers' answers.
Services
    /kks/register_controller (knee_msgs/RegisterController)
    /kks/set_run_state (knee_msgs/SetRunState): hold, resume, emergency stop, clear fault.
    /knee_solver/load_specimen (knee_msgs/LoadSpecimen), /knee_solver/reset (std_srvs/Trigger).

Modes: ``lockstep`` integrates to the next tick only when every registered
controller answered the current one (deterministic); ``free_running`` paces
simulation to wall time times ``real_time_factor`` and uses the latest
commands (interactive use).

All physics is in knee_solver.core; this node converts messages and keeps
the run state.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from knee_msgs.msg import (ActuatorCommand, ActuatorState, BodyStates, ContactState, KneeKinematics,
                           LigamentState, RigState, SolverStatus)
from knee_msgs.srv import LoadSpecimen, RegisterController, SetRunState

from ..core import bodies
from ..core import rig as rg
from ..core.lockstep import Command, LockstepBook
from ..core.model import KneeModel, ModelOptions
from ..core.specimen import SpecimenError, bundled_specimen_path, load_specimen
from . import convert
from .liveliness import with_liveliness
from .spin import spin_lockstep_nodes

LOCKSTEP_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                          history=HistoryPolicy.KEEP_LAST, depth=100)
STATE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                       history=HistoryPolicy.KEEP_LAST, depth=50)
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
                       history=HistoryPolicy.KEEP_LAST, depth=1)
#: Wall time a tick may wait for answers before the solver re-sends it [s].
REPUBLISH_AFTER_S = 0.1
RUN_STATE_NAMES = {RigState.RUN_IDLE: "idle", RigState.RUN_RUNNING: "running", RigState.RUN_HOLD: "hold",
                   RigState.RUN_FAULT: "fault", RigState.RUN_ESTOP: "estop"}


@dataclass(frozen=True)
class SolverConfig:
    """Parameters of the node, read once at start (see the descriptors in ``SolverNode``)."""

    specimen: str
    rig_config: str
    mode: str
    control_period_s: float
    required_channels: tuple[str, ...]
    watchdog_timeout_s: float
    real_time_factor: float
    detail_every_ticks: int
    status_every_ticks: int
    mass_scaling_dt_s: float
    settle_on_load: bool


def resolve_specimen_path(name_or_path: str):
    """A bundled specimen name (ps_tka, ...) or a directory."""
    from pathlib import Path
    if name_or_path and Path(name_or_path).exists():
        return Path(name_or_path)
    return bundled_specimen_path(name_or_path or "ps_tka")


def build_model(specimen: str, rig_config: str, *, control_period_s: float, mass_scaling_dt_s: float):
    """Load the specimen and rig and build the model with an increment dividing the control period."""
    spec = load_specimen(resolve_specimen_path(specimen))
    rig_cfg = rg.load_rig_config(rig_config or None)
    options = ModelOptions(mass_scaling_dt_s=mass_scaling_dt_s if mass_scaling_dt_s > 0 else None)
    model = KneeModel(spec, rig_cfg, options)
    # the increment must divide the control period: take the largest that does
    substeps = max(1, math.ceil(control_period_s / model.dt_s - 1e-9))
    model.dt_s = control_period_s / substeps
    return model, substeps


def counterbalance_n(model) -> dict[str, float]:
    """Static load each load channel carries at the mounting pose (N or N m).

    The KKS hip sled is counterbalanced and its load cell tared with the
    specimen mounted: the rig's own weight (sled, fixture, femur) is carried,
    so a hip-load setpoint is the load on the knee. The node adds this to the
    command and subtracts it from the measured load.
    """
    Mm = np.zeros((7, 7))
    h = np.zeros(7)
    rg.rig_dynamics(model.rig, np.zeros(7), np.zeros(7), Mm, h)
    return {"hip_is": float(h[rg.CHANNEL_INDEX["hip_is"]])}


def settle_mounted(model, tare: dict[str, float]):
    """Settle the mounted knee quasi-statically, as an operator zeroes the rig: the
    quadriceps actuator holds its mounting travel, every load channel carries zero net
    load (the hip sled its counterbalance), nothing else is held."""
    loads = {c: 0.0 for c in ("ankle_flexion", "ankle_ie", "ankle_ml", "quadriceps")}
    loads["hip_is"] = tare.get("hip_is", 0.0)
    result = model.settle(loads=loads, force_tol_n=0.5, moment_tol_nm=0.05, kinetic_energy_tol_j=1e-4,
                          max_iterations=40000)
    model.reset_work()
    model.clock[0] = 0.0   # the relaxation's fictitious time is no simulation time: tick 0 is t = 0
    return result


class SolverNode(Node):
    """Integrates the knee in the rig; one control tick per lockstep round."""

    def __init__(self):
        super().__init__("knee_solver")
        d = self.declare_parameter
        d("specimen", "ps_tka", ParameterDescriptor(
            description="Bundled specimen name (ps_tka, cr_tka, natural, ps_tka_anatomic) or a specimen directory",
            read_only=True))
        d("rig_config", "", ParameterDescriptor(description="Rig YAML (empty = bundled KKS)", read_only=True))
        d("mode", "lockstep", ParameterDescriptor(description="lockstep | free_running", read_only=True))
        d("control_period_s", 0.005, ParameterDescriptor(description="Simulation time between control ticks [s]",
                                                         read_only=True))
        d("required_channels", ["hip_is", "quadriceps", "ankle_flexion", "ankle_ie", "ankle_ml"], ParameterDescriptor(
            description="Channels whose controllers must have registered before a run may start", read_only=True))
        d("watchdog_timeout_s", 2.0, ParameterDescriptor(
            description="Wall time a controller may keep a tick waiting before the run faults [s]", read_only=True))
        d("real_time_factor", 1.0, ParameterDescriptor(
            description="Free-running pace: simulated seconds per wall second", read_only=True))
        d("detail_every_ticks", 4, ParameterDescriptor(description="Publish ligaments and contact every N ticks",
                                                       read_only=True))
        d("status_every_ticks", 200, ParameterDescriptor(description="Publish solver status every N ticks",
                                                         read_only=True))
        d("mass_scaling_dt_s", ModelOptions().mass_scaling_dt_s or 0.0, ParameterDescriptor(
            description="Target increment of the model's selective mass scaling [s]; 0 = none", read_only=True))
        d("settle_on_load", True, ParameterDescriptor(
            description="Settle the mounted knee quasi-statically before the first tick", read_only=True))
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        self.config = SolverConfig(
            specimen=g("specimen"), rig_config=g("rig_config"), mode=g("mode"),
            control_period_s=float(g("control_period_s")), required_channels=tuple(g("required_channels")),
            watchdog_timeout_s=float(g("watchdog_timeout_s")), real_time_factor=float(g("real_time_factor")),
            detail_every_ticks=int(g("detail_every_ticks")), status_every_ticks=int(g("status_every_ticks")),
            mass_scaling_dt_s=float(g("mass_scaling_dt_s")), settle_on_load=bool(g("settle_on_load")))
        if self.config.mode not in ("lockstep", "free_running"):
            raise ValueError(f"parameter mode: must be 'lockstep' or 'free_running', got {self.config.mode!r}")
        if not self.config.control_period_s > 0:
            raise ValueError("parameter control_period_s: must be > 0")
        unknown = [c for c in self.config.required_channels if c not in rg.CHANNELS]
        if unknown:
            raise ValueError(f"parameter required_channels: unknown channel(s) {unknown}; known: {list(rg.CHANNELS)}")

        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        # the rig's heartbeat: readers that request the lease learn within it that the solver is gone
        self.rig_pub = self.create_publisher(RigState, "/kks/rig_state", with_liveliness(LOCKSTEP_QOS))
        self.bodies_pub = self.create_publisher(BodyStates, "/knee/body_states", STATE_QOS)
        self.kinematics_pub = self.create_publisher(KneeKinematics, "/knee/kinematics", STATE_QOS)
        self.ligaments_pub = self.create_publisher(LigamentState, "/knee/ligaments", STATE_QOS)
        self.contact_pub = self.create_publisher(ContactState, "/knee/contact", STATE_QOS)
        self.status_pub = self.create_publisher(SolverStatus, "/knee/solver_status", STATE_QOS)

        self._load(self.config.specimen, self.config.rig_config)

        self.create_subscription(ActuatorCommand, "/kks/actuator_command", self.command_callback, LOCKSTEP_QOS)
        self.create_service(RegisterController, "/kks/register_controller", self.register_callback)
        self.create_service(SetRunState, "/kks/set_run_state", self.set_run_state_callback)
        self.create_service(LoadSpecimen, "/knee_solver/load_specimen", self.load_specimen_callback)
        self.create_service(Trigger, "/knee_solver/reset", self.reset_callback)
        self.create_timer(0.05, self.watchdog_timer_callback)
        self.free_timer = self.create_timer(self.config.control_period_s / max(self.config.real_time_factor, 1e-6),
                                            self.free_run_timer_callback)
        self.get_logger().info(
            f"specimen '{self.model.specimen.name}' loaded; dt {self.model.dt_s * 1e6:.1f} us, "
            f"{self.substeps} increments per {self.config.control_period_s * 1e3:.1f} ms tick; mode {self.config.mode}")

    # ---------------------------------------------------------------- model
    def _load(self, specimen: str, rig_config: str) -> None:
        self.model, self.substeps = build_model(specimen, rig_config, control_period_s=self.config.control_period_s,
                                                mass_scaling_dt_s=self.config.mass_scaling_dt_s)
        self.tare = counterbalance_n(self.model)
        self.carriage_inertia = rg.carriage_inertia(self.model.rig_config)
        self._settle_mounted()
        self.qdd = np.zeros(rg.N_DOF)   # mean coordinate accelerations over the last tick (load cells)
        self.configured_mode = self.model.mode.copy()
        self.actuated = tuple(c for j, c in enumerate(rg.CHANNELS) if rg.MODES[int(self.model.mode[j])] in ("load", "position"))
        old = getattr(self, "book", None)
        self.book = LockstepBook(channels=self.actuated, watchdog_timeout_s=self.config.watchdog_timeout_s)
        if old is not None:  # keep registrations across reloads
            for channel, name in old.controllers.items():
                if channel in self.actuated:
                    self.book.register(channel, name)
        self.tick = 0
        self.run_state = RigState.RUN_IDLE
        self.fault_reason = ""
        self.faults: dict[str, tuple[int, str]] = {}
        self.setpoints = {c: 0.0 for c in rg.CHANNELS}
        self.representations = {lig.bundle: lig.representation for lig in self.model.specimen.ligaments}
        self.wall_started = time.monotonic()
        self.wall_last_status = time.monotonic()
        self.sim_last_status = 0.0
        self.last_republish = 0.0
        self.book.begin_tick(0, time.monotonic())
        self._publish_tick()

    def _settle_mounted(self) -> None:
        if not self.config.settle_on_load:
            return
        result = settle_mounted(self.model, self.tare)
        tf = self.model.tibiofemoral()
        self.get_logger().info(
            f"settled at mounting: flexion {math.degrees(float(tf.flexion_rad[0])):.1f} deg, "
            f"converged={result.converged}, residual {result.residual_force_n:.2f} N / "
            f"{result.residual_moment_nm:.3f} N m after {result.iterations} increments")

    def _sim_time_s(self) -> float:
        return float(self.model.clock[0])

    # ---------------------------------------------------------------- publishing
    def _publish_tick(self) -> None:
        t_s = self._sim_time_s()
        detail_due = self.tick % max(1, self.config.detail_every_ticks) == 0
        status_due = self.tick % max(1, self.config.status_every_ticks) == 0
        # The lockstep request first: the controllers compute their answers while this
        # node computes and publishes the rest of the tick's state.
        m = self.model
        actuators = m.actuator_outputs()
        cell = rg.load_cell_load(m.rig, m.mode, m.q, m.qd, self.qdd, m.act, self.carriage_inertia)
        for j, name in enumerate(rg.CHANNELS):
            # load: the cell between carriage and fixture; output: the actuator's own force
            actuators[name]["output"] = actuators[name]["load"]
            actuators[name]["load"] = float(cell[j])
        self._check_limits(actuators)
        stamp = convert.time_msg(t_s)
        rig = RigState(tick=self.tick, control_period_s=self.config.control_period_s, run_state=self.run_state,
                       fault_reason=self.fault_reason)
        rig.header.stamp = stamp
        rig.header.frame_id = "rig"
        safe = self.run_state in (RigState.RUN_FAULT, RigState.RUN_ESTOP)
        for name in rg.CHANNELS:
            values = dict(actuators[name])
            values["load"] -= self.tare.get(name, 0.0)       # tared load cell
            values["output"] -= self.tare.get(name, 0.0)
            values["command"] -= self.tare.get(name, 0.0)
            fault, reason = self.faults.get(name, (ActuatorState.FAULT_NONE, ""))
            rig.actuators.append(convert.actuator_state_msg(
                name, values, setpoint=self.setpoints[name], output=values["output"], fault=fault,
                fault_reason=reason, safe=safe and name in self.actuated))
        self.rig_pub.publish(rig)
        self.clock_pub.publish(Clock(clock=stamp))
        out = m.outputs(detail=detail_due or status_due)
        self.bodies_pub.publish(convert.body_states_msg(out["T_world_body"], out["v_world_body"],
                                                        out["w_world_body"], t_s=t_s))
        self.kinematics_pub.publish(convert.kinematics_msg(out["tibiofemoral"], out["patellofemoral"],
                                                           side=out["side"], source="solver", t_s=t_s))
        if detail_due:
            self.ligaments_pub.publish(convert.ligament_state_msg(out["ligaments"], self.representations, t_s=t_s))
            T_femur_anat = out["T_world_body"][bodies.BODY_INDEX["femur"]] @ self.model.frames.T_femur_anat
            self.contact_pub.publish(convert.contact_state_msg(out["contact"], T_femur_anat, t_s=t_s))
        if status_due:
            self._publish_status(out, t_s)

    def _publish_status(self, out: dict, t_s: float) -> None:
        now = time.monotonic()
        wall = now - self.wall_last_status
        rtf = (t_s - self.sim_last_status) / wall if wall > 0 else 0.0
        self.wall_last_status, self.sim_last_status = now, t_s
        energy = out["energy_j"]
        msg = SolverStatus(
            mode=SolverStatus.MODE_LOCKSTEP if self.config.mode == "lockstep" else SolverStatus.MODE_FREE_RUNNING,
            step=int(round(t_s / self.model.dt_s)), dt_s=self.model.dt_s, real_time_factor=rtf,
            kinetic_energy_j=energy["kinetic"], ligament_energy_j=energy["ligament_strain"],
            contact_energy_j=-energy["work_contact"], external_work_j=energy["work_actuators"] + energy["work_external"],
            added_mass_kg=float(np.sum(self.model.added_mass[:10])), specimen=self.model.specimen.name)
        msg.header.stamp = convert.time_msg(t_s)
        self.status_pub.publish(msg)

    # ---------------------------------------------------------------- safety
    def _check_limits(self, actuators: dict) -> None:
        if self.run_state not in (RigState.RUN_RUNNING, RigState.RUN_HOLD):
            return
        for name in self.actuated:
            cfg = self.model.rig_config.actuators[name]
            values = actuators[name]
            if abs(values["load"]) > cfg.load_limit:
                self._fault(name, ActuatorState.FAULT_LOAD_LIMIT,
                            f"{name}: load {values['load']:.1f} beyond the limit {cfg.load_limit:.1f}")
            elif not cfg.travel_min <= values["position"] <= cfg.travel_max:
                self._fault(name, ActuatorState.FAULT_TRAVEL_LIMIT,
                            f"{name}: position {values['position']:.4f} outside travel "
                            f"[{cfg.travel_min}, {cfg.travel_max}]")

    def _enter_safe_state(self) -> None:
        """Every actuated channel holds its current position (stiff servo)."""
        position = rg.MODES.index("position")
        for name in self.actuated:
            j = rg.CHANNEL_INDEX[name]
            self.model.mode[j] = position
            self.model.command[j] = self.model.q[j]
            self.model.act[j, 0] = self.model.q[j]

    def _fault(self, channel: str, code: int, reason: str) -> None:
        self.faults[channel] = (code, reason)
        if self.run_state not in (RigState.RUN_FAULT, RigState.RUN_ESTOP):
            self.run_state = RigState.RUN_FAULT
            self.fault_reason = reason
            self._enter_safe_state()
            self.get_logger().error(f"FAULT at t = {self._sim_time_s():.3f} s (tick {self.tick}): {reason}")

    # ---------------------------------------------------------------- advancing
    def _advance(self, commands: dict[str, float]) -> None:
        safe = self.run_state in (RigState.RUN_FAULT, RigState.RUN_ESTOP)
        if safe:
            commands = {}
        commands = {c: v + self.tare.get(c, 0.0) for c, v in commands.items()}  # counterbalance
        qd_before = self.model.qd.copy()
        self.model.step(self.substeps, commands or None)
        self.qdd = (self.model.qd - qd_before) / self.config.control_period_s
        if not np.all(np.isfinite(self.model.state_vector())):
            self._fault("solver", ActuatorState.FAULT_NONE, "solver diverged (non-finite state)")
            self.model.reset()
            self.qdd[:] = 0.0
        self.tick += 1
        self.book.begin_tick(self.tick, time.monotonic())
        self._publish_tick()

    def _try_lockstep_advance(self) -> None:
        """Advance one tick if every registered controller has answered the current one."""
        if (self.config.mode == "lockstep" and self.run_state == RigState.RUN_RUNNING
                and self.book.controllers and self.book.complete()):
            self._advance({c: a.command for c, a in self.book.answers.items()})

    def command_callback(self, msg: ActuatorCommand) -> None:
        if not math.isfinite(msg.command):
            if msg.name in self.actuated:
                self._fault(msg.name, ActuatorState.FAULT_COMMAND,
                            f"{msg.name}: non-finite command from its controller at tick {msg.tick}")
            return
        accepted = self.book.offer(Command(channel=msg.name, tick=msg.tick, mode=msg.mode, command=msg.command,
                                           setpoint=msg.setpoint))
        if accepted:
            self.setpoints[msg.name] = msg.setpoint
            self._try_lockstep_advance()

    def free_run_timer_callback(self) -> None:
        if self.run_state in (RigState.RUN_FAULT, RigState.RUN_ESTOP):
            self._advance({})  # the rig holds itself in the safe state; keep time flowing
            return
        if self.run_state != RigState.RUN_RUNNING:
            return
        if self.config.mode == "free_running":
            self._advance({c: a.command for c, a in self.book.latest.items()})
        elif not self.book.controllers:
            # Lockstep with nobody to wait for (no required channels): run as fast as
            # possible, a batch of ticks per callback so services stay responsive.
            end = time.monotonic() + 0.02
            while self.run_state == RigState.RUN_RUNNING and time.monotonic() < end:
                self._advance({})

    def watchdog_timer_callback(self) -> None:
        now = time.monotonic()
        if self.config.mode == "lockstep" and self.run_state == RigState.RUN_RUNNING:
            overdue = self.book.overdue(now)
            if overdue:
                # One fault names every controller that missed the tick, so a second one that
                # was late at the same moment is not mistaken for the cause (or hidden by it).
                names = ", ".join(f"{self.book.controllers.get(c, '?')} ({c})" for c in overdue)
                reason = (f"controller{'s' if len(overdue) > 1 else ''} {names} stopped answering: "
                          f"no command for tick {self.tick} within {self.config.watchdog_timeout_s:.2f} s")
                for channel in overdue:
                    self._fault(channel, ActuatorState.FAULT_WATCHDOG, reason)
                    self.book.unregister(channel)
        # Re-send the current tick while it waits, for controllers that joined after it went
        # out; not a tick whose answers are merely in flight (that doubled the controllers' work).
        waiting = (self.run_state != RigState.RUN_RUNNING
                   or (not self.book.complete() and self.book.waited_s(now) > REPUBLISH_AFTER_S))
        if waiting and now - self.last_republish > REPUBLISH_AFTER_S:
            self.last_republish = now
            self._publish_tick()  # same tick again (nothing advanced), for late joiners

    # ---------------------------------------------------------------- services
    def register_callback(self, request, response):
        ok, message = self.book.register(request.channel, request.controller_name)
        response.accepted = ok
        response.message = message
        response.control_period_s = self.config.control_period_s
        response.watchdog_timeout_s = self.config.watchdog_timeout_s
        response.next_tick = self.tick
        log = self.get_logger().info if ok else self.get_logger().warning
        log(f"register_controller: {message}")
        return response

    def set_run_state_callback(self, request, response):
        r = request.request
        if r == SetRunState.Request.ESTOP:
            self.run_state = RigState.RUN_ESTOP
            self.fault_reason = f"emergency stop: {request.reason or 'operator'}"
            for name in self.actuated:
                self.faults[name] = (ActuatorState.FAULT_ESTOP, self.fault_reason)
            self._enter_safe_state()
            response.success, response.message = True, self.fault_reason
        elif r == SetRunState.Request.CLEAR_FAULT:
            if self.run_state in (RigState.RUN_FAULT, RigState.RUN_ESTOP):
                self.model.mode[:] = self.configured_mode
                self.faults.clear()
                self.fault_reason = ""
                self.run_state = RigState.RUN_IDLE
            response.success, response.message = True, "fault cleared; run is idle"
        elif r == SetRunState.Request.HOLD:
            if self.run_state == RigState.RUN_RUNNING:
                self.run_state = RigState.RUN_HOLD
                response.success, response.message = True, "holding: simulation time stopped"
            else:
                response.success, response.message = False, f"cannot hold while {RUN_STATE_NAMES[self.run_state]}"
        elif r == SetRunState.Request.RESUME:
            missing = [c for c in self.config.required_channels if c in self.actuated and c not in self.book.controllers]
            if self.run_state in (RigState.RUN_FAULT, RigState.RUN_ESTOP):
                response.success, response.message = False, f"clear the fault first: {self.fault_reason}"
            elif missing and self.config.mode == "lockstep":
                response.success = False
                response.message = f"controllers missing for: {', '.join(missing)}"
            else:
                self.run_state = RigState.RUN_RUNNING
                self.book.tick_started_wall_s = time.monotonic()  # the watchdog counts from now
                response.success, response.message = True, "running"
                self._publish_tick()
                self._try_lockstep_advance()
        else:
            response.success, response.message = False, f"unknown request {r}"
        response.run_state = self.run_state
        why = f" ({request.reason})" if request.reason else ""
        self.get_logger().info(f"set_run_state({r}{why}): {response.message}")
        return response

    def load_specimen_callback(self, request, response):
        try:
            self._load(request.specimen_path, request.rig_config_path)
        except (SpecimenError, rg.RigConfigError, OSError, ValueError) as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.message = True, f"loaded {self.model.specimen.name}"
        response.specimen_name = self.model.specimen.name
        return response

    def reset_callback(self, request, response):
        self.model.reset()
        self.model.mode[:] = self.configured_mode
        self._settle_mounted()
        self.qdd[:] = 0.0
        self.tick = 0
        self.run_state = RigState.RUN_IDLE
        self.faults.clear()
        self.fault_reason = ""
        self.book = LockstepBook(channels=self.actuated, watchdog_timeout_s=self.config.watchdog_timeout_s,
                                 controllers=dict(self.book.controllers))
        self.book.begin_tick(0, time.monotonic())
        self._publish_tick()
        response.success, response.message = True, "reset to the mounting pose at t = 0"
        return response


def main(args=None) -> None:
    spin_lockstep_nodes(lambda: [SolverNode()], "knee_solver",
                        config_errors=(SpecimenError, rg.RigConfigError, ValueError, OSError), args=args)
