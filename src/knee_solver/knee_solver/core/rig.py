"""The Kansas Knee Simulator as a rigid multibody with actuators.

Model (METHODS 6, Appendix A6)
------------------------------
Two serial chains in reduced (generalized) coordinates ``q`` (7,), plus the
free patella handled by the solver:

=====  =================  =========  ===================================
index  channel            kind       moves
=====  =================  =========  ===================================
0      ``hip_is``         prismatic  hip sled along world +z (up)
1      ``hip_flexion``    revolute   femur group about world +y at the hip
2      ``quadriceps``     prismatic  clamp along the femoral shaft (+ = toward the hip)
3      ``ankle_ml``       prismatic  ankle carriage along world +y (left)
4      ``ankle_flexion``  revolute   about world +y at the ankle pivot
5      ``ankle_vv``       revolute   about (y x tibial long axis) at mounting
6      ``ankle_ie``       revolute   about the tibial long axis at mounting
=====  =================  =========  ===================================

Hip (2) and ankle (4) give the femur-tibia relative pose exactly six DOF, so
the knee is held only by ligaments and contact. ``q = 0`` is the mounting
pose: the specimen at ``flexion_at_mounting_rad`` (a rotation of the tibia
about the femoral body y axis through the knee centre from the reference
pose), hip pivot straight above the ankle pivot, ankle pivot at the world
origin. World axes are REP 103 (x anterior of the rig, y left, z up), gravity
along -z.

Loads and signs are raw SI along the joint axes: a compressive hip load is a
*negative* ``hip_is`` force (pushes the sled down), a ``quadriceps`` position
increase pulls the tendon toward the hip (extends the knee).

Dynamics: ``M(q) qdd + h(q, qd) = Q``; ``M`` from link masses and inertias
through link Jacobians, ``h`` holds velocity-product terms and gravity (a
recursive forward pass for the bias accelerations), ``Q`` the actuators,
joint damping, regularized Coulomb friction ``-F tanh(qd / v_eps)``, penalty
travel stops and the body wrenches of ligaments and contact.

Actuator modes (``MODE_*``): ``free`` (no actuator force), ``load`` (first
order lag from the force/torque command to the output, saturated at the load
limit), ``position`` (lagged position demand followed by a stiff PD servo,
force saturated), ``fixed`` (the coordinate is locked by elimination; only
used by protocols, e.g. laxity tests). The measured channels are the
coordinate (LVDT/encoder), its rate and the load. The kernels' ``load_out``
is the actuator output (for a fixed coordinate the constraint reaction);
the rig's load cell sits between the actuator's carriage and the specimen
fixture, downstream of the joint's friction, damping and end stop and of the
carriage's inertia: :func:`load_cell_load` gives what it reads.

Configuration comes from a YAML file (``config/kks_rig.yaml``) into a frozen
:class:`RigConfig`; every value is configurable and errors name the field.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
import yaml
from numba import njit

from .jit import noalloc
from .spatial import axis_angle_matrix

__all__ = [
    "CHANNELS",
    "CHANNEL_INDEX",
    "N_DOF",
    "MODES",
    "MODE_FREE",
    "MODE_LOAD",
    "MODE_POSITION",
    "MODE_FIXED",
    "RigConfigError",
    "LinkConfig",
    "ActuatorConfig",
    "RigConfig",
    "load_rig_config",
    "default_rig_config_path",
    "MassProperties",
    "RigSpecimenData",
    "rig_specimen_data_from_specimen",
    "RigModel",
    "build_rig",
    "rig_body_states",
    "rig_dynamics",
    "rig_project_wrench",
    "rig_point_jacobian",
    "actuator_update",
    "actuator_generalized_forces",
    "actuator_split_forces",
    "carriage_inertia",
    "load_cell_load",
    "rig_links",
    "rig_dynamics_from_links",
    "rig_body_states_from_links",
    "rig_project_wrench_from_links",
]

CHANNELS = ("hip_is", "hip_flexion", "quadriceps", "ankle_ml", "ankle_flexion", "ankle_vv", "ankle_ie")
CHANNEL_INDEX = {name: i for i, name in enumerate(CHANNELS)}
N_DOF = len(CHANNELS)
CHANNEL_KIND = {"hip_is": "prismatic", "hip_flexion": "revolute", "quadriceps": "prismatic",
                "ankle_ml": "prismatic", "ankle_flexion": "revolute", "ankle_vv": "revolute",
                "ankle_ie": "revolute"}
MODES = ("free", "load", "position", "fixed")
MODE_FREE, MODE_LOAD, MODE_POSITION, MODE_FIXED = 0, 1, 2, 3
LINKS = ("hip_sled", "femur_link", "quadriceps_carriage", "ankle_ml_carriage", "ankle_flexion_link",
         "ankle_vv_link", "tibia_link")
JOINT_REVOLUTE, JOINT_PRISMATIC = 0, 1
# rig body slots in knee_solver.core.bodies order: femur, tibia, (patella is free), quadriceps
RIG_BODY_LINK = (1, 6, -1, 2)


class RigConfigError(ValueError):
    """Invalid rig configuration; the message names the file and field."""


# ---------------------------------------------------------------- configuration

@dataclass(frozen=True)
class LinkConfig:
    """Mass properties of one rig link (fixture hardware, without the bone).

    Attributes
    ----------
    mass_kg : float, kg
    com_along_axis_m : float, m
        COM distance from the link's joint pivot along its axis of reference
        (femur link: from the hip pivot toward the knee along the femoral
        long axis; tibia link: from the ankle pivot toward the knee along the
        tibial long axis; others: 0, COM at the pivot).
    inertia_transverse_kg_m2, inertia_axial_kg_m2 : float, kg m^2
        About the COM, perpendicular to and along that axis.
    """

    mass_kg: float
    com_along_axis_m: float
    inertia_transverse_kg_m2: float
    inertia_axial_kg_m2: float


@dataclass(frozen=True)
class ActuatorConfig:
    """One rig channel: joint losses, travel, actuator and servo.

    Units depend on ``kind``: prismatic channels use m, N, N s/m, N/m;
    revolute channels rad, N m, N m s/rad, N m/rad. The YAML names carry
    those units (see ``config/kks_rig.yaml``).

    Attributes
    ----------
    name, kind : str
    mode : str, one of ``free``, ``load``, ``position``, ``fixed``
    bandwidth_hz : float, Hz, -3 dB frequency of the first-order command lag
    load_limit : float, N or N m, actuator saturation
    travel_min, travel_max : float, m or rad, end stops
    damping : float, N s/m or N m s/rad, viscous joint/bearing damping
    friction : float, N or N m, Coulomb friction level
    friction_velocity : float, m/s or rad/s, tanh regularization velocity
    servo_stiffness : float, N/m or N m/rad, position-servo gain
    servo_damping_ratio : float, position-servo damping ratio
    stop_stiffness : float, N/m or N m/rad, end-stop penalty stiffness
    stop_damping : float, N s/m or N m s/rad, end-stop damping
    """

    name: str
    kind: str
    mode: str
    bandwidth_hz: float
    load_limit: float
    travel_min: float
    travel_max: float
    damping: float
    friction: float
    friction_velocity: float
    servo_stiffness: float
    servo_damping_ratio: float
    stop_stiffness: float
    stop_damping: float


@dataclass(frozen=True)
class RigConfig:
    """Frozen KKS configuration.

    Attributes
    ----------
    source : str, file the values came from (for messages and records)
    gravity_m_per_s2 : (3,) float64, m/s^2, world frame
    femur_fixture_length_m : float, m, potting cut to hip pivot along the femoral axis
    tibia_fixture_length_m : float, m, potting cut to ankle pivot along the tibial axis
    links : Mapping[str, LinkConfig], keys ``LINKS``
    actuators : Mapping[str, ActuatorConfig], keys ``CHANNELS``
    """

    source: str
    gravity_m_per_s2: np.ndarray
    femur_fixture_length_m: float
    tibia_fixture_length_m: float
    links: Mapping[str, LinkConfig]
    actuators: Mapping[str, ActuatorConfig]

    def with_modes(self, **mode_by_channel: str) -> "RigConfig":
        """Copy with some channel modes changed, e.g. ``with_modes(hip_flexion='load')``."""
        acts = dict(self.actuators)
        for name, mode in mode_by_channel.items():
            if name not in acts:
                raise RigConfigError(f"actuators.{name}: unknown channel; known: {list(CHANNELS)}")
            if mode not in MODES:
                raise RigConfigError(f"actuators.{name}.mode: {mode!r} not one of {list(MODES)}")
            acts[name] = replace(acts[name], mode=mode)
        return replace(self, actuators=acts)


_UNITS = {
    "prismatic": {"load_limit": "load_limit_n", "travel": "travel_m", "damping": "damping_n_s_per_m",
                  "friction": "friction_n", "friction_velocity": "friction_velocity_m_per_s",
                  "servo_stiffness": "servo_stiffness_n_per_m", "stop_stiffness": "stop_stiffness_n_per_m",
                  "stop_damping": "stop_damping_n_s_per_m"},
    "revolute": {"load_limit": "load_limit_n_m", "travel": "travel_rad", "damping": "damping_n_m_s_per_rad",
                 "friction": "friction_n_m", "friction_velocity": "friction_velocity_rad_per_s",
                 "servo_stiffness": "servo_stiffness_n_m_per_rad", "stop_stiffness": "stop_stiffness_n_m_per_rad",
                 "stop_damping": "stop_damping_n_m_s_per_rad"},
}
_LINK_KEYS = ("mass_kg", "com_along_axis_m", "inertia_transverse_kg_m2", "inertia_axial_kg_m2")


def default_rig_config_path() -> pathlib.Path:
    """``knee_solver/config/kks_rig.yaml`` inside this Python package."""
    return pathlib.Path(__file__).resolve().parents[1] / "config" / "kks_rig.yaml"


def _number(raw, key: str, where: str, *, positive=False, nonnegative=False) -> float:
    if key not in raw:
        raise RigConfigError(f"{where}.{key}: missing")
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        hint = " (YAML 1.1 reads 2.0e5 as text: write 2.0e+5)" if isinstance(value, str) else ""
        raise RigConfigError(f"{where}.{key}: expected a finite number, got {value!r}{hint}")
    value = float(value)
    if positive and not value > 0:
        raise RigConfigError(f"{where}.{key}: must be > 0, got {value}")
    if nonnegative and value < 0:
        raise RigConfigError(f"{where}.{key}: must be >= 0, got {value}")
    return value


def _mapping(raw, where: str, allowed: set[str]) -> Mapping:
    if not isinstance(raw, Mapping):
        raise RigConfigError(f"{where}: expected a mapping, got {type(raw).__name__}")
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise RigConfigError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    return raw


def _parse_actuator(name: str, raw, where: str) -> ActuatorConfig:
    kind = CHANNEL_KIND[name]
    units = _UNITS[kind]
    allowed = {"mode", "bandwidth_hz", "servo_damping_ratio", *units.values()}
    raw = _mapping(raw, where, allowed)
    mode = raw.get("mode")
    if mode not in MODES:
        raise RigConfigError(f"{where}.mode: {mode!r} not one of {list(MODES)}")
    travel = raw.get(units["travel"])
    if (not isinstance(travel, (list, tuple)) or len(travel) != 2
            or not all(isinstance(t, (int, float)) and math.isfinite(t) for t in travel)):
        raise RigConfigError(f"{where}.{units['travel']}: expected [min, max], got {travel!r}")
    if not travel[0] < 0.0 < travel[1]:
        raise RigConfigError(f"{where}.{units['travel']}: need min < 0 < max (0 is the mounting pose), got {travel}")
    return ActuatorConfig(
        name=name, kind=kind, mode=mode,
        bandwidth_hz=_number(raw, "bandwidth_hz", where, positive=True),
        load_limit=_number(raw, units["load_limit"], where, positive=True),
        travel_min=float(travel[0]), travel_max=float(travel[1]),
        damping=_number(raw, units["damping"], where, nonnegative=True),
        friction=_number(raw, units["friction"], where, nonnegative=True),
        friction_velocity=_number(raw, units["friction_velocity"], where, positive=True),
        servo_stiffness=_number(raw, units["servo_stiffness"], where, positive=True),
        servo_damping_ratio=_number(raw, "servo_damping_ratio", where, nonnegative=True),
        stop_stiffness=_number(raw, units["stop_stiffness"], where, positive=True),
        stop_damping=_number(raw, units["stop_damping"], where, nonnegative=True),
    )


def rig_config_from_mapping(raw: Mapping, *, source: str = "<mapping>") -> RigConfig:
    """Validate a parsed YAML mapping into a :class:`RigConfig`.

    :raises RigConfigError: naming ``source`` and the offending field.
    """
    try:
        raw = _mapping(raw, "rig", {"format", "gravity_m_per_s2", "geometry", "links", "actuators"})
        if raw.get("format") != "kneesim-rig/1":
            raise RigConfigError(f"format: expected 'kneesim-rig/1', got {raw.get('format')!r}")
        g = raw.get("gravity_m_per_s2")
        if (not isinstance(g, (list, tuple)) or len(g) != 3
                or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in g)):
            raise RigConfigError(f"gravity_m_per_s2: expected 3 numbers, got {g!r}")
        geo = _mapping(raw.get("geometry"), "geometry", {"femur_fixture_length_m", "tibia_fixture_length_m"})
        links_raw = _mapping(raw.get("links"), "links", set(LINKS))
        links = {}
        for name in LINKS:
            if name not in links_raw:
                raise RigConfigError(f"links.{name}: missing")
            entry = _mapping(links_raw[name], f"links.{name}", set(_LINK_KEYS))
            links[name] = LinkConfig(
                mass_kg=_number(entry, "mass_kg", f"links.{name}", positive=True),
                com_along_axis_m=_number(entry, "com_along_axis_m", f"links.{name}"),
                inertia_transverse_kg_m2=_number(entry, "inertia_transverse_kg_m2", f"links.{name}", nonnegative=True),
                inertia_axial_kg_m2=_number(entry, "inertia_axial_kg_m2", f"links.{name}", nonnegative=True))
        acts_raw = _mapping(raw.get("actuators"), "actuators", set(CHANNELS))
        acts = {}
        for name in CHANNELS:
            if name not in acts_raw:
                raise RigConfigError(f"actuators.{name}: missing")
            acts[name] = _parse_actuator(name, acts_raw[name], f"actuators.{name}")
        return RigConfig(
            source=source,
            gravity_m_per_s2=np.array(g, dtype=np.float64),
            femur_fixture_length_m=_number(geo, "femur_fixture_length_m", "geometry", positive=True),
            tibia_fixture_length_m=_number(geo, "tibia_fixture_length_m", "geometry", positive=True),
            links=links, actuators=acts)
    except RigConfigError as err:
        raise RigConfigError(f"{source}: {err}") from None


def load_rig_config(path: str | pathlib.Path | None = None) -> RigConfig:
    """Read and validate a rig YAML file (default: the package's ``kks_rig.yaml``).

    :raises RigConfigError: unreadable file or invalid field (named in the message).
    """
    path = pathlib.Path(path) if path is not None else default_rig_config_path()
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise RigConfigError(f"{path}: cannot read rig config: {err}") from None
    return rig_config_from_mapping(raw, source=str(path))


# ---------------------------------------------------------------- specimen data the rig needs

@dataclass(frozen=True)
class MassProperties:
    """Rigid-body mass properties in body coordinates.

    mass_kg : float, kg; com_m : (3,) float64, m; inertia_kg_m2 : (3, 3) float64 about the COM.
    """

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray


@dataclass(frozen=True)
class RigSpecimenData:
    """What mounting needs from a specimen (all in body = specimen coordinates).

    Attributes
    ----------
    side : str
    femur_landmarks_m, tibia_landmarks_m : Mapping[str, (3,) float64], m
    femur, tibia, patella : MassProperties (bone plus components)
    femur_fixture_offset_m, tibia_fixture_offset_m : float, m, joint line to potting cut
    flexion_at_mounting_rad : float, rad
    """

    side: str
    femur_landmarks_m: Mapping[str, np.ndarray]
    tibia_landmarks_m: Mapping[str, np.ndarray]
    femur: MassProperties
    tibia: MassProperties
    patella: MassProperties
    femur_fixture_offset_m: float
    tibia_fixture_offset_m: float
    flexion_at_mounting_rad: float


def rig_specimen_data_from_specimen(specimen) -> RigSpecimenData:
    """Extract :class:`RigSpecimenData` from a loaded ``Specimen``."""
    from .specimen import body_mass_properties

    props = {}
    for body in ("femur", "tibia", "patella"):
        m, c, inertia = body_mass_properties(specimen, body)
        props[body] = MassProperties(m, np.asarray(c, dtype=np.float64), np.asarray(inertia, dtype=np.float64))
    mnt = specimen.mounting
    return RigSpecimenData(
        side=specimen.side,
        femur_landmarks_m=specimen.bodies["femur"].landmarks_m,
        tibia_landmarks_m=specimen.bodies["tibia"].landmarks_m,
        femur=props["femur"], tibia=props["tibia"], patella=props["patella"],
        femur_fixture_offset_m=float(mnt["femur_fixture_offset_m"]),
        tibia_fixture_offset_m=float(mnt["tibia_fixture_offset_m"]),
        flexion_at_mounting_rad=float(mnt["flexion_at_mounting_rad"]))


# ---------------------------------------------------------------- assembled model (kernel arrays)

class RigModel(NamedTuple):
    """Arrays of the assembled rig, passed as one argument to numba kernels.

    Joint j moves link j; link frames are world-aligned at ``q = 0``.

    Attributes
    ----------
    parent : (7,) int64, parent link index (-1 world)
    jtype : (7,) int64, ``JOINT_REVOLUTE`` or ``JOINT_PRISMATIC``
    joint_offset_m : (7, 3) float64, m, joint origin in the parent link frame
    joint_axis : (7, 3) float64, unit, in the parent link frame
    ancestor : (7, 7) bool, ``ancestor[k, j]``: joint j moves link k
    link_mass_kg : (7,) float64
    link_com_m : (7, 3) float64, link frame
    link_inertia_kg_m2 : (7, 3, 3) float64, about the COM, link frame
    body_link : (4,) int64, link carrying each body slot (-1 for the free patella)
    R_link_body : (4, 3, 3) float64; p_link_body_m : (4, 3) float64
    gravity_m_per_s2 : (3,) float64
    mode : (7,) int64; bandwidth_rad_per_s, load_limit, travel_min, travel_max, damping,
    friction, friction_velocity, servo_stiffness, servo_damping, stop_stiffness, stop_damping : (7,) float64
    patella_mass_kg : (1,) float64; patella_com_m : (3,) float64; patella_inertia_kg_m2 : (3, 3) float64
    R_world_patella0 : (3, 3) float64; p_world_patella0_m : (3,) float64 (mounting pose)
    """

    parent: np.ndarray
    jtype: np.ndarray
    joint_offset_m: np.ndarray
    joint_axis: np.ndarray
    ancestor: np.ndarray
    link_mass_kg: np.ndarray
    link_com_m: np.ndarray
    link_inertia_kg_m2: np.ndarray
    body_link: np.ndarray
    R_link_body: np.ndarray
    p_link_body_m: np.ndarray
    gravity_m_per_s2: np.ndarray
    mode: np.ndarray
    bandwidth_rad_per_s: np.ndarray
    load_limit: np.ndarray
    travel_min: np.ndarray
    travel_max: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    friction_velocity: np.ndarray
    servo_stiffness: np.ndarray
    servo_damping: np.ndarray
    stop_stiffness: np.ndarray
    stop_damping: np.ndarray
    patella_mass_kg: np.ndarray
    patella_com_m: np.ndarray
    patella_inertia_kg_m2: np.ndarray
    R_world_patella0: np.ndarray
    p_world_patella0_m: np.ndarray


@dataclass(frozen=True)
class MountedRig:
    """A rig built for one specimen.

    Attributes
    ----------
    config : RigConfig
    arrays : RigModel (kernel arrays)
    hip_pivot_world_m, ankle_pivot_world_m : (3,) float64, m, at mounting
    shaft_axis_femur : (3,) float64, unit, femoral shaft (quadriceps) axis in femur body coordinates
    T_world_body0 : (4, 4, 4) float64, mounting poses of femur, tibia, patella, quadriceps
    """

    config: RigConfig
    arrays: RigModel
    hip_pivot_world_m: np.ndarray
    ankle_pivot_world_m: np.ndarray
    shaft_axis_femur: np.ndarray
    T_world_body0: np.ndarray = field(repr=False)


def _unit(v):
    return v / np.linalg.norm(v)


def _axial_inertia(axis, transverse, axial):
    a = _unit(np.asarray(axis, dtype=np.float64))
    return transverse * (np.eye(3) - np.outer(a, a)) + axial * np.outer(a, a)


def _shift_inertia(mass, com_from, com_to, inertia):
    r = com_from - com_to
    return inertia + mass * (np.dot(r, r) * np.eye(3) - np.outer(r, r))


def _combine(parts):
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(_shift_inertia(m, c, com, i) for m, c, i in parts)
    return mass, com, inertia


def build_rig(data: RigSpecimenData, config: RigConfig) -> MountedRig:
    """Mount a specimen in the rig: joint geometry, link inertias, actuator arrays.

    Parameters
    ----------
    data : RigSpecimenData
    config : RigConfig

    Returns
    -------
    MountedRig
    """
    lf = data.femur_landmarks_m
    lt = data.tibia_landmarks_m
    knee_f = 0.5 * (np.asarray(lf["medial_epicondyle"]) + np.asarray(lf["lateral_epicondyle"]))
    shaft_f = _unit(np.asarray(lf["hip_centre"]) - knee_f)
    plateau_t = 0.5 * (np.asarray(lt["medial_plateau"]) + np.asarray(lt["lateral_plateau"]))
    shaft_t = _unit(plateau_t - np.asarray(lt["ankle_centre"]))
    hip_f = knee_f + shaft_f * (data.femur_fixture_offset_m + config.femur_fixture_length_m)
    ankle_t = plateau_t - shaft_t * (data.tibia_fixture_offset_m + config.tibia_fixture_length_m)

    # mounting: tibia rotated about the femoral body y axis through the origin
    R_f_t = axis_angle_matrix(np.array([0.0, 1.0, 0.0]), data.flexion_at_mounting_rad)
    ankle_f = R_f_t @ ankle_t
    d = hip_f - ankle_f
    psi = math.atan2(d[0], d[2])  # rotate about y so that d has no x component
    R_w_f = axis_angle_matrix(np.array([0.0, 1.0, 0.0]), -psi)
    p_w_f = -(R_w_f @ ankle_f)
    R_w_t = R_w_f @ R_f_t
    p_w_t = p_w_f.copy()
    # the patella starts half way: rotated about the femoral y axis by half the mounting flexion
    # (it tracks the trochlea at roughly that rate); the solver settles it into contact.
    R_w_p = R_w_f @ axis_angle_matrix(np.array([0.0, 1.0, 0.0]), 0.5 * data.flexion_at_mounting_rad)
    p_w_p = p_w_f.copy()
    hip_w = R_w_f @ hip_f + p_w_f
    ankle_w = np.zeros(3)
    u_f = R_w_f @ shaft_f     # femoral shaft, world, toward the hip
    u_t = R_w_t @ shaft_t     # tibial long axis, world, toward the knee
    ey = np.array([0.0, 1.0, 0.0])
    vv_axis = _unit(np.cross(ey, u_t))

    # joints (link frames world-aligned at q = 0, origins at the joint points)
    origins = [hip_w, hip_w, hip_w, ankle_w, ankle_w, ankle_w, ankle_w]
    parent = np.array([-1, 0, 1, -1, 3, 4, 5], dtype=np.int64)
    jtype = np.array([JOINT_PRISMATIC, JOINT_REVOLUTE, JOINT_PRISMATIC, JOINT_PRISMATIC, JOINT_REVOLUTE,
                      JOINT_REVOLUTE, JOINT_REVOLUTE], dtype=np.int64)
    axes = np.array([[0.0, 0.0, 1.0], ey, u_f, ey, ey, vv_axis, u_t])
    offsets = np.zeros((N_DOF, 3))
    for j in range(N_DOF):
        offsets[j] = origins[j] - (origins[parent[j]] if parent[j] >= 0 else 0.0)
    ancestor = np.zeros((N_DOF, N_DOF), dtype=np.bool_)
    for k in range(N_DOF):
        j = k
        while j >= 0:
            ancestor[k, j] = True
            j = parent[j]

    # link mass properties, link frame = world axes at mounting, origin at pivot
    L = config.links

    def bone_in_link(props: MassProperties, R_w_b, p_w_b, origin):
        c = R_w_b @ props.com_m + p_w_b - origin
        return props.mass_kg, c, R_w_b @ props.inertia_kg_m2 @ R_w_b.T

    def hw(name, axis, origin_offset=np.zeros(3)):
        lc = L[name]
        c = origin_offset + (axis * lc.com_along_axis_m if axis is not None else 0.0)
        inertia = _axial_inertia(axis if axis is not None else np.array([0.0, 0.0, 1.0]),
                                 lc.inertia_transverse_kg_m2, lc.inertia_axial_kg_m2)
        return lc.mass_kg, np.asarray(c, dtype=np.float64), inertia

    link_props = [None] * N_DOF
    link_props[0] = hw("hip_sled", None)
    link_props[1] = _combine([hw("femur_link", -u_f), bone_in_link(data.femur, R_w_f, p_w_f, hip_w)])
    clamp = (R_w_f @ (knee_f + shaft_f * data.femur_fixture_offset_m) + p_w_f) - hip_w  # near the potting cut
    link_props[2] = hw("quadriceps_carriage", None, clamp)
    link_props[3] = hw("ankle_ml_carriage", None)
    link_props[4] = hw("ankle_flexion_link", u_t)
    link_props[5] = hw("ankle_vv_link", u_t)
    link_props[6] = _combine([hw("tibia_link", u_t), bone_in_link(data.tibia, R_w_t, p_w_t, ankle_w)])

    body_link = np.array(RIG_BODY_LINK, dtype=np.int64)
    R_link_body = np.zeros((4, 3, 3))
    p_link_body = np.zeros((4, 3))
    R_link_body[0], p_link_body[0] = R_w_f, p_w_f - hip_w
    R_link_body[1], p_link_body[1] = R_w_t, p_w_t - ankle_w
    R_link_body[2] = np.eye(3)
    R_link_body[3], p_link_body[3] = R_w_f, p_w_f - hip_w

    acts = [config.actuators[name] for name in CHANNELS]

    def arr(attr):
        return np.array([getattr(a, attr) for a in acts], dtype=np.float64)

    # position-servo damping from the ratio and the coordinate's own mass at mounting
    mounted = RigModel(
        parent=parent, jtype=jtype, joint_offset_m=np.ascontiguousarray(offsets),
        joint_axis=np.ascontiguousarray(axes), ancestor=ancestor,
        link_mass_kg=np.array([p[0] for p in link_props]),
        link_com_m=np.ascontiguousarray([p[1] for p in link_props], dtype=np.float64),
        link_inertia_kg_m2=np.ascontiguousarray([p[2] for p in link_props], dtype=np.float64),
        body_link=body_link, R_link_body=R_link_body, p_link_body_m=p_link_body,
        gravity_m_per_s2=np.asarray(config.gravity_m_per_s2, dtype=np.float64).copy(),
        mode=np.array([MODES.index(a.mode) for a in acts], dtype=np.int64),
        bandwidth_rad_per_s=2.0 * np.pi * arr("bandwidth_hz"),
        load_limit=arr("load_limit"), travel_min=arr("travel_min"), travel_max=arr("travel_max"),
        damping=arr("damping"), friction=arr("friction"), friction_velocity=arr("friction_velocity"),
        servo_stiffness=arr("servo_stiffness"), servo_damping=np.zeros(N_DOF),
        stop_stiffness=arr("stop_stiffness"), stop_damping=arr("stop_damping"),
        patella_mass_kg=np.array([data.patella.mass_kg]),
        patella_com_m=np.asarray(data.patella.com_m, dtype=np.float64).copy(),
        patella_inertia_kg_m2=np.asarray(data.patella.inertia_kg_m2, dtype=np.float64).copy(),
        R_world_patella0=np.ascontiguousarray(R_w_p), p_world_patella0_m=p_w_p.copy(),
    )
    M = np.zeros((N_DOF, N_DOF))
    h = np.zeros(N_DOF)
    rig_dynamics(mounted, np.zeros(N_DOF), np.zeros(N_DOF), M, h)
    zeta = arr("servo_damping_ratio")
    mounted.servo_damping[:] = 2.0 * zeta * np.sqrt(arr("servo_stiffness") * np.diag(M))

    T0 = np.zeros((4, 4, 4))
    for b, (R, p) in enumerate(((R_w_f, p_w_f), (R_w_t, p_w_t), (R_w_p, p_w_p), (R_w_f, p_w_f))):
        T0[b] = np.eye(4)
        T0[b, :3, :3] = R
        T0[b, :3, 3] = p
    return MountedRig(config=config, arrays=mounted, hip_pivot_world_m=hip_w, ankle_pivot_world_m=ankle_w,
                      shaft_axis_femur=shaft_f, T_world_body0=T0)


# ---------------------------------------------------------------- kernels

@njit(cache=True)
def _cross(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


#: shape of the temporaries of :func:`rig_links_into`
LINKS_SCRATCH_SHAPE = (5, 3, 3)


@njit(cache=True)
def rig_links(rig, q, qd, R, p, w, v, alpha_b, a_b, axis_w, origin_w):
    """Forward pass: link poses, velocities, bias accelerations (qdd = 0).

    Parameters
    ----------
    rig : RigModel
    q, qd : (7,) float64, m or rad, m/s or rad/s
    R : (7, 3, 3) out; p, w, v, alpha_b, a_b, axis_w, origin_w : (7, 3) out
        Link rotation, origin (m), angular velocity (rad/s), origin velocity
        (m/s), bias angular/linear accelerations, joint axis and joint origin
        in the world.
    """
    rig_links_into(rig, q, qd, R, p, w, v, alpha_b, a_b, axis_w, origin_w, np.empty(LINKS_SCRATCH_SHAPE))


@noalloc
def rig_links_into(rig, q, qd, R, p, w, v, alpha_b, a_b, axis_w, origin_w, scratch):
    """:func:`rig_links` with its temporaries in ``scratch`` (``LINKS_SCRATCH_SHAPE``), no allocation."""
    n = q.shape[0]
    Rj = scratch[0]
    Rp = scratch[1]
    o = scratch[2, 0]
    u = scratch[2, 1]
    r = scratch[2, 2]
    pp = scratch[3, 0]
    wp = scratch[3, 1]
    vp = scratch[3, 2]
    alp = scratch[4, 0]
    ap = scratch[4, 1]
    for k in range(n):
        par = rig.parent[k]
        for i in range(3):
            if par < 0:
                for j in range(3):
                    Rp[i, j] = 1.0 if i == j else 0.0
                pp[i] = 0.0
                wp[i] = 0.0
                vp[i] = 0.0
                alp[i] = 0.0
                ap[i] = 0.0
            else:
                for j in range(3):
                    Rp[i, j] = R[par, i, j]
                pp[i] = p[par, i]
                wp[i] = w[par, i]
                vp[i] = v[par, i]
                alp[i] = alpha_b[par, i]
                ap[i] = a_b[par, i]
        for i in range(3):
            o[i] = pp[i] + Rp[i, 0] * rig.joint_offset_m[k, 0] + Rp[i, 1] * rig.joint_offset_m[k, 1] \
                + Rp[i, 2] * rig.joint_offset_m[k, 2]
            u[i] = Rp[i, 0] * rig.joint_axis[k, 0] + Rp[i, 1] * rig.joint_axis[k, 1] + Rp[i, 2] * rig.joint_axis[k, 2]
            axis_w[k, i] = u[i]
            origin_w[k, i] = o[i]
        # w x (w x r) etc. with explicit cross products
        if rig.jtype[k] == 0:  # revolute
            c = math.cos(q[k])
            sn = math.sin(q[k])
            C = 1.0 - c
            x, y, z = u[0], u[1], u[2]
            Rj[0, 0] = c + x * x * C
            Rj[0, 1] = x * y * C - z * sn
            Rj[0, 2] = x * z * C + y * sn
            Rj[1, 0] = y * x * C + z * sn
            Rj[1, 1] = c + y * y * C
            Rj[1, 2] = y * z * C - x * sn
            Rj[2, 0] = z * x * C - y * sn
            Rj[2, 1] = z * y * C + x * sn
            Rj[2, 2] = c + z * z * C
            for i in range(3):
                for j in range(3):
                    R[k, i, j] = Rj[i, 0] * Rp[0, j] + Rj[i, 1] * Rp[1, j] + Rj[i, 2] * Rp[2, j]
                p[k, i] = o[i]
                w[k, i] = wp[i] + u[i] * qd[k]
                r[i] = o[i] - pp[i]
        else:
            for i in range(3):
                for j in range(3):
                    R[k, i, j] = Rp[i, j]
                p[k, i] = o[i] + u[i] * q[k]
                w[k, i] = wp[i]
                r[i] = p[k, i] - pp[i]
        wxr0 = wp[1] * r[2] - wp[2] * r[1]
        wxr1 = wp[2] * r[0] - wp[0] * r[2]
        wxr2 = wp[0] * r[1] - wp[1] * r[0]
        v[k, 0] = vp[0] + wxr0
        v[k, 1] = vp[1] + wxr1
        v[k, 2] = vp[2] + wxr2
        # bias: a = ap + al x r + w x (w x r)
        a_b[k, 0] = ap[0] + alp[1] * r[2] - alp[2] * r[1] + wp[1] * wxr2 - wp[2] * wxr1
        a_b[k, 1] = ap[1] + alp[2] * r[0] - alp[0] * r[2] + wp[2] * wxr0 - wp[0] * wxr2
        a_b[k, 2] = ap[2] + alp[0] * r[1] - alp[1] * r[0] + wp[0] * wxr1 - wp[1] * wxr0
        wxu0 = wp[1] * u[2] - wp[2] * u[1]
        wxu1 = wp[2] * u[0] - wp[0] * u[2]
        wxu2 = wp[0] * u[1] - wp[1] * u[0]
        if rig.jtype[k] == 0:
            alpha_b[k, 0] = alp[0] + wxu0 * qd[k]
            alpha_b[k, 1] = alp[1] + wxu1 * qd[k]
            alpha_b[k, 2] = alp[2] + wxu2 * qd[k]
        else:
            for i in range(3):
                alpha_b[k, i] = alp[i]
                v[k, i] += u[i] * qd[k]
            a_b[k, 0] += 2.0 * wxu0 * qd[k]
            a_b[k, 1] += 2.0 * wxu1 * qd[k]
            a_b[k, 2] += 2.0 * wxu2 * qd[k]


#: shape of the temporaries of :func:`rig_dynamics_from_links_into` (for n coordinates: (6, 3, n))
DYNAMICS_SCRATCH_SHAPE = (6, 3, 7)


@njit(cache=True)
def rig_dynamics_from_links(rig, q, qd, R, p, w, v, alb, ab, ax, org, M, h):
    """:func:`rig_dynamics` from the link arrays of :func:`rig_links` (same state).

    Parameters
    ----------
    rig : RigModel
    q, qd : (7,) float64
    R, p, w, v, alb, ab, ax, org : link arrays filled by :func:`rig_links`
    M : (7, 7) float64, out; h : (7,) float64, out
    """
    rig_dynamics_from_links_into(rig, q, qd, R, p, w, v, alb, ab, ax, org, M, h,
                                 np.empty((6, 3, max(q.shape[0], 3))))


@noalloc
def rig_dynamics_from_links_into(rig, q, qd, R, p, w, v, alb, ab, ax, org, M, h, scratch):
    """:func:`rig_dynamics_from_links` with its temporaries in ``scratch`` ((6, 3, max(n, 3)) for n
    coordinates, ``DYNAMICS_SCRATCH_SHAPE`` for the KKS's 7), no allocation. Every temporary is
    written before it is read."""
    n = q.shape[0]
    for a in range(n):
        h[a] = 0.0
        for b in range(n):
            M[a, b] = 0.0
    g = rig.gravity_m_per_s2
    Jv = scratch[0]
    Jw = scratch[1]
    IJ = scratch[2]
    Iw = scratch[3, :, :3]
    c = scratch[4, 0]
    rc = scratch[4, 1]
    f = scratch[4, 2]
    tau = scratch[5, 0]
    Iww = scratch[5, 1]
    for k in range(n):
        m = rig.link_mass_kg[k]
        Rk = R[k]
        Il = rig.link_inertia_kg_m2[k]
        for i in range(3):
            c[i] = p[k, i] + Rk[i, 0] * rig.link_com_m[k, 0] + Rk[i, 1] * rig.link_com_m[k, 1] \
                + Rk[i, 2] * rig.link_com_m[k, 2]
            rc[i] = c[i] - p[k, i]
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for a in range(3):
                    for b in range(3):
                        acc += Rk[i, a] * Il[a, b] * Rk[j, b]
                Iw[i, j] = acc
        for j in range(n):
            for i in range(3):
                Jv[i, j] = 0.0
                Jw[i, j] = 0.0
            if not rig.ancestor[k, j]:
                continue
            if rig.jtype[j] == 0:
                d0 = c[0] - org[j, 0]
                d1 = c[1] - org[j, 1]
                d2 = c[2] - org[j, 2]
                Jv[0, j] = ax[j, 1] * d2 - ax[j, 2] * d1
                Jv[1, j] = ax[j, 2] * d0 - ax[j, 0] * d2
                Jv[2, j] = ax[j, 0] * d1 - ax[j, 1] * d0
                for i in range(3):
                    Jw[i, j] = ax[j, i]
            else:
                for i in range(3):
                    Jv[i, j] = ax[j, i]
        wk = w[k]
        al = alb[k]
        wxr0 = wk[1] * rc[2] - wk[2] * rc[1]
        wxr1 = wk[2] * rc[0] - wk[0] * rc[2]
        wxr2 = wk[0] * rc[1] - wk[1] * rc[0]
        f[0] = m * (ab[k, 0] + al[1] * rc[2] - al[2] * rc[1] + wk[1] * wxr2 - wk[2] * wxr1 - g[0])
        f[1] = m * (ab[k, 1] + al[2] * rc[0] - al[0] * rc[2] + wk[2] * wxr0 - wk[0] * wxr2 - g[1])
        f[2] = m * (ab[k, 2] + al[0] * rc[1] - al[1] * rc[0] + wk[0] * wxr1 - wk[1] * wxr0 - g[2])
        for i in range(3):
            Iww[i] = Iw[i, 0] * wk[0] + Iw[i, 1] * wk[1] + Iw[i, 2] * wk[2]
            tau[i] = Iw[i, 0] * al[0] + Iw[i, 1] * al[1] + Iw[i, 2] * al[2]
        tau[0] += wk[1] * Iww[2] - wk[2] * Iww[1]
        tau[1] += wk[2] * Iww[0] - wk[0] * Iww[2]
        tau[2] += wk[0] * Iww[1] - wk[1] * Iww[0]
        for j in range(n):
            for i in range(3):
                IJ[i, j] = Iw[i, 0] * Jw[0, j] + Iw[i, 1] * Jw[1, j] + Iw[i, 2] * Jw[2, j]
        for a in range(n):
            if not rig.ancestor[k, a]:
                continue
            h[a] += Jv[0, a] * f[0] + Jv[1, a] * f[1] + Jv[2, a] * f[2] \
                + Jw[0, a] * tau[0] + Jw[1, a] * tau[1] + Jw[2, a] * tau[2]
            for b in range(n):
                if not rig.ancestor[k, b]:
                    continue
                M[a, b] += m * (Jv[0, a] * Jv[0, b] + Jv[1, a] * Jv[1, b] + Jv[2, a] * Jv[2, b]) \
                    + Jw[0, a] * IJ[0, b] + Jw[1, a] * IJ[1, b] + Jw[2, a] * IJ[2, b]


@njit(cache=True)
def rig_dynamics(rig, q, qd, M, h):
    """Generalized mass matrix and bias (velocity products plus gravity).

    ``M qdd + h = Q``.

    Parameters
    ----------
    rig : RigModel
    q, qd : (7,) float64
    M : (7, 7) float64, out, kg or kg m^2 (mixed)
    h : (7,) float64, out, N or N m
    """
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    w = np.empty((n, 3))
    v = np.empty((n, 3))
    alb = np.empty((n, 3))
    ab = np.empty((n, 3))
    ax = np.empty((n, 3))
    org = np.empty((n, 3))
    rig_links(rig, q, qd, R, p, w, v, alb, ab, ax, org)
    rig_dynamics_from_links(rig, q, qd, R, p, w, v, alb, ab, ax, org, M, h)


@noalloc
def rig_body_states_from_links(rig, R, p, w, v, R_out, p_out, v_out, w_out):
    """:func:`rig_body_states` from the link arrays of :func:`rig_links`."""
    for b in range(rig.body_link.shape[0]):
        k = rig.body_link[b]
        if k < 0:
            continue
        Rk = R[k]
        for i in range(3):
            for j in range(3):
                R_out[b, i, j] = Rk[i, 0] * rig.R_link_body[b, 0, j] + Rk[i, 1] * rig.R_link_body[b, 1, j] \
                    + Rk[i, 2] * rig.R_link_body[b, 2, j]
        for i in range(3):
            p_out[b, i] = p[k, i] + Rk[i, 0] * rig.p_link_body_m[b, 0] + Rk[i, 1] * rig.p_link_body_m[b, 1] \
                + Rk[i, 2] * rig.p_link_body_m[b, 2]
        r0 = p_out[b, 0] - p[k, 0]
        r1 = p_out[b, 1] - p[k, 1]
        r2 = p_out[b, 2] - p[k, 2]
        w_out[b, 0] = w[k, 0]
        w_out[b, 1] = w[k, 1]
        w_out[b, 2] = w[k, 2]
        v_out[b, 0] = v[k, 0] + w[k, 1] * r2 - w[k, 2] * r1
        v_out[b, 1] = v[k, 1] + w[k, 2] * r0 - w[k, 0] * r2
        v_out[b, 2] = v[k, 2] + w[k, 0] * r1 - w[k, 1] * r0


@njit(cache=True)
def rig_body_states(rig, q, qd, R_out, p_out, v_out, w_out):
    """Poses and velocities of the rig-carried bodies (femur, tibia, quadriceps).

    Writes rows ``body_link >= 0`` of the body arrays (the patella row is left
    untouched).

    Parameters
    ----------
    rig : RigModel
    q, qd : (7,) float64
    R_out : (n_bodies, 3, 3) float64; p_out, v_out, w_out : (n_bodies, 3) float64
    """
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    w = np.empty((n, 3))
    v = np.empty((n, 3))
    alb = np.empty((n, 3))
    ab = np.empty((n, 3))
    ax = np.empty((n, 3))
    org = np.empty((n, 3))
    rig_links(rig, q, qd, R, p, w, v, alb, ab, ax, org)
    rig_body_states_from_links(rig, R, p, w, v, R_out, p_out, v_out, w_out)


@noalloc
def rig_project_wrench_from_links(body_link, ancestor, jtype, ax, org, F_body, M_body, p_body, Q):
    """:func:`rig_project_wrench` from the joint axes and origins of :func:`rig_links`.

    ``body_link``, ``ancestor``, ``jtype``: those fields of the ``RigModel`` (the solver step
    calls this four times an increment; passing the whole 29-array ``RigModel`` to a numba
    function costs ~0.5 us a call).
    """
    n = ax.shape[0]
    for b in range(body_link.shape[0]):
        k = body_link[b]
        if k < 0:
            continue
        for j in range(n):
            if not ancestor[k, j]:
                continue
            if jtype[j] == 0:
                d0 = p_body[b, 0] - org[j, 0]
                d1 = p_body[b, 1] - org[j, 1]
                d2 = p_body[b, 2] - org[j, 2]
                m0 = M_body[b, 0] + d1 * F_body[b, 2] - d2 * F_body[b, 1]
                m1 = M_body[b, 1] + d2 * F_body[b, 0] - d0 * F_body[b, 2]
                m2 = M_body[b, 2] + d0 * F_body[b, 1] - d1 * F_body[b, 0]
                Q[j] += ax[j, 0] * m0 + ax[j, 1] * m1 + ax[j, 2] * m2
            else:
                Q[j] += ax[j, 0] * F_body[b, 0] + ax[j, 1] * F_body[b, 1] + ax[j, 2] * F_body[b, 2]


@njit(cache=True)
def rig_project_wrench(rig, q, F_body, M_body, p_body, Q):
    """Add body wrenches to the generalized forces.

    Parameters
    ----------
    rig : RigModel
    q : (7,) float64
    F_body : (n_bodies, 3) float64, N, world
    M_body : (n_bodies, 3) float64, N m, world, about each body origin
    p_body : (n_bodies, 3) float64, m, body origins (as from ``rig_body_states``)
    Q : (7,) float64, in/out, N or N m
    """
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    w = np.empty((n, 3))
    v = np.empty((n, 3))
    alb = np.empty((n, 3))
    ab = np.empty((n, 3))
    ax = np.empty((n, 3))
    org = np.empty((n, 3))
    rig_links(rig, q, np.zeros(n), R, p, w, v, alb, ab, ax, org)
    rig_project_wrench_from_links(rig.body_link, rig.ancestor, rig.jtype, ax, org, F_body, M_body, p_body, Q)


@njit(cache=True)
def rig_point_jacobian(rig, q, body, x_world, J):
    """Linear-velocity Jacobian of a point fixed to a rig body.

    Parameters
    ----------
    rig : RigModel
    q : (7,) float64
    body : int, body slot (femur 0, tibia 1, quadriceps 3)
    x_world : (3,) float64, m
    J : (3, 7) float64, out, m/s per unit rate
    """
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    w = np.empty((n, 3))
    v = np.empty((n, 3))
    alb = np.empty((n, 3))
    ab = np.empty((n, 3))
    ax = np.empty((n, 3))
    org = np.empty((n, 3))
    rig_links(rig, q, np.zeros(n), R, p, w, v, alb, ab, ax, org)
    k = rig.body_link[body]
    J[:, :] = 0.0
    for j in range(n):
        if rig.ancestor[k, j]:
            if rig.jtype[j] == 0:
                J[:, j] = _cross(ax[j], x_world - org[j])
            else:
                J[:, j] = ax[j]


@noalloc
def actuator_update(rig, cmd, act_state, dt_s):
    """Advance each channel's first-order command lag by ``dt_s`` (exact).

    Parameters
    ----------
    rig : RigModel
    cmd : (7,) float64, force/torque demand (load mode) or position demand (position mode)
    act_state : (7, 2) float64, in/out: lagged output and its rate
    dt_s : float, s
    """
    for j in range(cmd.shape[0]):
        wb = rig.bandwidth_rad_per_s[j]
        e = np.exp(-wb * dt_s)
        y_old = act_state[j, 0]
        y = cmd[j] + (y_old - cmd[j]) * e
        act_state[j, 0] = y
        act_state[j, 1] = wb * (cmd[j] - y)


@noalloc
def actuator_split_forces(rig, mode, q, qd, act_state, Q_actuator, Q_losses, load_out):
    """Actuator outputs and joint losses (damping, friction, end stops) separately.

    Parameters
    ----------
    rig : RigModel
    mode : (7,) int64, ``MODE_*`` per channel
    q, qd : (7,) float64
    act_state : (7, 2) float64, lagged output and rate
    Q_actuator : (7,) float64, out, actuator output along each coordinate, N or N m
    Q_losses : (7,) float64, out, damping, friction and end-stop forces, N or N m
    load_out : (7,) float64, out, actuator output (load cell), N or N m
    """
    for j in range(q.shape[0]):
        f_act = 0.0
        if mode[j] == 1:
            f_act = act_state[j, 0]
        elif mode[j] == 2:
            f_act = rig.servo_stiffness[j] * (act_state[j, 0] - q[j]) + rig.servo_damping[j] * (act_state[j, 1] - qd[j])
        lim = rig.load_limit[j]
        if f_act > lim:
            f_act = lim
        elif f_act < -lim:
            f_act = -lim
        load_out[j] = f_act
        Q_actuator[j] = f_act
        f = -rig.damping[j] * qd[j] - rig.friction[j] * np.tanh(qd[j] / rig.friction_velocity[j])
        if q[j] > rig.travel_max[j]:
            f -= rig.stop_stiffness[j] * (q[j] - rig.travel_max[j]) + rig.stop_damping[j] * qd[j]
        elif q[j] < rig.travel_min[j]:
            f -= rig.stop_stiffness[j] * (q[j] - rig.travel_min[j]) + rig.stop_damping[j] * qd[j]
        Q_losses[j] = f


@njit(cache=True)
def actuator_generalized_forces(rig, mode, q, qd, act_state, Q, load_out):
    """Actuator, damping, friction and end-stop generalized forces.

    Parameters
    ----------
    rig : RigModel
    mode : (7,) int64, ``MODE_*`` per channel (may differ from ``rig.mode`` in protocols)
    q, qd : (7,) float64
    act_state : (7, 2) float64, lagged output and rate
    Q : (7,) float64, in/out, N or N m
    load_out : (7,) float64, out, actuator output (load cell), N or N m
    """
    for j in range(q.shape[0]):
        f_act = 0.0
        if mode[j] == 1:
            f_act = act_state[j, 0]
        elif mode[j] == 2:
            f_act = rig.servo_stiffness[j] * (act_state[j, 0] - q[j]) + rig.servo_damping[j] * (act_state[j, 1] - qd[j])
        lim = rig.load_limit[j]
        if f_act > lim:
            f_act = lim
        elif f_act < -lim:
            f_act = -lim
        load_out[j] = f_act
        f = f_act - rig.damping[j] * qd[j] - rig.friction[j] * np.tanh(qd[j] / rig.friction_velocity[j])
        if q[j] > rig.travel_max[j]:
            f -= rig.stop_stiffness[j] * (q[j] - rig.travel_max[j]) + rig.stop_damping[j] * qd[j]
        elif q[j] < rig.travel_min[j]:
            f -= rig.stop_stiffness[j] * (q[j] - rig.travel_min[j]) + rig.stop_damping[j] * qd[j]
        Q[j] += f


# ---------------------------------------------------------------- load cells

def carriage_inertia(config: RigConfig) -> np.ndarray:
    """Inertia of each channel's carriage, upstream of its load cell, (7,) float64, kg or kg m^2.

    The carriage is the fixture hardware the channel's joint moves itself
    (``config.links``, without bone or implant: those are downstream of the
    cell, on the specimen side). Prismatic channels: its mass. Revolute
    channels: its moment of inertia about the joint axis through the pivot:
    the axial inertia for ``ankle_ie`` (the I-E stage turns about the tibial
    axis, the link's axis of reference), the transverse inertia plus
    ``m com_along_axis_m**2`` for the others (their axes are perpendicular to
    the link's axis of reference).
    """
    out = np.zeros(N_DOF)
    for j, name in enumerate(CHANNELS):
        link = config.links[LINKS[j]]
        if CHANNEL_KIND[name] == "prismatic":
            out[j] = link.mass_kg
        elif name == "ankle_ie":
            out[j] = link.inertia_axial_kg_m2
        else:
            out[j] = link.inertia_transverse_kg_m2 + link.mass_kg * link.com_along_axis_m ** 2
    return out


def load_cell_load(rig, mode, q, qd, qdd, act_state, inertia) -> np.ndarray:
    """What each channel's load cell reads, (7,) float64, N or N m along the joint axis.

    The cell sits between the actuator's carriage and the specimen fixture,
    so it reads the actuator output less what the carriage's own joint takes
    (damping, Coulomb friction, end stop) and less the force that accelerates
    the carriage::

        load_cell = f_actuator + f_losses - inertia * qdd

    for channels in load or position mode; a free or fixed channel has no
    actuator, its entry is the kernel's ``load_out`` (0 for free). The
    carriage's weight is not in the reading: the hip sled is counterbalanced
    and every cell is tared with the specimen mounted.

    Parameters
    ----------
    rig : RigModel
    mode : (7,) int64, ``MODE_*``
    q, qd : (7,) float64, coordinates and rates
    qdd : (7,) float64, coordinate accelerations (m/s^2 or rad/s^2), e.g. the
        mean over the last control tick, as the cell's anti-alias filter sees it
    act_state : (7, 2) float64, lagged actuator output and rate
    inertia : (7,) float64, :func:`carriage_inertia`
    """
    Qa = np.zeros(N_DOF)
    Qloss = np.zeros(N_DOF)
    out = np.zeros(N_DOF)
    actuator_split_forces(rig, np.ascontiguousarray(mode, dtype=np.int64), np.ascontiguousarray(q, dtype=np.float64),
                          np.ascontiguousarray(qd, dtype=np.float64), act_state, Qa, Qloss, out)
    driven = (np.asarray(mode) == MODE_LOAD) | (np.asarray(mode) == MODE_POSITION)
    cell = Qa + Qloss - np.asarray(inertia) * np.asarray(qdd)
    return np.where(driven, cell, out)
