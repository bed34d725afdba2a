"""Optotrak-style camera node of the virtual KKS.

Subscribes
    /knee/body_states (knee_msgs/BodyStates): ground-truth poses T_world_body of
        femur, tibia and patella; their header stamps are the simulation time
        the camera samples on.
Publishes
    /optotrak/frame (knee_msgs/MotionCaptureFrame): every frame, stamped with its
        exposure time, released ``latency_s`` of simulation time later; markers
        in the camera frame (NaN and visible=false when occluded) and the
        least-squares pose of each marker body.
    /optotrak/kinematics (knee_msgs/KneeKinematics, source "optotrak"): Grood-Suntay
        kinematics from the measured poses and the digitized landmarks; valid=false
        when a body was not tracked (fields then hold the last valid values).

Parameters (read once at start-up)
    specimen: bundled specimen name or path to a specimen directory (landmarks, side).
    config_path: camera YAML (empty = kks_rig/config/optotrak.yaml).
    seed, frame_rate_hz, latency_s, marker_noise_rms_m, digitization_noise_rms_m,
    visibility_cone_rad: override the file's values (defaults shown are the file's).

The camera model lives in kks_rig.core.optotrak; this node only converts messages.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
from geometry_msgs.msg import Point, Pose, Quaternion
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from knee_msgs.msg import (BodyStates, KneeKinematics, Marker, MotionCaptureFrame, PatellofemoralKinematics,
                           RigidBodyPose, TibiofemoralKinematics)
from knee_solver.core.spatial import matrix_to_quat, quat_to_matrix
from knee_solver.ros.spin import spin_lockstep_nodes

from ..core.optotrak import (TRACKED_BODIES, OptotrakCamera, OptotrakConfigError, OptotrakRecording,
                             OptotrakStepper, load_optotrak_config)

#: Ground truth arrives at the solver's output rate; keep bursts, never drop a sample silently.
BODY_STATES_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                             history=HistoryPolicy.KEEP_LAST, depth=200)
OUTPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                        history=HistoryPolicy.KEEP_LAST, depth=200)

_TF_FIELDS = tuple(TibiofemoralKinematics.get_fields_and_field_types())
_PF_FIELDS = tuple(PatellofemoralKinematics.get_fields_and_field_types())

_OVERRIDES = {
    "seed": ("Seed of every random draw (digitization, marker noise)", IntegerRange(from_value=0, to_value=2**31 - 1)),
    "frame_rate_hz": ("Camera frame rate [Hz] on simulation time", FloatingPointRange(from_value=0.1, to_value=10000.0)),
    "latency_s": ("Delay from exposure to publication [s], simulation time", FloatingPointRange(from_value=0.0, to_value=10.0)),
    "marker_noise_rms_m": ("3-D RMS marker noise [m] (per-axis sd = rms / sqrt 3)",
                           FloatingPointRange(from_value=0.0, to_value=0.01)),
    "digitization_noise_rms_m": ("3-D RMS stylus digitization noise [m] (per-axis sd = rms / sqrt 3)",
                                 FloatingPointRange(from_value=0.0, to_value=0.01)),
    "visibility_cone_rad": ("Markers facing more than this away from the camera drop out [rad]",
                            FloatingPointRange(from_value=0.01, to_value=math.pi)),
}


class SpecimenUnavailable(RuntimeError):
    """The specimen could not be loaded; the message says why and what to pass."""


def load_specimen_landmarks(specimen: str):
    """``(name, side, landmarks_m_by_body)`` of a bundled specimen name or a specimen path."""
    try:
        from knee_solver.core.specimen import SpecimenError, bundled_specimen_path, load_specimen
    except ImportError as exc:  # knee_solver is an exec_depend; say so plainly if it is missing
        raise SpecimenUnavailable(f"cannot import knee_solver.core.specimen ({exc}); "
                                  "build knee_solver or install it beside kks_rig") from None
    candidate = pathlib.Path(specimen).expanduser()
    try:
        path = candidate if (candidate.exists() or "/" in specimen) else bundled_specimen_path(specimen)
        loaded = load_specimen(path)
    except FileNotFoundError as exc:
        raise SpecimenUnavailable(f"specimen {specimen!r}: {exc}; pass -p specimen:=<bundled name or "
                                  "path to a specimen directory>") from None
    except SpecimenError as exc:
        raise SpecimenUnavailable(f"specimen {specimen!r}: {exc}") from None
    return loaded.name, loaded.side, {b: dict(loaded.bodies[b].landmarks_m) for b in TRACKED_BODIES}


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _time_msg(t_s: float):
    ns = int(round(t_s * 1e9))
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def pose_to_matrix(pose: Pose) -> np.ndarray:
    """(4, 4) float64 from a geometry_msgs/Pose (quaternion renormalized)."""
    q = np.array([pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z])
    norm = float(np.linalg.norm(q))
    if not norm > 0.0 or not math.isfinite(norm):
        raise ValueError(f"pose orientation is not a quaternion: {q.tolist()}")
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(q / norm)
    T[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    return T


def matrix_to_pose(T: np.ndarray) -> Pose:
    if not np.all(np.isfinite(T)):
        nan = math.nan
        return Pose(position=Point(x=nan, y=nan, z=nan), orientation=Quaternion(w=nan, x=nan, y=nan, z=nan))
    q = matrix_to_quat(np.ascontiguousarray(T[:3, :3]))
    return Pose(position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=Quaternion(w=float(q[0]), x=float(q[1]), y=float(q[2]), z=float(q[3])))


def frame_msg(rec: OptotrakRecording, i: int) -> MotionCaptureFrame:
    """MotionCaptureFrame of frame ``i`` of a recording."""
    msg = MotionCaptureFrame(frame_number=int(rec.frame_number[i]))
    msg.header.stamp = _time_msg(float(rec.exposure_time_s[i]))
    msg.header.frame_id = "optotrak"
    x = rec.marker_position_camera_m[i]
    msg.markers = [Marker(rigid_body=body, id=int(rec.marker_id[j]), visible=bool(rec.marker_visible[i, j]),
                          position_m=Point(x=float(x[j, 0]), y=float(x[j, 1]), z=float(x[j, 2])))
                   for j, body in enumerate(rec.marker_body)]
    msg.bodies = [RigidBodyPose(name=name, valid=bool(fit.valid[i]), markers_used=int(fit.markers_used[i]),
                                fit_rms_m=float(fit.fit_rms_m[i]), pose=matrix_to_pose(fit.T_camera_marker[i]))
                  for name, fit in rec.bodies.items()]
    return msg


def kinematics_msg(rec: OptotrakRecording, i: int, side: str) -> KneeKinematics:
    """KneeKinematics (source "optotrak") of frame ``i`` of a recording."""
    msg = KneeKinematics(source="optotrak", valid=bool(rec.kinematics_valid[i]),
                         side=KneeKinematics.SIDE_LEFT if side == "left" else KneeKinematics.SIDE_RIGHT)
    msg.header.stamp = _time_msg(float(rec.exposure_time_s[i]))
    msg.header.frame_id = "femur_anatomical"
    # knee_msgs field names are those of the core kinematics dataclasses
    msg.tibiofemoral = TibiofemoralKinematics(**{f: float(getattr(rec.tibiofemoral, f)[i]) for f in _TF_FIELDS})
    msg.patellofemoral = PatellofemoralKinematics(**{f: float(getattr(rec.patellofemoral, f)[i])
                                                     for f in _PF_FIELDS})
    return msg


class OptotrakNode(Node):
    """Virtual Optotrak: samples ground-truth body states on simulation time, publishes measurements."""

    def __init__(self):
        super().__init__("optotrak")
        self.declare_parameter("specimen", "ps_tka", ParameterDescriptor(
            description="Bundled specimen name or path to a specimen directory (landmarks and side)",
            read_only=True))
        self.declare_parameter("config_path", "", ParameterDescriptor(
            description="Camera YAML (empty = kks_rig/config/optotrak.yaml)", read_only=True))
        file_config = load_optotrak_config(self.get_parameter("config_path").value or None)
        overrides = {}
        for name, (description, limits) in _OVERRIDES.items():
            default = getattr(file_config, name)
            descriptor = ParameterDescriptor(description=description, read_only=True)
            if isinstance(limits, IntegerRange):
                descriptor.integer_range = [limits]
            else:
                descriptor.floating_point_range = [limits]
            overrides[name] = self.declare_parameter(name, default, descriptor).value
        self.config = load_optotrak_config(self.get_parameter("config_path").value or None, **overrides)

        name, self.side, landmarks = load_specimen_landmarks(self.get_parameter("specimen").value)
        self.camera = OptotrakCamera(self.config, landmarks, self.side)
        self.stepper = OptotrakStepper(self.camera)
        self.warned: set[str] = set()

        self.frame_publisher = self.create_publisher(MotionCaptureFrame, "/optotrak/frame", OUTPUT_QOS)
        self.kinematics_publisher = self.create_publisher(KneeKinematics, "/optotrak/kinematics", OUTPUT_QOS)
        self.create_subscription(BodyStates, "/knee/body_states", self.body_states_callback, BODY_STATES_QOS)
        self.get_logger().info(
            f"tracking {', '.join(TRACKED_BODIES)} of '{name}' ({self.side}) at {self.config.frame_rate_hz:g} Hz, "
            f"latency {self.config.latency_s * 1e3:g} ms, marker noise {self.config.marker_noise_rms_m * 1e3:g} mm "
            f"RMS, seed {self.config.seed}")

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.get_logger().warning(text)

    def body_states_callback(self, msg: BodyStates) -> None:
        t_s = _stamp_s(msg.header.stamp)
        index = {name: i for i, name in enumerate(msg.names)}
        missing = [b for b in TRACKED_BODIES if b not in index]
        if missing or len(msg.poses) != len(msg.names):
            self._warn_once("missing", f"/knee/body_states: ignored samples without {', '.join(missing) or 'poses'}")
            return
        try:
            poses = {b: pose_to_matrix(msg.poses[index[b]]) for b in TRACKED_BODIES}
        except ValueError as exc:
            self._warn_once("pose", f"/knee/body_states: ignored sample at {t_s:.6f} s: {exc}")
            return
        last = self.stepper.last_sample_time_s
        if last is not None and t_s < last:
            self.get_logger().info(f"simulation time went back to {t_s:.6f} s: camera restarted")
            self.stepper.reset()
        released = self.stepper.push(t_s, poses)
        if released is None:
            return
        for i in range(released.n_frames):
            self.frame_publisher.publish(frame_msg(released, i))
            self.kinematics_publisher.publish(kinematics_msg(released, i, self.side))


def main(args=None) -> None:
    spin_lockstep_nodes(lambda: [OptotrakNode()], "optotrak_node", args=args,
                        config_errors=(OptotrakConfigError, SpecimenUnavailable, InvalidParameterTypeException,
                                       InvalidParameterValueException))
