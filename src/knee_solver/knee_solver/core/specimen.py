"""Load and validate a specimen directory (format ``kneesim-specimen/1``).

The file format is specified in ``docs/specimen_format.md``. Loading reads
``specimen.yaml`` and every mesh it names, checks everything, and either
returns a :class:`Specimen` or raises one :class:`SpecimenError` that lists
every problem found as (file, field, reason).

Data form
---------
All arrays are float64, C-contiguous and read-only; all points are in the
specimen frame (REP 103: x anterior, y left, z superior, metres), which is
also every body's frame at the reference pose. Meshes are ``trimesh.Trimesh``
in metres.

- ``Body.com_m``: (3,), ``Body.inertia_kg_m2``: (3, 3) about the COM.
- ``Ligament.origin_m`` / ``insertion_m``: (n_fibres, 3), one row per
  parallel fibre; each fibre has stiffness ``linear_stiffness / n_fibres``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import re
import types
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import trimesh
import yaml

from .bodies import BODY_NAMES
from .geometry.mesh_queries import signed_distance_m

FORMAT = "kneesim-specimen/1"
SI_UNITS = {"length": "m", "force": "N", "angle": "rad", "mass": "kg", "pressure": "Pa"}
MESH_BODIES = ("femur", "tibia", "patella")          # bodies with a bone mesh
REQUIRED_LANDMARKS = {
    "femur": ("hip_centre", "medial_epicondyle", "lateral_epicondyle"),
    "tibia": ("ankle_centre", "medial_plateau", "lateral_plateau"),
    "patella": ("superior_pole", "inferior_pole", "medial_border", "lateral_border"),
}
REPRESENTATIONS = ("spring", "fibre_reinforced")
WRAP_TYPES = ("cylinder", "sphere", "ellipsoid")
COMPARTMENTS = ("medial", "lateral", "patellofemoral", "post_cam", "other")
LAW_TYPES = ("linear", "nonlinear")
ATTACHMENT_MAX_DEPTH_M = 0.001   # deeper than this inside its own bone is an error
#: Plausibility limits (SI): a value beyond them is an error naming the field, most often a
#: file written in other units (mm, g) or a typo. Bodies are bones with implants, at most a
#: whole thigh segment (DM.osim's femur_r is 9.3 kg).
PLAUSIBLE = {"mass_kg": 50.0, "reference_strain": 0.5, "linear_stiffness": 1.0e6, "slack_length": 0.5,
             "attachment_outside_m": 0.05}
DEFAULT_SPREAD_M = 0.002
DEFAULT_TRANSITION_STRAIN = 0.06
DEFAULT_DAMPING_N_S_PER_STRAIN = 0.003
SLAVE_REGION_KEYS = tuple(
    f"{axis}_{bound}_m" for axis in "xyz" for bound in ("min", "max")
) + tuple(f"normal_{axis}_{bound}" for axis in "xyz" for bound in ("min", "max"))

_TOP_KEYS = {"format": True, "name": True, "description": False, "side": True,
             "units": True, "bodies": True, "components": False, "ligaments": True,
             "wrapping_surfaces": False, "contact_pairs": True, "mounting": True,
             "frames": False}
_BODY_KEYS = {"mesh": True, "mass_kg": True, "com_m": True, "inertia_kg_m2": True,
              "landmarks_m": True}
_COMPONENT_KEYS = {"body": True, "mesh": True, "material": True, "mass_kg": False,
                   "articular_mesh": False}
_MATERIAL_KEYS = {"name": True, "elastic_modulus": True, "poissons_ratio": True,
                  "density": True}
_LIGAMENT_KEYS = {"name": True, "bundle": True, "representation": True, "fibres": False,
                  "origin": True, "insertion": True, "spread_m": False,
                  "linear_stiffness": True, "reference_strain": False,
                  "slack_length": False, "transition_strain": False,
                  "damping_coefficient": False, "wrap": False, "via_nodes": False,
                  "recruitment_lengths_m": False}
_ATTACH_KEYS = {"body": True, "point_m": False, "points_m": False}
_WRAP_KEYS = {"name": True, "body": True, "type": True, "centre_m": True, "axis": False,
              "radius_m": False, "radii_m": False, "axes": False}
_FRAME_KEYS = {"body": True, "position_m": True, "rotation": True}
ROTATION_TOLERANCE = 1e-6   # |R^T R - I| and |det R - 1| allowed for a stated rotation
_PAIR_KEYS = {"name": True, "compartment": True, "master": True, "slave": True,
              "slave_region": False, "law": True, "friction_coefficient": True}
_LAW_KEYS = {"type": True, "elastic_modulus": True, "poissons_ratio": True,
             "thickness": True}
_MOUNTING_KEYS = {"femur_fixture_offset_m": True, "tibia_fixture_offset_m": True,
                  "flexion_at_mounting_rad": True}


# ---------------------------------------------------------------- data types

@dataclass(frozen=True)
class SpecimenIssue:
    """One problem found in a specimen: where it is and what is wrong."""

    file: str
    field: str
    reason: str

    def __str__(self) -> str:
        return f"{self.file}: {self.field}: {self.reason}"


class SpecimenError(ValueError):
    """A specimen failed validation; ``issues`` lists every problem found."""

    def __init__(self, issues):
        self.issues = tuple(issues)
        lines = "\n".join(f"  - {issue}" for issue in self.issues)
        super().__init__(f"{len(self.issues)} problem(s) in specimen:\n{lines}")


@dataclass(frozen=True)
class Body:
    """A rigid bone: mesh, mass properties and digitized landmarks.

    Attributes
    ----------
    mesh : trimesh.Trimesh, m, specimen frame
    mass_kg : float, kg, bone only (see :func:`body_mass_properties`)
    com_m : (3,) float64, m
    inertia_kg_m2 : (3, 3) float64, kg m^2, about the COM, specimen axes
    landmarks_m : Mapping[str, (3,) float64], m
    """

    name: str
    mesh: trimesh.Trimesh
    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray
    landmarks_m: Mapping[str, np.ndarray]


@dataclass(frozen=True)
class Component:
    """Articular geometry (implant or cartilage) fixed to a body."""

    name: str
    body: str
    mesh: trimesh.Trimesh
    material: Mapping[str, Any]
    mass_kg: float
    #: Indices of the faces of ``mesh`` that articulate when the component is a
    #: thin shell backed by bone (``articular_mesh`` in the file), else None.
    articular_faces: np.ndarray | None = None


@dataclass(frozen=True)
class Ligament:
    """One ligament bundle as parallel tension-only fibres (Blankevoort 1991).

    Attributes
    ----------
    origin_m, insertion_m : (n_fibres, 3) float64, m, specimen frame
    linear_stiffness_n_per_strain : float, N per unit strain, whole bundle
    reference_strain : float or None, strain at the reference pose, or at the fibres'
        recruitment lengths when ``recruitment_length_m`` is given
    slack_length_m : float or None, m (exactly one of the two is set)
    recruitment_length_m : (n_fibres,) float64 or None, m: per fibre, the length at which it
        has ``reference_strain`` (default: its length at the reference pose)
    transition_strain : float, strain where the toe region ends (2 eps_l)
    damping_coefficient_n_s_per_strain : float, N s per unit strain rate
    wrap : tuple of wrapping-surface names, in order
    via_nodes : int, mid-nodes of the springs in series
    """

    name: str
    bundle: str
    representation: str
    origin_body: str
    origin_m: np.ndarray
    insertion_body: str
    insertion_m: np.ndarray
    linear_stiffness_n_per_strain: float
    reference_strain: float | None
    slack_length_m: float | None
    transition_strain: float
    damping_coefficient_n_s_per_strain: float
    wrap: tuple[str, ...]
    via_nodes: int
    recruitment_length_m: np.ndarray | None = None

    @property
    def n_fibres(self) -> int:
        return int(self.origin_m.shape[0])

    @property
    def reference_length_m(self) -> np.ndarray:
        """(n_fibres,) float64, m: straight-line fibre lengths at the reference pose."""
        return np.linalg.norm(self.insertion_m - self.origin_m, axis=1)


@dataclass(frozen=True)
class WrapSurface:
    """Analytic wrapping obstacle fixed to a body.

    ``axis`` (unit, (3,)) and ``radius_m`` for cylinders; ``radius_m`` for
    spheres; ``radii_m`` ((3,), semi-axis lengths) and ``axes`` ((3, 3)
    rotation whose columns are the semi-axis directions in the body frame;
    identity when the file gives none) for ellipsoids.
    """

    name: str
    body: str
    kind: str
    centre_m: np.ndarray
    axis: np.ndarray | None
    radius_m: float | None
    radii_m: np.ndarray | None
    axes: np.ndarray | None = None


@dataclass(frozen=True)
class NamedFrame:
    """A named frame fixed to a body (e.g. an implant's coordinate system).

    Attributes
    ----------
    body : str, femur | tibia | patella
    T_body_frame : (4, 4) float64, pose of the frame in the body (= specimen
        frame at the reference pose), m
    """

    name: str
    body: str
    T_body_frame: np.ndarray


@dataclass(frozen=True)
class ContactLaw:
    """Elastic-foundation pressure-overclosure law.

    ``linear``: p = K d / h; ``nonlinear``: p = -K ln(1 - d / h), with
    K = :attr:`foundation_modulus_pa`, d the penetration and h the layer
    thickness.
    """

    kind: str
    elastic_modulus_pa: float
    poissons_ratio: float
    thickness_m: float

    @property
    def foundation_modulus_pa(self) -> float:
        """E (1 - nu) / ((1 + nu)(1 - 2 nu)), Pa."""
        nu = self.poissons_ratio
        return self.elastic_modulus_pa * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))


@dataclass(frozen=True)
class ContactPair:
    """Rigid master surface against a sampled elastic slave surface.

    ``slave_region`` is a filter on the slave faces (see
    :func:`slave_face_mask`); ``None`` means every face.
    """

    name: str
    compartment: str
    master: str
    master_body: str
    slave: str
    slave_body: str
    slave_region: Mapping[str, float] | None
    law: ContactLaw
    friction_coefficient: float


@dataclass(frozen=True)
class Specimen:
    """A validated specimen; see ``docs/specimen_format.md``."""

    name: str
    description: str
    side: str
    root: pathlib.Path
    bodies: Mapping[str, Body]
    components: Mapping[str, Component]
    ligaments: tuple[Ligament, ...]
    wrapping_surfaces: Mapping[str, WrapSurface]
    contact_pairs: tuple[ContactPair, ...]
    mounting: Mapping[str, float]
    frames: Mapping[str, NamedFrame] = dataclasses.field(
        default_factory=lambda: types.MappingProxyType({}))

    def surface(self, name: str) -> tuple[str, trimesh.Trimesh]:
        """Return (body name, mesh) of a component or body called ``name``."""
        if name in self.components:
            component = self.components[name]
            return component.body, component.mesh
        if name in self.bodies:
            return name, self.bodies[name].mesh
        raise KeyError(f"specimen {self.name!r} has no component or body {name!r}")

    def backed_faces(self, name: str) -> np.ndarray | None:
        """Articular face indices of the component ``name`` if it is a backed shell, else None."""
        component = self.components.get(name)
        return None if component is None else component.articular_faces

    def ligament(self, name: str) -> Ligament:
        """Return the ligament called ``name``."""
        for ligament in self.ligaments:
            if ligament.name == name:
                return ligament
        raise KeyError(f"specimen {self.name!r} has no ligament {name!r}")

    def with_ligament_params(self, **changes_by_name: Mapping[str, Any]) -> "Specimen":
        """Copy with some ligament fields replaced.

        ``spec.with_ligament_params(sMCL_anterior={"reference_strain": 0.05})``.
        Field names are :class:`Ligament` attribute names. Setting
        ``reference_strain`` clears ``slack_length_m`` and vice versa, so
        exactly one stays set. Arrays are checked for shape.

        :raises KeyError: unknown ligament name.
        :raises ValueError: unknown field or invalid value.
        """
        names = {ligament.name for ligament in self.ligaments}
        unknown = sorted(set(changes_by_name) - names)
        if unknown:
            raise KeyError(f"unknown ligament(s) {unknown}; known: {sorted(names)}")
        fields = {f.name for f in dataclasses.fields(Ligament)} - {"name"}
        new = []
        for ligament in self.ligaments:
            changes = dict(changes_by_name.get(ligament.name, {}))
            bad = sorted(set(changes) - fields)
            if bad:
                raise ValueError(f"ligament {ligament.name}: unknown field(s) {bad}")
            if changes.get("reference_strain") is not None:
                changes.setdefault("slack_length_m", None)
            if changes.get("slack_length_m") is not None:
                changes.setdefault("reference_strain", None)
            for key in ("origin_m", "insertion_m"):
                if key in changes:
                    arr = _frozen_array(changes[key])
                    if arr.shape != getattr(ligament, key).shape:
                        raise ValueError(f"ligament {ligament.name}: {key} must have shape "
                                         f"{getattr(ligament, key).shape}, got {arr.shape}")
                    changes[key] = arr
            candidate = dataclasses.replace(ligament, **changes)
            if (candidate.reference_strain is None) == (candidate.slack_length_m is None):
                raise ValueError(f"ligament {ligament.name}: exactly one of reference_strain "
                                 "and slack_length_m must be set")
            if not candidate.linear_stiffness_n_per_strain > 0:
                raise ValueError(f"ligament {ligament.name}: linear_stiffness must be > 0")
            if candidate.slack_length_m is not None and not candidate.slack_length_m > 0:
                raise ValueError(f"ligament {ligament.name}: slack_length_m must be > 0")
            new.append(candidate)
        return dataclasses.replace(self, ligaments=tuple(new))


# ---------------------------------------------------------------- helpers

def _any_none(*values) -> bool:
    return any(v is None for v in values)


def _frozen_array(value, shape=None) -> np.ndarray:
    arr = np.array(value, dtype=np.float64, order="C")
    if shape is not None and arr.shape != shape:
        raise ValueError(f"expected shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


def slave_face_mask(mesh: trimesh.Trimesh, region: Mapping[str, float] | None) -> np.ndarray:
    """Select the slave faces a contact pair samples.

    A face is kept when its centroid lies inside the box given by the
    ``{x,y,z}_{min,max}_m`` keys (m, specimen frame) and each component of
    its unit outward normal lies within the ``normal_{x,y,z}_{min,max}``
    bounds. Missing keys do not constrain.

    Parameters
    ----------
    mesh : trimesh.Trimesh, m
    region : mapping of str to float, or None (keep all faces)

    Returns
    -------
    (n_faces,) bool
    """
    centroids = np.asarray(mesh.triangles_center, dtype=np.float64)
    normals = np.asarray(mesh.face_normals, dtype=np.float64)
    keep = np.ones(len(centroids), dtype=bool)
    if not region:
        return keep
    for i, axis in enumerate("xyz"):
        lo = region.get(f"{axis}_min_m")
        hi = region.get(f"{axis}_max_m")
        if lo is not None:
            keep &= centroids[:, i] >= lo
        if hi is not None:
            keep &= centroids[:, i] <= hi
        lo = region.get(f"normal_{axis}_min")
        hi = region.get(f"normal_{axis}_max")
        if lo is not None:
            keep &= normals[:, i] >= lo
        if hi is not None:
            keep &= normals[:, i] <= hi
    return keep


def body_mass_properties(specimen: Specimen, body: str) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia of a body including its components' masses.

    A component's mass is spread uniformly over its mesh volume when the
    mesh is watertight, otherwise treated as a point mass at its centroid.

    Returns
    -------
    mass_kg : float, kg
    com_m : (3,) float64, m
    inertia_kg_m2 : (3, 3) float64, kg m^2 about the combined COM
    """
    b = specimen.bodies[body]
    parts = [(b.mass_kg, np.asarray(b.com_m), np.asarray(b.inertia_kg_m2))]
    for component in specimen.components.values():
        if component.body != body or component.mass_kg <= 0:
            continue
        mesh = component.mesh
        if mesh.is_watertight and mesh.volume > 0:
            scale = component.mass_kg / mesh.volume
            parts.append((component.mass_kg, np.asarray(mesh.center_mass),
                          np.asarray(mesh.moment_inertia) * scale))
        else:
            parts.append((component.mass_kg, np.asarray(mesh.centroid), np.zeros((3, 3))))
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i in parts:
        r = c - com
        inertia += i + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return float(mass), np.ascontiguousarray(com), np.ascontiguousarray(inertia)


def fibre_offsets(direction: np.ndarray, n_fibres: int, spread_m: float) -> np.ndarray:
    """Deterministic attachment offsets of parallel fibres.

    Fibres sit evenly spaced on a circle of radius ``spread_m`` in the plane
    perpendicular to ``direction`` (origin to insertion), starting on the
    axis ``e1 = normalize(direction x a)`` where ``a`` is the specimen axis
    least aligned with ``direction``, then turning towards
    ``e2 = direction x e1``. One fibre has zero offset.

    Parameters
    ----------
    direction : (3,) float64
    n_fibres : int
    spread_m : float, m

    Returns
    -------
    (n_fibres, 3) float64, m
    """
    if n_fibres == 1:
        return np.zeros((1, 3))
    u = np.asarray(direction, dtype=np.float64)
    u = u / np.linalg.norm(u)
    a = np.eye(3)[int(np.argmin(np.abs(u)))]
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    angles = 2.0 * np.pi * np.arange(n_fibres) / n_fibres
    return spread_m * (np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2)


def bundled_specimen_path(name: str = "ps_tka") -> pathlib.Path:
    """Directory of a specimen shipped with the package.

    Names: ``ps_tka`` (default), ``cr_tka``, ``natural``, ``ps_tka_anatomic``
    (generated; left knees are made with
    ``python -m knee_solver.core.generate_specimens --side left``) and ``dm_tka``
    (a real TKA knee, imported from OpenSim-JAM's Grand Challenge DM model), all
    right knees.

    :raises FileNotFoundError: no bundled specimen of that name.
    """
    root = pathlib.Path(__file__).resolve().parent.parent / "specimens"
    path = root / name
    if not (path / "specimen.yaml").is_file():
        known = sorted(p.name for p in root.iterdir() if (p / "specimen.yaml").is_file()) \
            if root.is_dir() else []
        raise FileNotFoundError(f"no bundled specimen {name!r} in {root}; known: {known}")
    return path


# ---------------------------------------------------------------- loading

class _Checker:
    """Collects issues while parsing; every check returns a usable value or None."""

    def __init__(self, root: pathlib.Path, yaml_name: str):
        self.root = root
        self.file = yaml_name
        self.issues: list[SpecimenIssue] = []
        self._meshes: dict[str, trimesh.Trimesh | None] = {}

    def add(self, field: str, reason: str, file: str | None = None) -> None:
        self.issues.append(SpecimenIssue(file or self.file, field, reason))

    def mapping(self, value, field: str, spec: Mapping[str, bool]) -> dict | None:
        if not isinstance(value, Mapping):
            self.add(field, f"must be a mapping, got {type(value).__name__}")
            return None
        for key in value:
            if key not in spec:
                self.add(f"{field}.{key}", f"unknown key {key!r} (allowed: {', '.join(spec)})")
        for key, required in spec.items():
            if required and key not in value:
                self.add(f"{field}.{key}", "missing required key")
        return dict(value)

    def number(self, value, field: str, *, positive=False, nonnegative=False,
               low=None, high=None) -> float | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.add(field, f"must be a number, got {value!r}")
            return None
        x = float(value)
        if not math.isfinite(x):
            self.add(field, f"must be finite, got {x}")
            return None
        if positive and not x > 0:
            self.add(field, f"must be > 0, got {x}")
            return None
        if nonnegative and not x >= 0:
            self.add(field, f"must be >= 0, got {x}")
            return None
        if low is not None and high is not None and not low < x < high:
            self.add(field, f"must lie in ({low}, {high}), got {x}")
            return None
        return x

    def plausible(self, x: float | None, field: str, limit: float, unit: str, what: str, *,
                  symmetric: bool = False) -> float | None:
        """``x`` if ``|x|`` (or ``x``) is at most ``limit``, else None with an error naming the field."""
        if x is None:
            return None
        if (abs(x) if symmetric else x) > limit:
            bound = f"|value| <= {limit:g}" if symmetric else f"<= {limit:g}"
            self.add(field, f"{x:g} {unit} is not plausible for {what} (expected {bound}{' ' + unit if unit else ''})")
            return None
        return x

    def integer(self, value, field: str, *, minimum: int) -> int | None:
        if isinstance(value, bool) or not isinstance(value, int):
            self.add(field, f"must be an integer, got {value!r}")
            return None
        if value < minimum:
            self.add(field, f"must be >= {minimum}, got {value}")
            return None
        return int(value)

    def array(self, value, field: str, shape: tuple[int, ...]) -> np.ndarray | None:
        try:
            arr = np.array(value, dtype=np.float64)
        except (TypeError, ValueError):
            self.add(field, f"must be numbers of shape {shape}, got {value!r}")
            return None
        if len(shape) == 2 and shape[0] < 0:
            ok = arr.ndim == 2 and arr.shape[1] == shape[1]
        else:
            ok = arr.shape == shape
        if not ok:
            self.add(field, f"must have shape {shape}, got {arr.shape}")
            return None
        if not np.all(np.isfinite(arr)):
            self.add(field, "must be finite")
            return None
        return _frozen_array(arr)

    def choice(self, value, field: str, options) -> str | None:
        if value not in options:
            self.add(field, f"must be one of {list(options)}, got {value!r}")
            return None
        return value

    def string(self, value, field: str) -> str | None:
        if not isinstance(value, str) or not value:
            self.add(field, f"must be a non-empty string, got {value!r}")
            return None
        return value

    def mesh(self, value, field: str) -> trimesh.Trimesh | None:
        if not isinstance(value, str):
            self.add(field, f"must be a relative file path, got {value!r}")
            return None
        if value in self._meshes:
            return self._meshes[value]
        path = self.root / value
        mesh = None
        if not path.is_file():
            self.add(field, "mesh file not found", file=value)
        else:
            try:
                loaded = trimesh.load_mesh(path, process=True)
                if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
                    raise ValueError("no triangles")
                mesh = loaded
            except Exception as exc:   # trimesh raises many kinds for bad files
                self.add(field, f"unreadable mesh ({type(exc).__name__}: {exc})", file=value)
        self._meshes[value] = mesh
        return mesh


class _SpecimenLoader(yaml.SafeLoader):
    """SafeLoader that reads YAML 1.2 floats too: ``2.1e11`` (no dot, no exponent sign) is a
    number, as docs/specimen_format.md writes it; PyYAML's YAML 1.1 rules read it as a string."""


_SpecimenLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def load_specimen(path: str | os.PathLike) -> Specimen:
    """Read, check and return the specimen at ``path``.

    Parameters
    ----------
    path : directory holding ``specimen.yaml``, or the YAML file itself

    Returns
    -------
    Specimen

    Raises
    ------
    SpecimenError
        Listing (file, field, reason) of every problem found.
    """
    path = pathlib.Path(path)
    yaml_path = path / "specimen.yaml" if path.is_dir() else path
    root = yaml_path.parent
    check = _Checker(root, yaml_path.name)
    try:
        with open(yaml_path, encoding="utf-8") as stream:
            raw = yaml.load(stream, Loader=_SpecimenLoader)
    except FileNotFoundError:
        raise SpecimenError([SpecimenIssue(str(yaml_path), "-", "file not found")]) from None
    except yaml.YAMLError as exc:
        raise SpecimenError([SpecimenIssue(yaml_path.name, "-", f"invalid YAML: {exc}")]) from None
    top = check.mapping(raw, "<top>", _TOP_KEYS)
    if top is None:
        raise SpecimenError(check.issues)

    if top.get("format") != FORMAT:
        check.add("format", f"must be {FORMAT!r}, got {top.get('format')!r}")
    name = check.string(top.get("name"), "name") or ""
    description = str(top.get("description", ""))
    side = check.choice(top.get("side"), "side", ("right", "left")) or "right"
    units = top.get("units")
    if not isinstance(units, Mapping) or dict(units) != SI_UNITS:
        check.add("units", f"unknown units {units!r}; must be exactly {SI_UNITS}")

    bodies = _load_bodies(check, top.get("bodies", {}))
    components = _load_components(check, top.get("components", {}) or {}, bodies)
    wraps = _load_wraps(check, top.get("wrapping_surfaces", []) or [])
    ligaments = _load_ligaments(check, top.get("ligaments", []) or [], bodies, wraps)
    surfaces = {n: (b.name, b.mesh) for n, b in bodies.items()}
    surfaces.update({n: (c.body, c.mesh) for n, c in components.items()})
    pairs = _load_pairs(check, top.get("contact_pairs", []) or [], surfaces)
    mounting = _load_mounting(check, top.get("mounting", {}))
    frames = _load_frames(check, top.get("frames", {}) or {}, bodies)

    if check.issues:
        raise SpecimenError(check.issues)
    return Specimen(
        name=name, description=description, side=side, root=root,
        bodies=types.MappingProxyType(bodies),
        components=types.MappingProxyType(components),
        ligaments=tuple(ligaments),
        wrapping_surfaces=types.MappingProxyType(wraps),
        contact_pairs=tuple(pairs),
        mounting=types.MappingProxyType(mounting),
        frames=types.MappingProxyType(frames),
    )


def _rotation(check: _Checker, value, field: str) -> np.ndarray | None:
    R = check.array(value, field, (3, 3))
    if R is None:
        return None
    if (np.abs(R.T @ R - np.eye(3)).max() > ROTATION_TOLERANCE
            or abs(np.linalg.det(R) - 1.0) > ROTATION_TOLERANCE):
        check.add(field, "must be a rotation matrix (orthonormal, determinant +1)")
        return None
    return R


def _load_frames(check: _Checker, raw, bodies) -> dict[str, NamedFrame]:
    frames: dict[str, NamedFrame] = {}
    if not isinstance(raw, Mapping):
        check.add("frames", "must be a mapping of name to frame")
        return frames
    for name, value in raw.items():
        field = f"frames.{name}"
        entry = check.mapping(value, field, _FRAME_KEYS)
        if entry is None:
            continue
        body = check.choice(entry.get("body"), f"{field}.body", MESH_BODIES)
        position = check.array(entry.get("position_m"), f"{field}.position_m", (3,)) \
            if "position_m" in entry else None
        R = _rotation(check, entry.get("rotation"), f"{field}.rotation") \
            if "rotation" in entry else None
        if _any_none(body, position, R):
            continue
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = position
        frames[str(name)] = NamedFrame(name=str(name), body=body, T_body_frame=_frozen_array(T))
    return frames


def _load_bodies(check: _Checker, raw) -> dict[str, Body]:
    bodies: dict[str, Body] = {}
    table = check.mapping(raw, "bodies", {name: True for name in MESH_BODIES})
    if table is None:
        return bodies
    for name in MESH_BODIES:
        if name not in table:
            continue
        field = f"bodies.{name}"
        entry = check.mapping(table[name], field, _BODY_KEYS)
        if entry is None:
            continue
        mesh = check.mesh(entry.get("mesh"), f"{field}.mesh") if "mesh" in entry else None
        mass = check.number(entry.get("mass_kg"), f"{field}.mass_kg", positive=True) \
            if "mass_kg" in entry else None
        mass = check.plausible(mass, f"{field}.mass_kg", PLAUSIBLE["mass_kg"], "kg", "a bone's mass")
        com = check.array(entry.get("com_m"), f"{field}.com_m", (3,)) \
            if "com_m" in entry else None
        inertia = check.array(entry.get("inertia_kg_m2"), f"{field}.inertia_kg_m2", (3, 3)) \
            if "inertia_kg_m2" in entry else None
        if inertia is not None:
            if not np.allclose(inertia, inertia.T, rtol=1e-9, atol=1e-15):
                check.add(f"{field}.inertia_kg_m2", "must be symmetric")
                inertia = None
            elif np.linalg.eigvalsh(inertia).min() <= 0:
                check.add(f"{field}.inertia_kg_m2", "must be positive definite")
                inertia = None
        landmarks: dict[str, np.ndarray] = {}
        raw_landmarks = entry.get("landmarks_m")
        if isinstance(raw_landmarks, Mapping):
            for required in REQUIRED_LANDMARKS[name]:
                if required not in raw_landmarks:
                    check.add(f"{field}.landmarks_m.{required}", "missing required landmark")
            for lm_name, value in raw_landmarks.items():
                arr = check.array(value, f"{field}.landmarks_m.{lm_name}", (3,))
                if arr is not None:
                    landmarks[str(lm_name)] = arr
        elif "landmarks_m" in entry:
            check.add(f"{field}.landmarks_m", "must be a mapping of name to [x, y, z]")
        if _any_none(mesh, mass, com, inertia):
            continue
        bodies[name] = Body(name=name, mesh=mesh, mass_kg=mass, com_m=com,
                            inertia_kg_m2=inertia,
                            landmarks_m=types.MappingProxyType(landmarks))
    return bodies


def _load_components(check: _Checker, raw, bodies) -> dict[str, Component]:
    components: dict[str, Component] = {}
    if not isinstance(raw, Mapping):
        check.add("components", "must be a mapping of name to component")
        return components
    for name, value in raw.items():
        field = f"components.{name}"
        if name in MESH_BODIES:
            check.add(field, "component name collides with a body name")
        entry = check.mapping(value, field, _COMPONENT_KEYS)
        if entry is None:
            continue
        body = check.choice(entry.get("body"), f"{field}.body", MESH_BODIES)
        mesh = check.mesh(entry.get("mesh"), f"{field}.mesh") if "mesh" in entry else None
        material = None
        if "material" in entry:
            mat = check.mapping(entry["material"], f"{field}.material", _MATERIAL_KEYS)
            if mat is not None:
                ok = True
                for key in ("elastic_modulus", "density"):
                    if key in mat and check.number(mat[key], f"{field}.material.{key}",
                                                   positive=True) is None:
                        ok = False
                if "poissons_ratio" in mat and check.number(
                        mat["poissons_ratio"], f"{field}.material.poissons_ratio",
                        low=0.0, high=0.5) is None:
                    ok = False
                if ok and all(k in mat for k in _MATERIAL_KEYS):
                    material = types.MappingProxyType(mat)
        mass = 0.0
        if "mass_kg" in entry:
            mass = check.number(entry["mass_kg"], f"{field}.mass_kg", positive=True)
        articular = None
        if "articular_mesh" in entry and mesh is not None:
            surface = check.mesh(entry["articular_mesh"], f"{field}.articular_mesh")
            if surface is not None:
                articular = _matching_faces(check, mesh, surface, f"{field}.articular_mesh")
            if articular is None:
                continue
        if _any_none(body, mesh, material, mass):
            continue
        components[str(name)] = Component(name=str(name), body=body, mesh=mesh,
                                          material=material, mass_kg=mass, articular_faces=articular)
    return components


def _face_keys(mesh: trimesh.Trimesh) -> list[bytes]:
    """One key per face: its three corners in sorted order, rounded to 1 nm."""
    corners = np.round(np.asarray(mesh.vertices)[np.asarray(mesh.faces)] * 1e9).astype(np.int64)
    return [np.asarray(sorted(map(tuple, tri)), dtype=np.int64).tobytes() for tri in corners]


def _matching_faces(check: _Checker, mesh: trimesh.Trimesh, surface: trimesh.Trimesh, field: str):
    """Indices of the faces of ``mesh`` that ``surface`` consists of, or None (error added)."""
    index = {key: i for i, key in enumerate(_face_keys(mesh))}
    found = [index.get(key, -1) for key in _face_keys(surface)]
    missing = sum(1 for i in found if i < 0)
    if missing:
        check.add(field, f"{missing} of its {len(found)} faces are not faces of the component's mesh "
                         "(an articular mesh must be a subset of the component's faces)")
        return None
    return np.unique(np.asarray(found, dtype=np.int64))


def _load_wraps(check: _Checker, raw) -> dict[str, WrapSurface]:
    wraps: dict[str, WrapSurface] = {}
    if not isinstance(raw, list):
        check.add("wrapping_surfaces", "must be a list")
        return wraps
    for i, value in enumerate(raw):
        label = value.get("name", i) if isinstance(value, Mapping) else i
        field = f"wrapping_surfaces[{label}]"
        entry = check.mapping(value, field, _WRAP_KEYS)
        if entry is None:
            continue
        name = check.string(entry.get("name"), f"{field}.name")
        if name in wraps:
            check.add(f"{field}.name", "duplicate wrapping surface name")
        body = check.choice(entry.get("body"), f"{field}.body", MESH_BODIES)
        kind = check.choice(entry.get("type"), f"{field}.type", WRAP_TYPES)
        centre = check.array(entry.get("centre_m"), f"{field}.centre_m", (3,)) \
            if "centre_m" in entry else None
        axis = radius = radii = axes = None
        ok = kind is not None
        if kind == "cylinder":
            if "axis" not in entry:
                check.add(f"{field}.axis", "required for a cylinder")
                ok = False
            else:
                axis = check.array(entry["axis"], f"{field}.axis", (3,))
                if axis is not None:
                    norm = np.linalg.norm(axis)
                    if norm < 1e-9:
                        check.add(f"{field}.axis", "must be non-zero")
                        ok = False
                    else:
                        axis = _frozen_array(axis / norm)
                else:
                    ok = False
        elif "axis" in entry:
            check.add(f"{field}.axis", f"not used by a {kind}")
        if kind in ("cylinder", "sphere"):
            if "radius_m" not in entry:
                check.add(f"{field}.radius_m", f"required for a {kind}")
                ok = False
            else:
                radius = check.number(entry["radius_m"], f"{field}.radius_m", positive=True)
                ok = ok and radius is not None
            if "radii_m" in entry:
                check.add(f"{field}.radii_m", f"not used by a {kind}")
        elif kind == "ellipsoid":
            if "radii_m" not in entry:
                check.add(f"{field}.radii_m", "required for an ellipsoid")
                ok = False
            else:
                radii = check.array(entry["radii_m"], f"{field}.radii_m", (3,))
                if radii is not None and not np.all(radii > 0):
                    check.add(f"{field}.radii_m", "must all be > 0")
                    radii = None
                ok = ok and radii is not None
            if "radius_m" in entry:
                check.add(f"{field}.radius_m", "not used by an ellipsoid (use radii_m)")
            axes = _frozen_array(np.eye(3))
            if "axes" in entry:
                axes = _rotation(check, entry["axes"], f"{field}.axes")
                ok = ok and axes is not None
        if kind != "ellipsoid" and "axes" in entry:
            check.add(f"{field}.axes", f"not used by a {kind}")
        if ok and not _any_none(name, body, centre):
            wraps[name] = WrapSurface(name=name, body=body, kind=kind, centre_m=centre,
                                      axis=axis, radius_m=radius, radii_m=radii,
                                      axes=axes if kind == "ellipsoid" else None)
    return wraps


def _attachment(check: _Checker, raw, field: str, n_fibres: int | None):
    entry = check.mapping(raw, field, _ATTACH_KEYS)
    if entry is None:
        return None, None, False
    body = check.choice(entry.get("body"), f"{field}.body", BODY_NAMES)
    has_point, has_points = "point_m" in entry, "points_m" in entry
    if has_point == has_points:
        check.add(field, "give exactly one of point_m and points_m")
        return body, None, False
    if has_point:
        point = check.array(entry["point_m"], f"{field}.point_m", (3,))
        return body, (None if point is None else point.reshape(1, 3)), False
    points = check.array(entry["points_m"], f"{field}.points_m", (-1, 3))
    if points is not None and n_fibres is not None and len(points) != n_fibres:
        check.add(f"{field}.points_m", f"has {len(points)} rows but fibres is {n_fibres}")
        points = None
    return body, points, True


def _load_ligaments(check: _Checker, raw, bodies, wraps) -> list[Ligament]:
    ligaments: list[Ligament] = []
    if not isinstance(raw, list):
        check.add("ligaments", "must be a list")
        return ligaments
    seen: set[str] = set()
    for i, value in enumerate(raw):
        label = value.get("name", i) if isinstance(value, Mapping) else i
        field = f"ligaments[{label}]"
        entry = check.mapping(value, field, _LIGAMENT_KEYS)
        if entry is None:
            continue
        name = check.string(entry.get("name"), f"{field}.name")
        if name in seen:
            check.add(f"{field}.name", "duplicate ligament name")
        seen.add(name)
        bundle = check.string(entry.get("bundle"), f"{field}.bundle")
        representation = check.choice(entry.get("representation"), f"{field}.representation",
                                      REPRESENTATIONS)
        n_fibres = check.integer(entry.get("fibres", 1), f"{field}.fibres", minimum=1)
        spread = check.number(entry.get("spread_m", DEFAULT_SPREAD_M), f"{field}.spread_m",
                              nonnegative=True)
        o_body, o_pts, o_explicit = _attachment(check, entry.get("origin"), f"{field}.origin",
                                                n_fibres)
        i_body, i_pts, i_explicit = _attachment(check, entry.get("insertion"),
                                                f"{field}.insertion", n_fibres)
        stiffness = check.number(entry.get("linear_stiffness"), f"{field}.linear_stiffness",
                                 positive=True) if "linear_stiffness" in entry else None
        stiffness = check.plausible(stiffness, f"{field}.linear_stiffness", PLAUSIBLE["linear_stiffness"],
                                    "N per unit strain", "a ligament bundle's stiffness")
        has_ref, has_slack = "reference_strain" in entry, "slack_length" in entry
        ref = slack = None
        ok = True
        if has_ref == has_slack:
            check.add(f"{field}.reference_strain",
                      "give exactly one of reference_strain and slack_length "
                      f"({'both' if has_ref else 'neither'} given)")
            ok = False
        elif has_ref:
            ref = check.number(entry["reference_strain"], f"{field}.reference_strain",
                               low=-1.0, high=math.inf)
            ref = check.plausible(ref, f"{field}.reference_strain", PLAUSIBLE["reference_strain"], "",
                                  "a strain (a percentage written as a number?)", symmetric=True)
            ok = ref is not None
        else:
            slack = check.number(entry["slack_length"], f"{field}.slack_length", positive=True)
            slack = check.plausible(slack, f"{field}.slack_length", PLAUSIBLE["slack_length"], "m",
                                    "a knee ligament's length (millimetres?)")
            ok = slack is not None
        recruitment = None
        if "recruitment_lengths_m" in entry:
            if not has_ref:
                check.add(f"{field}.recruitment_lengths_m", "needs reference_strain (the strain the fibres have "
                                                           "at these lengths), not slack_length")
                ok = False
            elif n_fibres is not None:
                recruitment = check.array(entry["recruitment_lengths_m"], f"{field}.recruitment_lengths_m",
                                          (n_fibres,))
                if recruitment is not None and not np.all(recruitment > 0):
                    check.add(f"{field}.recruitment_lengths_m", "must all be > 0 (m)")
                    recruitment = None
                elif recruitment is not None and np.any(recruitment > PLAUSIBLE["slack_length"]):
                    check.add(f"{field}.recruitment_lengths_m", f"a length above {PLAUSIBLE['slack_length']} m: "
                                                               "a knee ligament's length (millimetres?)")
                    recruitment = None
                ok = ok and recruitment is not None
        transition = check.number(entry.get("transition_strain", DEFAULT_TRANSITION_STRAIN),
                                  f"{field}.transition_strain", positive=True)
        damping = check.number(entry.get("damping_coefficient",
                                         DEFAULT_DAMPING_N_S_PER_STRAIN),
                               f"{field}.damping_coefficient", nonnegative=True)
        wrap_raw = entry.get("wrap", [])
        wrap: tuple[str, ...] = ()
        if not isinstance(wrap_raw, list):
            check.add(f"{field}.wrap", "must be a list of wrapping surface names")
            ok = False
        else:
            for w in wrap_raw:
                if w not in wraps:
                    check.add(f"{field}.wrap", f"unknown wrapping surface {w!r}")
                    ok = False
            wrap = tuple(str(w) for w in wrap_raw)
        via = check.integer(entry.get("via_nodes", 0), f"{field}.via_nodes", minimum=0)
        if via is not None and wrap and via < 1:
            check.add(f"{field}.via_nodes", "must be >= 1 when wrap is given")
            ok = False
        for b, f in ((o_body, "origin"), (i_body, "insertion")):
            if b is not None and b != "quadriceps" and b not in bodies:
                check.add(f"{field}.{f}.body", f"body {b!r} is not defined in bodies")
                ok = False
        if o_body is not None and o_body == i_body and not any(
                wraps[w].body != o_body for w in wrap if w in wraps):
            check.add(f"{field}.insertion.body", "origin and insertion are on the same body "
                                                 "(allowed only when wrapping over another body)")
            ok = False
        values = (name, bundle, representation, n_fibres, spread, o_body, o_pts, i_body,
                  i_pts, stiffness, transition, damping, via)
        if not ok or any(v is None for v in values):
            continue
        # Spread single attachment points into parallel fibres.
        direction = i_pts.mean(axis=0) - o_pts.mean(axis=0)
        if np.linalg.norm(direction) < 1e-6:
            check.add(f"{field}", "origin and insertion coincide")
            continue
        offsets = fibre_offsets(direction, n_fibres, spread)
        origin = o_pts if o_explicit else _frozen_array(o_pts + offsets)
        insertion = i_pts if i_explicit else _frozen_array(i_pts + offsets)
        _check_inside_bone(check, f"{field}.origin", o_body, origin, bodies)
        _check_inside_bone(check, f"{field}.insertion", i_body, insertion, bodies)
        if slack is not None and slack <= 0:
            continue
        ligaments.append(Ligament(
            name=name, bundle=bundle, representation=representation,
            origin_body=o_body, origin_m=origin, insertion_body=i_body,
            insertion_m=insertion, linear_stiffness_n_per_strain=stiffness,
            reference_strain=ref, slack_length_m=slack, transition_strain=transition,
            damping_coefficient_n_s_per_strain=damping, wrap=wrap, via_nodes=via,
            recruitment_length_m=recruitment))
    return ligaments


def _check_inside_bone(check: _Checker, field: str, body: str, points: np.ndarray,
                       bodies: Mapping[str, Body]) -> None:
    if body not in bodies:
        return                                   # quadriceps clamp: no bone
    mesh = bodies[body].mesh
    lo, hi = np.asarray(mesh.bounds[0]), np.asarray(mesh.bounds[1])
    outside = np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=1)
    far = int(np.argmax(outside))
    if outside[far] > PLAUSIBLE["attachment_outside_m"]:
        check.add(field, f"attachment point {far} lies {outside[far]:.3g} m outside the {body} bone mesh's "
                         f"bounding box (limit {PLAUSIBLE['attachment_outside_m']:g} m; a file in mm?)")
        return
    if not mesh.is_watertight:
        return                                   # containment undefined: skip
    depth = signed_distance_m(mesh.vertices, mesh.faces, points)
    worst = int(np.argmax(depth))
    if depth[worst] > ATTACHMENT_MAX_DEPTH_M:
        check.add(field, f"attachment point {worst} lies {depth[worst] * 1e3:.1f} mm inside "
                         f"the {body} bone mesh (limit {ATTACHMENT_MAX_DEPTH_M * 1e3:.0f} mm)")


