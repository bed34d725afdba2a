"""Optotrak-style motion capture of the virtual KKS (METHODS section 7).

What is emulated
----------------
- Marker plates (IRED rigid bodies) fixed to the femoral and tibial fixtures
  and to the patella, given in body coordinates (``knee_solver.core.bodies``:
  a body's frame is the specimen frame at the reference pose).
- A camera placed in the world. Each frame it reports every marker's position
  in the camera frame with isotropic Gaussian noise: ``marker_noise_rms_m``
  is the 3-D RMS error, each camera axis gets ``sd = rms / sqrt(3)``.
- Occlusion: a marker whose normal points more than ``visibility_cone_rad``
  away from the line to the camera (or that lies behind the camera) is not
  seen: position NaN, visible false. A body with fewer than ``min_markers``
  visible markers (or collinear ones) is invalid for that frame. Line-of-sight
  blocking by other bodies is not modelled.
- A fixed frame rate on simulation time (frame ``k`` exposed at
  ``frame_phase_s + k / frame_rate_hz``) and a latency: a frame is released
  ``latency_s`` after its exposure.
- Pose reconstruction: least-squares rigid fit of the plate's marker
  geometry to the visible noisy markers (Kabsch/Horn by SVD, reflection
  safe), with its RMS residual.
- Set-up digitization: the lab digitizes each bone's anatomical landmarks
  with a stylus *in the marker frame* (noise ``digitization_noise_rms_m``,
  same 3-D RMS convention, drawn once); these define the anatomical frames,
  and Grood-Suntay kinematics follow from the measured marker-frame poses
  through ``knee_solver.core.kinematics``, as the lab computes them.

Data form
---------
- ``T_world_body``: mapping body name -> (n, 4, 4) float64 ground-truth poses
  (or (4, 4) for the stepper). Only ``femur``, ``tibia``, ``patella`` are used.
- Markers are columns in plate order (femur, tibia, patella), marker ids
  0..k-1 within each plate: ``marker_position_camera_m`` (n, m, 3) float64,
  m, NaN where hidden; ``marker_visible`` (n, m) bool.
- ``T_camera_marker``: (n, 4, 4) float64, pose of a plate's marker frame in
  the camera frame, NaN where the body is invalid.

Randomness: one ``numpy.random.Generator`` seeded from ``config.seed``;
digitization and marker noise use independent children spawned from the
seed, marker noise drawn frame after frame in exposure order, so a run is a
function of the seed and the exposure times only (batch and stepper agree).
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import yaml

from knee_solver.core.kinematics import (AnatomicalFrames, PatellofemoralKinematics, TibiofemoralKinematics,
                                         femur_frame, patella_frame, patellofemoral_kinematics, tibia_frame,
                                         tibiofemoral_kinematics)
from knee_solver.core.spatial import matrix_to_rotvec, rotvec_to_matrix

__all__ = [
    "FORMAT",
    "TRACKED_BODIES",
    "OptotrakConfigError",
    "MarkerPlate",
    "OptotrakConfig",
    "default_config_path",
    "load_optotrak_config",
    "parse_optotrak_config",
    "camera_pose",
    "exposure_times",
    "observe_markers",
    "RigidBodyFit",
    "fit_rigid_body",
    "digitize_landmarks",
    "OptotrakRecording",
    "OptotrakCamera",
    "OptotrakStepper",
    "interpolate_pose",
    "hold_last_valid",
]

FORMAT = "kneesim-optotrak/1"
TRACKED_BODIES = ("femur", "tibia", "patella")
TIME_TOLERANCE_S = 1e-9          # simulation stamps are integer nanoseconds
COLLINEAR_TOLERANCE_M = 1e-6     # second singular value of the visible marker set below this: degenerate
_UNIT_TOLERANCE = 1e-9


class OptotrakConfigError(ValueError):
    """A camera configuration with a bad field; the message names file and field."""


def _unit(v, field_name: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    if not n > _UNIT_TOLERANCE:
        raise OptotrakConfigError(f"{field_name}: zero-length direction {v.tolist()}")
    return v / n


def _readonly(a) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64).copy()
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class MarkerPlate:
    """A rigid marker body fixed to one bone.

    Parameters
    ----------
    body : str
        ``femur``, ``tibia`` or ``patella``.
    centre_m : (3,) float64, m
        Plate origin in body coordinates.
    normal : (3,) float64
        Direction the IREDs face, body coordinates (normalized here).
    u_axis : (3,) float64
        In-plane x axis of the plate, body coordinates (made orthogonal to
        ``normal`` and normalized here).
    layout_m : (k, 2) float64, m
        Marker (x, y) in the plate frame, k >= 3, not collinear.

    Attributes
    ----------
    T_body_marker : (4, 4) float64
        The plate (marker) frame in body coordinates.
    markers_marker_m : (k, 3) float64, m
        Marker positions in the marker frame (the rigid-body definition).
    markers_body_m : (k, 3) float64, m
    normal_body : (3,) float64
    """

    body: str
    centre_m: np.ndarray
    normal: np.ndarray
    u_axis: np.ndarray
    layout_m: np.ndarray
    T_body_marker: np.ndarray = field(init=False, repr=False)
    markers_marker_m: np.ndarray = field(init=False, repr=False)
    markers_body_m: np.ndarray = field(init=False, repr=False)
    normal_body: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        where = f"marker_bodies.{self.body}"
        centre = np.asarray(self.centre_m, dtype=np.float64)
        if centre.shape != (3,) or not np.all(np.isfinite(centre)):
            raise OptotrakConfigError(f"{where}.centre_m: expected 3 finite numbers, got {self.centre_m!r}")
        z = _unit(self.normal, f"{where}.normal")
        u = np.asarray(self.u_axis, dtype=np.float64)
        if u.shape != (3,):
            raise OptotrakConfigError(f"{where}.u_axis: expected 3 numbers, got {self.u_axis!r}")
        u = u - np.dot(u, z) * z
        if not np.linalg.norm(u) > 1e-6:
            raise OptotrakConfigError(f"{where}.u_axis: parallel to normal")
        x = u / np.linalg.norm(u)
        y = np.cross(z, x)
        layout = np.asarray(self.layout_m, dtype=np.float64)
        if layout.ndim != 2 or layout.shape[1] != 2 or layout.shape[0] < 3 or not np.all(np.isfinite(layout)):
            raise OptotrakConfigError(f"{where}.layout_m: expected >= 3 rows of 2 finite numbers, "
                                      f"got shape {layout.shape}")
        markers = np.column_stack([layout, np.zeros(layout.shape[0])])
        sv = np.linalg.svd(markers - markers.mean(axis=0), compute_uv=False)
        if not sv[1] > COLLINEAR_TOLERANCE_M:
            raise OptotrakConfigError(f"{where}.layout_m: markers are collinear")
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, centre
        put = object.__setattr__
        put(self, "centre_m", _readonly(centre))
        put(self, "normal", _readonly(z))
        put(self, "u_axis", _readonly(x))
        put(self, "layout_m", _readonly(layout))
        put(self, "T_body_marker", _readonly(T))
        put(self, "markers_marker_m", _readonly(markers))
        put(self, "markers_body_m", _readonly(markers @ T[:3, :3].T + centre))
        put(self, "normal_body", _readonly(z))

    @property
    def n_markers(self) -> int:
        return self.layout_m.shape[0]

    def mirrored(self) -> "MarkerPlate":
        """The same plate on the other leg (y -> -y); the layout flips so markers mirror too."""
        m = np.array([1.0, -1.0, 1.0])
        return MarkerPlate(body=self.body, centre_m=self.centre_m * m, normal=self.normal * m,
                           u_axis=self.u_axis * m, layout_m=self.layout_m * np.array([1.0, -1.0]))


def camera_pose(position_m, look_at_m, up=(0.0, 0.0, 1.0), *, where: str = "camera") -> np.ndarray:
    """``T_world_camera`` of a camera at ``position_m`` looking at ``look_at_m``.

    Camera axes: z along the optical axis (toward ``look_at_m``), x to the
    image right, y down.

    Parameters
    ----------
    position_m, look_at_m : (3,) float64, m, world
    up : (3,) float64, world direction that appears up in the image

    Returns
    -------
    (4, 4) float64
    """
    p = np.asarray(position_m, dtype=np.float64)
    target = np.asarray(look_at_m, dtype=np.float64)
    for name, v in (("position_m", p), ("look_at_m", target), ("up", np.asarray(up, dtype=np.float64))):
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise OptotrakConfigError(f"{where}.{name}: expected 3 finite numbers, got {v.tolist()}")
    z = _unit(target - p, f"{where}.look_at_m (coincides with position_m)")
    x = np.cross(z, _unit(up, f"{where}.up"))
    if not np.linalg.norm(x) > 1e-6:
        raise OptotrakConfigError(f"{where}.up: parallel to the optical axis")
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, p
    return T


@dataclass(frozen=True)
class OptotrakConfig:
    """Resolved camera configuration (see ``config/optotrak.yaml``).

    Parameters
    ----------
    seed : int
        Seed of every random draw.
    frame_rate_hz : float, Hz, > 0
    frame_phase_s : float, s
        Exposure of frame k at ``frame_phase_s + k / frame_rate_hz``.
    latency_s : float, s, >= 0
        Publication delay after exposure.
    marker_noise_rms_m : float, m, >= 0
        3-D RMS of marker noise (per axis sd = rms / sqrt(3)).
    digitization_noise_rms_m : float, m, >= 0
        3-D RMS of stylus digitization noise (per axis sd = rms / sqrt(3)).
    visibility_cone_rad : float, rad, in (0, pi]
    min_markers : int, >= 3
    camera_position_m, camera_look_at_m, camera_up : (3,) float64, world (m, m, unit)
    plates : tuple of MarkerPlate
        One per tracked body: femur, tibia, patella.
    geometry_side : {'right', 'left'}
        Leg the positions are given for; :meth:`for_side` mirrors them.
    """

    seed: int
    frame_rate_hz: float
    frame_phase_s: float
    latency_s: float
    marker_noise_rms_m: float
    digitization_noise_rms_m: float
    visibility_cone_rad: float
    min_markers: int
    camera_position_m: np.ndarray
    camera_look_at_m: np.ndarray
    camera_up: np.ndarray
    plates: tuple
    geometry_side: str = "right"

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise OptotrakConfigError(f"seed: expected a non-negative integer, got {self.seed!r}")
        checks = (("frame_rate_hz", lambda v: v > 0.0 and math.isfinite(v), "> 0"),
                  ("frame_phase_s", math.isfinite, "finite"),
                  ("latency_s", lambda v: v >= 0.0 and math.isfinite(v), ">= 0"),
                  ("marker_noise_rms_m", lambda v: v >= 0.0 and math.isfinite(v), ">= 0"),
                  ("digitization_noise_rms_m", lambda v: v >= 0.0 and math.isfinite(v), ">= 0"),
                  ("visibility_cone_rad", lambda v: 0.0 < v <= math.pi, "in (0, pi]"))
        for name, ok, what in checks:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not ok(float(value)):
                raise OptotrakConfigError(f"{name}: must be {what}, got {value!r}")
            object.__setattr__(self, name, float(value))
        if isinstance(self.min_markers, bool) or not isinstance(self.min_markers, (int, np.integer)) \
                or self.min_markers < 3:
            raise OptotrakConfigError(f"min_markers: must be an integer >= 3, got {self.min_markers!r}")
        if self.geometry_side not in ("right", "left"):
            raise OptotrakConfigError(f"geometry_side: expected 'right' or 'left', got {self.geometry_side!r}")
        names = tuple(p.body for p in self.plates)
        if names != TRACKED_BODIES:
            raise OptotrakConfigError(f"marker_bodies: expected plates for {', '.join(TRACKED_BODIES)} "
                                      f"in that order, got {', '.join(names) or 'none'}")
        for plate in self.plates:
            if plate.n_markers < self.min_markers:
                raise OptotrakConfigError(f"marker_bodies.{plate.body}.layout_m: {plate.n_markers} markers, "
                                          f"fewer than min_markers = {self.min_markers}")
        camera_pose(self.camera_position_m, self.camera_look_at_m, self.camera_up)  # validates
        for name in ("camera_position_m", "camera_look_at_m", "camera_up"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        object.__setattr__(self, "plates", tuple(self.plates))

    @property
    def T_world_camera(self) -> np.ndarray:
        """(4, 4) float64, camera frame in the world."""
        return camera_pose(self.camera_position_m, self.camera_look_at_m, self.camera_up)

    @property
    def frame_period_s(self) -> float:
        return 1.0 / self.frame_rate_hz

    @property
    def marker_noise_sd_m(self) -> float:
        """Per-axis standard deviation of marker noise, m."""
        return self.marker_noise_rms_m / math.sqrt(3.0)

    @property
    def digitization_noise_sd_m(self) -> float:
        """Per-axis standard deviation of digitization noise, m."""
        return self.digitization_noise_rms_m / math.sqrt(3.0)

    def plate(self, body: str) -> MarkerPlate:
        return self.plates[TRACKED_BODIES.index(body)]

    def for_side(self, side: str) -> "OptotrakConfig":
        """This set-up for a ``side`` knee: mirrored in world/body y when the geometry is the other leg's."""
        if side not in ("right", "left"):
            raise OptotrakConfigError(f"side: expected 'right' or 'left', got {side!r}")
        if side == self.geometry_side:
            return self
        m = np.array([1.0, -1.0, 1.0])
        return replace(self, camera_position_m=self.camera_position_m * m,
                       camera_look_at_m=self.camera_look_at_m * m, camera_up=self.camera_up * m,
                       plates=tuple(p.mirrored() for p in self.plates), geometry_side=side)


