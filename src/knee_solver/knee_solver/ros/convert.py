"""Conversions between the solver core's outputs and knee_msgs messages.

Pure functions; the nodes call them. World-frame contact results are
expressed in the femur's anatomical frame on the way out, as the messages
document.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Twist, Vector3

from knee_msgs.msg import (ActuatorState, BodyStates, ContactCompartment, ContactState, KneeKinematics,
                           LigamentBundle, LigamentState, PatellofemoralKinematics, TibiofemoralKinematics)

from ..core import bodies
from ..core.spatial import matrix_to_quat

LINEAR_CHANNELS = frozenset({"hip_is", "ankle_ml", "quadriceps"})
MODE_BY_NAME = {"free": ActuatorState.MODE_FREE, "load": ActuatorState.MODE_LOAD,
                "position": ActuatorState.MODE_POSITION, "fixed": ActuatorState.MODE_SAFE}
TF_FIELDS = ("flexion_rad", "varus_rad", "internal_rad", "medial_m", "anterior_m", "superior_m")
PF_FIELDS = ("flexion_rad", "tilt_lateral_rad", "spin_lateral_rad", "shift_lateral_m", "anterior_m",
             "superior_m", "flexion_to_tibia_rad")


def time_msg(t_s: float) -> Time:
    """builtin_interfaces/Time of a simulation time in seconds (exact to the nanosecond)."""
    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _scalar(value) -> float:
    return float(np.asarray(value).reshape(-1)[0])


def kinematics_msg(tf, pf, *, side: str, source: str, t_s: float, valid: bool = True) -> KneeKinematics:
    """KneeKinematics from core kinematics dataclasses (first sample of each array)."""
    msg = KneeKinematics(source=source, valid=valid,
                         side=KneeKinematics.SIDE_LEFT if side == "left" else KneeKinematics.SIDE_RIGHT)
    msg.header.stamp = time_msg(t_s)
    msg.header.frame_id = "femur_anatomical"
    msg.tibiofemoral = TibiofemoralKinematics(**{f: _scalar(getattr(tf, f)) for f in TF_FIELDS})
    msg.patellofemoral = PatellofemoralKinematics(**{f: _scalar(getattr(pf, f)) for f in PF_FIELDS})
    return msg


def pose_msg(T: np.ndarray) -> Pose:
    q = matrix_to_quat(np.ascontiguousarray(T[:3, :3]))  # (w, x, y, z)
    return Pose(position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=Quaternion(w=float(q[0]), x=float(q[1]), y=float(q[2]), z=float(q[3])))


def body_states_msg(T_world_body: np.ndarray, v: np.ndarray, w: np.ndarray, *, t_s: float) -> BodyStates:
    """BodyStates of the four bodies of ``bodies.BODY_NAMES``."""
    msg = BodyStates(names=list(bodies.BODY_NAMES))
    msg.header.stamp = time_msg(t_s)
    msg.header.frame_id = "world"
    msg.poses = [pose_msg(T_world_body[i]) for i in range(bodies.N_BODIES)]
    msg.twists = [Twist(linear=Vector3(x=float(v[i, 0]), y=float(v[i, 1]), z=float(v[i, 2])),
                        angular=Vector3(x=float(w[i, 0]), y=float(w[i, 1]), z=float(w[i, 2])))
                  for i in range(bodies.N_BODIES)]
    return msg


def ligament_state_msg(ligaments: dict, representations: dict[str, str], *, t_s: float) -> LigamentState:
    """LigamentState from ``KneeModel.outputs()['ligaments']`` (fibres grouped by bundle)."""
    msg = LigamentState()
    msg.header.stamp = time_msg(t_s)
    fibre_bundle = ligaments.get("fibre_bundle")
    names = ligaments["bundle_names"]
    for index, name in enumerate(names):
        rows = np.flatnonzero(fibre_bundle == index) if fibre_bundle is not None else np.array([], dtype=int)
        lengths = ligaments["length_m"][rows]
        strains = ligaments["strain"][rows]
        forces = ligaments["force_n"][rows]
        msg.bundles.append(LigamentBundle(
            name=name, representation=representations.get(name, "spring"),
            length_m=float(lengths.mean()) if rows.size else math.nan,
            strain=float(strains.mean()) if rows.size else math.nan,
            force_n=float(ligaments["bundle_force_n"][index]),
            fibre_length_m=lengths.tolist(), fibre_strain=strains.tolist(), fibre_force_n=forces.tolist()))
    return msg


def contact_state_msg(compartments: dict, T_world_femur_anat: np.ndarray, *, t_s: float) -> ContactState:
    """ContactState in the femur anatomical frame from per-compartment core stats."""
    R = T_world_femur_anat[:3, :3]
    o = T_world_femur_anat[:3, 3]
    msg = ContactState()
    msg.header.stamp = time_msg(t_s)
    msg.header.frame_id = "femur_anatomical"
    for name, stats in compartments.items():
        force = R.T @ np.asarray(stats.force_n)
        cop = R.T @ (np.asarray(stats.cop_m) - o) if np.all(np.isfinite(stats.cop_m)) else np.full(3, np.nan)
        msg.compartments.append(ContactCompartment(
            name=name, in_contact=bool(stats.n_samples_in_contact > 0),
            force_n=Vector3(x=float(force[0]), y=float(force[1]), z=float(force[2])),
            center_of_pressure_m=Point(x=float(cop[0]), y=float(cop[1]), z=float(cop[2])),
            area_m2=float(stats.area_m2), peak_pressure_pa=float(stats.peak_pressure_pa),
            max_penetration_m=float(stats.max_penetration_m)))
    return msg


def actuator_state_msg(name: str, values: dict, *, setpoint: float, output: float, fault: int = 0,
                       fault_reason: str = "", safe: bool = False) -> ActuatorState:
    """ActuatorState of one channel from ``KneeModel.outputs()['actuators'][name]``."""
    return ActuatorState(
        name=name, kind=ActuatorState.KIND_LINEAR if name in LINEAR_CHANNELS else ActuatorState.KIND_ROTARY,
        mode=ActuatorState.MODE_SAFE if safe else MODE_BY_NAME[values["mode"]],
        position=float(values["position"]), velocity=float(values["velocity"]), load=float(values["load"]),
        setpoint=float(setpoint), command=float(values["command"]), output=float(output),
        fault=fault, fault_reason=fault_reason)