def _load_pairs(check: _Checker, raw, surfaces) -> list[ContactPair]:
    pairs: list[ContactPair] = []
    if not isinstance(raw, list):
        check.add("contact_pairs", "must be a list")
        return pairs
    seen: set[str] = set()
    for i, value in enumerate(raw):
        label = value.get("name", i) if isinstance(value, Mapping) else i
        field = f"contact_pairs[{label}]"
        entry = check.mapping(value, field, _PAIR_KEYS)
        if entry is None:
            continue
        name = check.string(entry.get("name"), f"{field}.name")
        if name in seen:
            check.add(f"{field}.name", "duplicate contact pair name")
        seen.add(name)
        compartment = check.choice(entry.get("compartment"), f"{field}.compartment",
                                   COMPARTMENTS)
        ok = True
        resolved = {}
        for role in ("master", "slave"):
            surf = entry.get(role)
            if surf not in surfaces:
                if role in entry:
                    check.add(f"{field}.{role}", f"unknown surface {surf!r} (not a component "
                                                 "or body that loaded)")
                ok = False
            else:
                resolved[role] = surfaces[surf]
        if ok:
            if resolved["master"][0] == resolved["slave"][0]:
                check.add(f"{field}.slave", "master and slave are on the same body")
                ok = False
            if not resolved["master"][1].is_watertight:
                check.add(f"{field}.master", f"master mesh {entry['master']!r} is not "
                                             "watertight (signed distance undefined)")
                ok = False
        region = None
        if entry.get("slave_region") is not None:
            reg = check.mapping(entry["slave_region"], f"{field}.slave_region",
                                {k: False for k in SLAVE_REGION_KEYS})
            if reg is not None:
                parsed = {k: check.number(v, f"{field}.slave_region.{k}")
                          for k, v in reg.items() if k in SLAVE_REGION_KEYS}
                if any(v is None for v in parsed.values()):
                    ok = False
                else:
                    region = types.MappingProxyType(parsed)
                    if ok and not slave_face_mask(resolved["slave"][1], region).any():
                        check.add(f"{field}.slave_region", "selects no slave faces")
                        ok = False
            else:
                ok = False
        law = None
        if "law" in entry:
            law_raw = check.mapping(entry["law"], f"{field}.law", _LAW_KEYS)
            if law_raw is not None:
                kind = check.choice(law_raw.get("type"), f"{field}.law.type", LAW_TYPES)
                modulus = check.number(law_raw.get("elastic_modulus"),
                                       f"{field}.law.elastic_modulus", positive=True)
                nu = check.number(law_raw.get("poissons_ratio"),
                                  f"{field}.law.poissons_ratio", low=0.0, high=0.5)
                thickness = check.number(law_raw.get("thickness"), f"{field}.law.thickness",
                                         positive=True)
                if not _any_none(kind, modulus, nu, thickness):
                    law = ContactLaw(kind=kind, elastic_modulus_pa=modulus,
                                     poissons_ratio=nu, thickness_m=thickness)
        friction = check.number(entry.get("friction_coefficient"),
                                f"{field}.friction_coefficient", nonnegative=True) \
            if "friction_coefficient" in entry else None
        if not ok or _any_none(name, compartment, law, friction):
            continue
        pairs.append(ContactPair(
            name=name, compartment=compartment,
            master=entry["master"], master_body=resolved["master"][0],
            slave=entry["slave"], slave_body=resolved["slave"][0],
            slave_region=region, law=law, friction_coefficient=friction))
    return pairs


def _load_mounting(check: _Checker, raw) -> dict[str, float]:
    mounting: dict[str, float] = {}
    entry = check.mapping(raw, "mounting", _MOUNTING_KEYS)
    if entry is None:
        return mounting
    for key in _MOUNTING_KEYS:
        if key not in entry:
            continue
        value = check.number(entry[key], f"mounting.{key}",
                             positive=key.endswith("offset_m"))
        if value is not None:
            mounting[key] = value
    return mounting