_KEYS = {"format", "seed", "frame_rate_hz", "frame_phase_s", "latency_s", "marker_noise_rms_m",
         "digitization_noise_rms_m", "visibility_cone_rad", "min_markers", "geometry_side", "camera",
         "marker_bodies"}
_CAMERA_KEYS = {"position_m", "look_at_m", "up"}
_PLATE_KEYS = {"centre_m", "normal", "u_axis", "layout_m"}


def default_config_path() -> pathlib.Path:
    """The bundled ``kks_rig/config/optotrak.yaml``."""
    return pathlib.Path(__file__).resolve().parents[1] / "config" / "optotrak.yaml"


def parse_optotrak_config(document, *, source: str = "<optotrak config>") -> OptotrakConfig:
    """Build an :class:`OptotrakConfig` from a parsed YAML document.

    Raises
    ------
    OptotrakConfigError
        Naming ``source`` and the field for any missing, unknown or invalid value.
    """
    def fail(field_name: str, reason: str):
        raise OptotrakConfigError(f"{source}: {field_name}: {reason}")

    if not isinstance(document, Mapping):
        fail("<top>", "expected a mapping")
    unknown = sorted(set(document) - _KEYS)
    if unknown:
        fail(", ".join(unknown), "unknown field(s)")
    missing = sorted(_KEYS - {"frame_phase_s", "min_markers", "geometry_side"} - set(document))
    if missing:
        fail(", ".join(missing), "missing")
    if document["format"] != FORMAT:
        fail("format", f"must be {FORMAT!r}, got {document['format']!r}")

    def number(value, name):
        if isinstance(value, bool):
            fail(name, f"not a number: {value!r}")
        try:
            return float(value)
        except (TypeError, ValueError):
            fail(name, f"not a number: {value!r}")

    def vector(value, name, length):
        if not isinstance(value, (list, tuple)) or len(value) != length:
            fail(name, f"expected a list of {length} numbers, got {value!r}")
        return np.array([number(v, name) for v in value])

    camera = document["camera"]
    if not isinstance(camera, Mapping) or set(camera) != _CAMERA_KEYS:
        fail("camera", f"expected exactly the fields {sorted(_CAMERA_KEYS)}, got {camera!r}")
    plates_raw = document["marker_bodies"]
    if not isinstance(plates_raw, Mapping):
        fail("marker_bodies", "expected a mapping of body name to plate")
    extra = sorted(set(plates_raw) - set(TRACKED_BODIES))
    if extra:
        fail(f"marker_bodies.{extra[0]}", f"unknown body; expected {', '.join(TRACKED_BODIES)}")
    plates = []
    try:
        for body in TRACKED_BODIES:
            raw = plates_raw.get(body)
            where = f"marker_bodies.{body}"
            if not isinstance(raw, Mapping):
                fail(where, "missing")
            if set(raw) != _PLATE_KEYS:
                fail(where, f"expected exactly the fields {sorted(_PLATE_KEYS)}, got {sorted(raw)}")
            layout = raw["layout_m"]
            if not isinstance(layout, (list, tuple)):
                fail(f"{where}.layout_m", "expected a list of [x, y] rows")
            plates.append(MarkerPlate(body=body, centre_m=vector(raw["centre_m"], f"{where}.centre_m", 3),
                                      normal=vector(raw["normal"], f"{where}.normal", 3),
                                      u_axis=vector(raw["u_axis"], f"{where}.u_axis", 3),
                                      layout_m=np.array([vector(r, f"{where}.layout_m", 2) for r in layout])))
        seed, min_markers = document["seed"], document.get("min_markers", 3)
        for name, value in (("seed", seed), ("min_markers", min_markers)):
            if isinstance(value, bool) or not isinstance(value, int):
                fail(name, f"expected an integer, got {value!r}")
        return OptotrakConfig(
            seed=seed,
            frame_rate_hz=number(document["frame_rate_hz"], "frame_rate_hz"),
            frame_phase_s=number(document.get("frame_phase_s", 0.0), "frame_phase_s"),
            latency_s=number(document["latency_s"], "latency_s"),
            marker_noise_rms_m=number(document["marker_noise_rms_m"], "marker_noise_rms_m"),
            digitization_noise_rms_m=number(document["digitization_noise_rms_m"], "digitization_noise_rms_m"),
            visibility_cone_rad=number(document["visibility_cone_rad"], "visibility_cone_rad"),
            min_markers=min_markers,
            camera_position_m=vector(camera["position_m"], "camera.position_m", 3),
            camera_look_at_m=vector(camera["look_at_m"], "camera.look_at_m", 3),
            camera_up=vector(camera["up"], "camera.up", 3),
            plates=tuple(plates),
            geometry_side=document.get("geometry_side", "right"),
        )
    except OptotrakConfigError as exc:
        if str(exc).startswith(source):
            raise
        raise OptotrakConfigError(f"{source}: {exc}") from None


def load_optotrak_config(path: str | pathlib.Path | None = None, **overrides) -> OptotrakConfig:
    """Read the camera configuration file (default: the bundled one).

    Parameters
    ----------
    path : path-like, optional
    **overrides
        Top-level scalar fields replacing the file's values (e.g. ``seed=3``),
        validated like the file.

    Raises
    ------
    OptotrakConfigError
        Naming the file and the field.
    """
    path = pathlib.Path(path) if path else default_config_path()
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise OptotrakConfigError(f"{path}: cannot read camera configuration: {exc}") from None
    config = parse_optotrak_config(document, source=str(path))
    if overrides:
        allowed = {"seed", "frame_rate_hz", "frame_phase_s", "latency_s", "marker_noise_rms_m",
                   "digitization_noise_rms_m", "visibility_cone_rad", "min_markers"}
        bad = sorted(set(overrides) - allowed)
        if bad:
            raise OptotrakConfigError(f"{path}: override of {', '.join(bad)}: not an overridable field")
        try:
            config = replace(config, **overrides)
        except OptotrakConfigError as exc:
            raise OptotrakConfigError(f"{path} (overridden): {exc}") from None
    return config


# ------------------------------------------------------------------ timing

def exposure_times(t_start_s: float, t_end_s: float, config: OptotrakConfig) -> tuple[np.ndarray, np.ndarray]:
    """Frames exposed in the closed interval ``[t_start_s, t_end_s]`` of simulation time.

    Returns
    -------
    frame_number : (n,) int64
    exposure_time_s : (n,) float64, s
    """
    rate, phase = config.frame_rate_hz, config.frame_phase_s
    k0 = math.ceil((t_start_s - phase - TIME_TOLERANCE_S) * rate)
    k1 = math.floor((t_end_s - phase + TIME_TOLERANCE_S) * rate)
    k = np.arange(k0, k1 + 1, dtype=np.int64)
    return k, phase + k / rate


# ------------------------------------------------------------------ camera model

def _pose_batch(name: str, T) -> np.ndarray:
    T = np.ascontiguousarray(T, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"T_world_body[{name!r}]: expected shape (n, 4, 4), got {T.shape}")
    return T


def observe_markers(config: OptotrakConfig, T_world_body: Mapping[str, np.ndarray],
                    noise_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Marker positions in the camera frame, with occlusion and (pre-drawn) noise.

    Parameters
    ----------
    config : OptotrakConfig
    T_world_body : mapping body -> (n, 4, 4) float64
        Ground-truth body poses at the exposure times (femur, tibia, patella).
    noise_m : (n, m, 3) float64, m, optional
        Noise added to every marker (drawn by the caller; zero when omitted).

    Returns
    -------
    marker_position_camera_m : (n, m, 3) float64, m, NaN where hidden
    marker_visible : (n, m) bool
    """
    poses = [_pose_batch(b, T_world_body[b]) for b in TRACKED_BODIES if b in T_world_body]
    if len(poses) != len(TRACKED_BODIES):
        missing = [b for b in TRACKED_BODIES if b not in T_world_body]
        raise ValueError(f"T_world_body: missing {', '.join(missing)}")
    n = poses[0].shape[0]
    if any(T.shape[0] != n for T in poses):
        raise ValueError(f"T_world_body: bodies have different batch sizes {[T.shape[0] for T in poses]}")
    T_camera_world = np.linalg.inv(config.T_world_camera)
    cos_cone = math.cos(config.visibility_cone_rad)
    positions, visible = [], []
    for plate, T in zip(config.plates, poses):
        T_camera_body = np.einsum("ij,njk->nik", T_camera_world, T)
        R, p = T_camera_body[:, :3, :3], T_camera_body[:, :3, 3]
        x = np.einsum("nij,kj->nki", R, plate.markers_body_m) + p[:, None, :]
        normal = np.einsum("nij,j->ni", R, plate.normal_body)
        distance = np.linalg.norm(x, axis=2)
        facing = -np.einsum("nki,ni->nk", x, normal) / np.maximum(distance, 1e-300)
        positions.append(x)
        visible.append((facing >= cos_cone) & (x[:, :, 2] > 0.0))
    x = np.concatenate(positions, axis=1)
    seen = np.concatenate(visible, axis=1)
    if noise_m is not None:
        noise_m = np.asarray(noise_m, dtype=np.float64)
        if noise_m.shape != x.shape:
            raise ValueError(f"noise_m: expected shape {x.shape}, got {noise_m.shape}")
        x = x + noise_m
    x = np.where(seen[:, :, None], x, np.nan)
    return np.ascontiguousarray(x), seen


@dataclass(frozen=True)
class RigidBodyFit:
    """Least-squares poses of one marker body over frames.

    Attributes
    ----------
    T_camera_marker : (n, 4, 4) float64, NaN where invalid
    valid : (n,) bool
    markers_used : (n,) int64
    fit_rms_m : (n,) float64, m, RMS marker residual (NaN where invalid)
    """

    T_camera_marker: np.ndarray
    valid: np.ndarray
    markers_used: np.ndarray
    fit_rms_m: np.ndarray


def fit_rigid_body(reference_m: np.ndarray, measured_m: np.ndarray, visible: np.ndarray | None = None, *,
                   min_markers: int = 3) -> RigidBodyFit:
    """Kabsch (Horn) fit of a rigid marker set, batched over frames.

    Finds ``R, p`` minimizing ``sum_i |R a_i + p - b_i|^2`` over visible
    markers: centroids, ``H = sum a_i' b_i'^T = U S V^T``,
    ``R = V diag(1, 1, det(V U^T)) U^T`` (the sign fix rejects reflections).

    Parameters
    ----------
    reference_m : (k, 3) float64, m
        Marker positions in the marker frame (the rigid-body definition).
    measured_m : (n, k, 3) float64, m
        Measured positions (NaN allowed where not visible).
    visible : (n, k) bool, optional
        Default: where ``measured_m`` is finite.
    min_markers : int
        Fewer visible markers, or collinear ones, make the frame invalid.

    Returns
    -------
    RigidBodyFit
    """
    a = np.ascontiguousarray(reference_m, dtype=np.float64)
    b = np.ascontiguousarray(measured_m, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"reference_m: expected shape (k, 3), got {a.shape}")
    if b.ndim != 3 or b.shape[1:] != a.shape:
        raise ValueError(f"measured_m: expected shape (n, {a.shape[0]}, 3), got {b.shape}")
    if visible is None:
        visible = np.all(np.isfinite(b), axis=2)
    visible = np.asarray(visible, dtype=bool)
    if visible.shape != b.shape[:2]:
        raise ValueError(f"visible: expected shape {b.shape[:2]}, got {visible.shape}")
    visible = visible & np.all(np.isfinite(b), axis=2)
    w = visible.astype(np.float64)
    count = w.sum(axis=1)
    safe = np.maximum(count, 1.0)
    b0 = np.where(visible[:, :, None], b, 0.0)
    ca = (w[:, :, None] * a[None]).sum(axis=1) / safe[:, None]
    cb = (w[:, :, None] * b0).sum(axis=1) / safe[:, None]
    A = (a[None] - ca[:, None, :]) * w[:, :, None]
    B = (b0 - cb[:, None, :]) * w[:, :, None]
    spread = np.linalg.svd(A, compute_uv=False)[:, 1]
    H = np.einsum("nki,nkj->nij", A, B)
    U, _, Vt = np.linalg.svd(H)
    V = np.swapaxes(Vt, 1, 2)
    d = np.sign(np.linalg.det(V @ np.swapaxes(U, 1, 2)))
    d[d == 0.0] = 1.0
    V[:, :, 2] *= d[:, None]
    R = V @ np.swapaxes(U, 1, 2)
    p = cb - np.einsum("nij,nj->ni", R, ca)
    residual = np.einsum("nij,kj->nki", R, a) + p[:, None, :] - b0
    rms = np.sqrt((w * np.sum(residual ** 2, axis=2)).sum(axis=1) / safe)
    valid = (count >= min_markers) & (spread > COLLINEAR_TOLERANCE_M)
    T = np.zeros((b.shape[0], 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = p
    T[:, 3, 3] = 1.0
    T[~valid] = np.nan
    rms[~valid] = np.nan
    return RigidBodyFit(T_camera_marker=T, valid=valid, markers_used=count.astype(np.int64), fit_rms_m=rms)


def digitize_landmarks(landmarks_body_m: Mapping[str, np.ndarray], T_body_marker: np.ndarray, noise_sd_m: float,
                       rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Stylus digitization: landmarks expressed in the marker frame, with noise.

    Parameters
    ----------
    landmarks_body_m : mapping name -> (3,) float64, m, body coordinates
    T_body_marker : (4, 4) float64
    noise_sd_m : float, m, per-axis standard deviation
    rng : numpy.random.Generator
        Draws in sorted landmark-name order, 3 normals per landmark.

    Returns
    -------
    dict name -> (3,) float64, m, marker-frame coordinates
    """
    T_marker_body = np.linalg.inv(np.asarray(T_body_marker, dtype=np.float64))
    out = {}
    for name in sorted(landmarks_body_m):
        x = np.asarray(landmarks_body_m[name], dtype=np.float64)
        if x.shape != (3,) or not np.all(np.isfinite(x)):
            raise ValueError(f"landmarks_m.{name}: expected 3 finite numbers, got {x!r}")
        out[name] = T_marker_body[:3, :3] @ x + T_marker_body[:3, 3] + noise_sd_m * rng.standard_normal(3)
    return out


def _nan_tf(side: str, n: int) -> TibiofemoralKinematics:
    return TibiofemoralKinematics(side, *(np.full(n, np.nan) for _ in range(6)))


def _nan_pf(side: str, n: int) -> PatellofemoralKinematics:
    return PatellofemoralKinematics(side, *(np.full(n, np.nan) for _ in range(7)))


_TF_FIELDS = ("flexion_rad", "varus_rad", "internal_rad", "medial_m", "anterior_m", "superior_m")
_PF_FIELDS = ("flexion_rad", "tilt_lateral_rad", "spin_lateral_rad", "shift_lateral_m", "anterior_m",
              "superior_m", "flexion_to_tibia_rad")


def _scatter(target, rows: np.ndarray, source, fields) -> None:
    for f in fields:
        getattr(target, f)[rows] = getattr(source, f)


@dataclass(frozen=True)
class OptotrakRecording:
    """Frames of the virtual camera (arrays over n frames).

    Attributes
    ----------
    frame_number : (n,) int64
    exposure_time_s : (n,) float64, s
    marker_body : tuple of str, (m,)
        Plate of each marker column.
    marker_id : (m,) int64
        Marker number within its plate.
    marker_position_camera_m : (n, m, 3) float64, m, NaN where hidden
    marker_visible : (n, m) bool
    bodies : mapping body -> RigidBodyFit
    tibiofemoral : TibiofemoralKinematics, (n,) arrays, NaN where femur or tibia invalid
    patellofemoral : PatellofemoralKinematics, (n,) arrays, NaN where femur or patella invalid
        (``flexion_to_tibia_rad`` also needs the tibia)
    kinematics_valid : (n,) bool
        All three bodies valid.
    """

    frame_number: np.ndarray
    exposure_time_s: np.ndarray
    marker_body: tuple
    marker_id: np.ndarray
    marker_position_camera_m: np.ndarray
    marker_visible: np.ndarray
    bodies: Mapping[str, RigidBodyFit]
    tibiofemoral: TibiofemoralKinematics
    patellofemoral: PatellofemoralKinematics
    kinematics_valid: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.frame_number.shape[0])


class OptotrakCamera:
    """The set-up camera: plates, digitized landmarks and the noise stream.

    Parameters
    ----------
    config : OptotrakConfig
        Mirrored automatically to ``side`` (see :meth:`OptotrakConfig.for_side`).
    landmarks_m_by_body : mapping body -> (mapping landmark -> (3,) float64, m)
        True landmarks in body coordinates (a specimen's ``landmarks_m``).
    side : {'right', 'left'}

    Attributes
    ----------
    config : OptotrakConfig (for this side)
    digitized_landmarks_m : dict body -> dict landmark -> (3,) float64, marker frame, m
    frames : AnatomicalFrames
        Anatomical frames in each plate's marker frame, from the digitized landmarks.
    """

    def __init__(self, config: OptotrakConfig, landmarks_m_by_body: Mapping[str, Mapping[str, np.ndarray]],
                 side: str):
        self.config = config.for_side(side)
        self.side = side
        digitization_seq, noise_seq = np.random.SeedSequence(self.config.seed).spawn(2)
        digitization_rng = np.random.default_rng(digitization_seq)
        self.noise_rng = np.random.default_rng(noise_seq)
        for body in TRACKED_BODIES:
            if body not in landmarks_m_by_body:
                raise ValueError(f"bodies.{body}.landmarks_m: missing")
        self.digitized_landmarks_m = {
            body: digitize_landmarks(landmarks_m_by_body[body], self.config.plate(body).T_body_marker,
                                     self.config.digitization_noise_sd_m, digitization_rng)
            for body in TRACKED_BODIES}
        self.frames = AnatomicalFrames(side=side,
                                       T_femur_anat=femur_frame(self.digitized_landmarks_m["femur"], side),
                                       T_tibia_anat=tibia_frame(self.digitized_landmarks_m["tibia"], side),
                                       T_patella_anat=patella_frame(self.digitized_landmarks_m["patella"], side))
        self.marker_body = tuple(p.body for p in self.config.plates for _ in range(p.n_markers))
        self.marker_id = np.concatenate([np.arange(p.n_markers) for p in self.config.plates]).astype(np.int64)
        self._columns = {}
        start = 0
        for p in self.config.plates:
            self._columns[p.body] = slice(start, start + p.n_markers)
            start += p.n_markers

    @property
    def n_markers(self) -> int:
        return len(self.marker_body)

    def draw_noise(self, n_frames: int) -> np.ndarray:
        """Next ``n_frames`` frames of marker noise, (n, m, 3) float64, m."""
        return self.config.marker_noise_sd_m * self.noise_rng.standard_normal((n_frames, self.n_markers, 3))

    def measure(self, frame_number, exposure_time_s, T_world_body: Mapping[str, np.ndarray]) -> OptotrakRecording:
        """Expose, reconstruct and compute kinematics for a batch of frames.

        Draws the next frames of noise from the camera's stream, so call it
        with frames in exposure order.

        Parameters
        ----------
        frame_number : (n,) int
        exposure_time_s : (n,) float64, s
        T_world_body : mapping body -> (n, 4, 4) float64
            Ground-truth poses at the exposure times.

        Returns
        -------
        OptotrakRecording
        """
        frame_number = np.atleast_1d(np.asarray(frame_number, dtype=np.int64))
        exposure_time_s = np.atleast_1d(np.asarray(exposure_time_s, dtype=np.float64))
        n = frame_number.shape[0]
        if exposure_time_s.shape != (n,):
            raise ValueError(f"exposure_time_s: expected shape ({n},), got {exposure_time_s.shape}")
        for body in TRACKED_BODIES:
            if body in T_world_body and np.shape(T_world_body[body])[0] != n:
                raise ValueError(f"T_world_body[{body!r}]: {np.shape(T_world_body[body])[0]} poses for {n} frames")
        x, seen = observe_markers(self.config, T_world_body, self.draw_noise(n))
        return self.reconstruct(frame_number, exposure_time_s, x, seen)

    def reconstruct(self, frame_number: np.ndarray, exposure_time_s: np.ndarray,
                    marker_position_camera_m: np.ndarray, marker_visible: np.ndarray) -> OptotrakRecording:
        """Poses and kinematics from observed markers (the lab's processing).

        Parameters
        ----------
        frame_number : (n,) int64
        exposure_time_s : (n,) float64, s
        marker_position_camera_m : (n, m, 3) float64, m
        marker_visible : (n, m) bool
        """
        n = frame_number.shape[0]
        fits = {body: fit_rigid_body(self.config.plate(body).markers_marker_m,
                                     marker_position_camera_m[:, cols], marker_visible[:, cols],
                                     min_markers=self.config.min_markers)
                for body, cols in self._columns.items()}
        f, t, p = fits["femur"], fits["tibia"], fits["patella"]
        tf, pf = _nan_tf(self.side, n), _nan_pf(self.side, n)
        rows = np.flatnonzero(f.valid & t.valid)
        if rows.size:
            _scatter(tf, rows, tibiofemoral_kinematics(f.T_camera_marker[rows], t.T_camera_marker[rows],
                                                       self.frames), _TF_FIELDS)
        rows = np.flatnonzero(f.valid & p.valid)
        if rows.size:
            with_tibia = t.valid[rows]
            T_tib = np.where(with_tibia[:, None, None], t.T_camera_marker[rows], np.eye(4))
            pk = patellofemoral_kinematics(f.T_camera_marker[rows], p.T_camera_marker[rows], self.frames, T_tib)
            pk.flexion_to_tibia_rad[~with_tibia] = np.nan
            _scatter(pf, rows, pk, _PF_FIELDS)
        return OptotrakRecording(frame_number=frame_number, exposure_time_s=exposure_time_s,
                                 marker_body=self.marker_body, marker_id=self.marker_id,
                                 marker_position_camera_m=marker_position_camera_m, marker_visible=marker_visible,
                                 bodies=fits, tibiofemoral=tf, patellofemoral=pf,
                                 kinematics_valid=f.valid & t.valid & p.valid)

    def record(self, t_start_s: float, t_end_s: float, pose_at) -> OptotrakRecording:
        """Every frame exposed in ``[t_start_s, t_end_s]``; ``pose_at(t (n,)) -> {body: (n, 4, 4)}``."""
        k, t = exposure_times(t_start_s, t_end_s, self.config)
        return self.measure(k, t, pose_at(t))


# ------------------------------------------------------------------ stepping on simulation time

def interpolate_pose(T0: np.ndarray, T1: np.ndarray, fraction: float) -> np.ndarray:
    """Pose between two poses: linear in position, geodesic in rotation.

    Parameters
    ----------
    T0, T1 : (4, 4) float64
    fraction : float in [0, 1]; 0 gives ``T0``, 1 gives ``T1`` exactly.

    Returns
    -------
    (4, 4) float64
    """
    if fraction <= 0.0:
        return np.array(T0, dtype=np.float64)
    if fraction >= 1.0:
        return np.array(T1, dtype=np.float64)
    R0, R1 = np.ascontiguousarray(T0[:3, :3]), np.ascontiguousarray(T1[:3, :3])
    delta = matrix_to_rotvec(np.ascontiguousarray(R0.T @ R1))
    T = np.eye(4)
    T[:3, :3] = R0 @ rotvec_to_matrix(fraction * delta)
    T[:3, 3] = (1.0 - fraction) * T0[:3, 3] + fraction * T1[:3, 3]
    return T


def hold_last_valid(values: np.ndarray, valid: np.ndarray, last: float = math.nan) -> tuple[np.ndarray, float]:
    """Replace invalid entries by the last valid value before them.

    Parameters
    ----------
    values : (n,) float64
    valid : (n,) bool
    last : float
        Value held before the first valid entry.

    Returns
    -------
    held : (n,) float64
    last : float, the value to hold into the next batch
    """
    values = np.asarray(values, dtype=np.float64)
    out = np.empty_like(values)
    for i in range(values.shape[0]):
        if valid[i] and math.isfinite(values[i]):
            last = float(values[i])
        out[i] = last
    return out, last


class OptotrakStepper:
    """Per-sample driver for a node: ground-truth samples in, released frames out.

    Feed ground-truth poses as they arrive (non-decreasing simulation time);
    frames exposed between two samples see the pose interpolated between them
    (:func:`interpolate_pose`); a frame is released once a sample at or after
    ``exposure + latency_s`` has arrived. No frame is exposed before the first
    sample.

    Kinematics of released frames hold the last valid values where a body is
    invalid (``kinematics_valid`` says which), as ``KneeKinematics`` documents.
    """

    def __init__(self, camera: OptotrakCamera):
        self.camera = camera
        self.reset()

    def reset(self) -> None:
        """Forget samples and pending frames (e.g. after the simulation was reset); the noise stream continues."""
        self._t_prev_s: float | None = None
        self._T_prev: dict[str, np.ndarray] | None = None
        self._next_frame: int | None = None
        self._pending: list[OptotrakRecording] = []
        self._held = {("tf", f): math.nan for f in _TF_FIELDS}
        self._held.update({("pf", f): math.nan for f in _PF_FIELDS})

    @property
    def pending(self) -> int:
        """Frames exposed but not yet released."""
        return sum(r.n_frames for r in self._pending)

    @property
    def last_sample_time_s(self) -> float | None:
        """Simulation time of the latest sample pushed (None after a reset)."""
        return self._t_prev_s

    def push(self, t_s: float, T_world_body: Mapping[str, np.ndarray]) -> OptotrakRecording | None:
        """Add a ground-truth sample; return the frames released by time ``t_s`` (None if none).

        Parameters
        ----------
        t_s : float, s, simulation time of the sample (non-decreasing)
        T_world_body : mapping body -> (4, 4) float64

        Raises
        ------
        ValueError
            When ``t_s`` is earlier than the previous sample (call :meth:`reset` first).
        """
        cfg = self.camera.config
        current = {}
        for body in TRACKED_BODIES:
            if body not in T_world_body:
                raise ValueError(f"T_world_body: missing {body}")
            T = np.asarray(T_world_body[body], dtype=np.float64)
            if T.shape != (4, 4):
                raise ValueError(f"T_world_body[{body!r}]: expected shape (4, 4), got {T.shape}")
            current[body] = T
        if self._t_prev_s is not None and t_s < self._t_prev_s - TIME_TOLERANCE_S:
            raise ValueError(f"t_s: {t_s} s is before the previous sample {self._t_prev_s} s")
        if self._next_frame is None:
            self._next_frame = math.ceil((t_s - cfg.frame_phase_s - TIME_TOLERANCE_S) * cfg.frame_rate_hz)
        numbers, times, poses = [], [], {b: [] for b in TRACKED_BODIES}
        while True:
            t_k = cfg.frame_phase_s + self._next_frame / cfg.frame_rate_hz
            if t_k > t_s + TIME_TOLERANCE_S:
                break
            if self._t_prev_s is None or t_s - self._t_prev_s <= TIME_TOLERANCE_S:
                fraction = 1.0
            else:
                fraction = (t_k - self._t_prev_s) / (t_s - self._t_prev_s)
            for body in TRACKED_BODIES:
                T0 = self._T_prev[body] if self._T_prev is not None else current[body]
                poses[body].append(interpolate_pose(T0, current[body], fraction))
            numbers.append(self._next_frame)
            times.append(t_k)
            self._next_frame += 1
        if numbers:
            self._pending.append(self.camera.measure(np.array(numbers), np.array(times),
                                                     {b: np.array(v) for b, v in poses.items()}))
        self._t_prev_s, self._T_prev = t_s, current
        return self._release(t_s)

    def _release(self, t_s: float) -> OptotrakRecording | None:
        ready = []
        while self._pending:
            rec = self._pending[0]
            due = rec.exposure_time_s + self.camera.config.latency_s <= t_s + TIME_TOLERANCE_S
            if due.all():
                ready.append(self._pending.pop(0))
                continue
            if due.any():
                cut = int(np.count_nonzero(due))
                ready.append(_slice_recording(rec, slice(0, cut)))
                self._pending[0] = _slice_recording(rec, slice(cut, None))
            break
        if not ready:
            return None
        out = ready[0] if len(ready) == 1 else _concat_recordings(ready)
        return self._hold(out)

    def _hold(self, rec: OptotrakRecording) -> OptotrakRecording:
        valid = rec.kinematics_valid
        tf, pf = {}, {}
        for f in _TF_FIELDS:
            tf[f], self._held[("tf", f)] = hold_last_valid(getattr(rec.tibiofemoral, f), valid, self._held[("tf", f)])
        for f in _PF_FIELDS:
            pf[f], self._held[("pf", f)] = hold_last_valid(getattr(rec.patellofemoral, f), valid,
                                                           self._held[("pf", f)])
        return replace(rec, tibiofemoral=TibiofemoralKinematics(rec.tibiofemoral.side, **tf),
                       patellofemoral=PatellofemoralKinematics(rec.patellofemoral.side, **pf))


def _slice_recording(rec: OptotrakRecording, s: slice) -> OptotrakRecording:
    fits = {b: RigidBodyFit(f.T_camera_marker[s], f.valid[s], f.markers_used[s], f.fit_rms_m[s])
            for b, f in rec.bodies.items()}
    tf = TibiofemoralKinematics(rec.tibiofemoral.side, *(getattr(rec.tibiofemoral, f)[s] for f in _TF_FIELDS))
    pf = PatellofemoralKinematics(rec.patellofemoral.side, *(getattr(rec.patellofemoral, f)[s] for f in _PF_FIELDS))
    return OptotrakRecording(rec.frame_number[s], rec.exposure_time_s[s], rec.marker_body, rec.marker_id,
                             rec.marker_position_camera_m[s], rec.marker_visible[s], fits, tf, pf,
                             rec.kinematics_valid[s])


def _concat_recordings(recs: list[OptotrakRecording]) -> OptotrakRecording:
    first = recs[0]
    cat = np.concatenate
    fits = {b: RigidBodyFit(cat([r.bodies[b].T_camera_marker for r in recs]), cat([r.bodies[b].valid for r in recs]),
                            cat([r.bodies[b].markers_used for r in recs]), cat([r.bodies[b].fit_rms_m for r in recs]))
            for b in first.bodies}
    tf = TibiofemoralKinematics(first.tibiofemoral.side,
                                *(cat([getattr(r.tibiofemoral, f) for r in recs]) for f in _TF_FIELDS))
    pf = PatellofemoralKinematics(first.patellofemoral.side,
                                  *(cat([getattr(r.patellofemoral, f) for r in recs]) for f in _PF_FIELDS))
    return OptotrakRecording(cat([r.frame_number for r in recs]), cat([r.exposure_time_s for r in recs]),
                             first.marker_body, first.marker_id, cat([r.marker_position_camera_m for r in recs]),
                             cat([r.marker_visible for r in recs]), fits, tf, pf,
                             cat([r.kinematics_valid for r in recs]))
