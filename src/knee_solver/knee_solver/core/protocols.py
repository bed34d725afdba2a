"""Quasi-static laxity test protocols run on a :class:`~.model.KneeModel`.

A protocol (YAML, format ``kneesim-laxity/1``) lists flexion angles, the
compressive preload and the load curves to apply at each angle. For every
flexion angle :func:`run_laxity`

1. resets the model to its mounting pose and settles it under the
   compression with flexion held (``KneeModel.settle(hold_flexion_rad=...)``):
   this is the *unloaded* state of that angle;
2. for every test and every load direction, starts again from that unloaded
   state and settles under each load in turn, in increasing magnitude (each
   step starts from the previous step's equilibrium, as a hand-applied load
   ramps up);
3. records the response relative to the unloaded state.

Loads (examiner's hand, :class:`~.model.BodyLoad` on the tibia, body axes of
the tibial anatomical frame, fixed in world during each settle):

==============  ==================================  =========================
``load_kind``   load                                response
==============  ==================================  =========================
``ie_torque``   N m about the tibial long axis,     ``internal_rad`` change
                internal positive
``vv_torque``   N m about the tibial A-P axis,      ``varus_rad`` change
                varus positive
``ap_force``    N along the tibial A-P axis at the  ``anterior_m`` change
                plateau centre, anterior positive   (anterior drawer)
==============  ==================================  =========================

Signs follow :mod:`.kinematics` for right and left knees alike.

Rig during a test (the "rig equivalent" of the seed's fixed tibia and free
femur): ``hip_is`` in load mode carries the compression (a negative force
pushes the sled down); every other channel is free unless the protocol's
``modes`` say otherwise, so the femur-tibia pose keeps all six degrees of
freedom, held only by ligaments, contact, the flexion hold and the applied
loads. With ``gravity: false`` (the default) the model is built with zero
gravity so the rig's link weights (about 180 N on the hip side) do not add
to the stated preload; with ``gravity: true`` the hip-side weight is
compensated in the hip command so the knee still carries the stated
compression.

Data form: responses are float64 arrays (n_steps,), rad or m; loads N or N m.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from . import kinematics as kin
from . import rig as rg
from .specimen import Specimen

__all__ = [
    "FORMAT",
    "LOAD_KINDS",
    "LaxityTest",
    "SettleSettings",
    "LaxityProtocol",
    "LaxityProtocolError",
    "LaxityStep",
    "LaxityCurveResult",
    "LaxityCanceled",
    "parse_protocol",
    "load_protocol",
    "build_laxity_model",
    "run_laxity",
    "apply_overrides",
    "override_parameters",
]

FORMAT = "kneesim-laxity/1"
#: load kind -> (unit of the load, response quantity, unit of the response, LaxityCurve load kind)
LOAD_KINDS = {
    "ie_torque": ("N m", "internal_rad", "rad", "torque"),
    "vv_torque": ("N m", "varus_rad", "rad", "torque"),
    "ap_force": ("N", "anterior_m", "m", "force"),
}

_TOP_KEYS = {"format", "name", "description", "flexion_deg", "flexion_rad", "compression_n", "gravity",
             "modes", "settle", "tests"}
_TEST_KEYS = {"name", "load_kind", "loads", "flexion_deg", "flexion_rad"}
_SETTLE_KEYS = {"force_tol_n", "moment_tol_nm", "kinetic_energy_tol_j", "max_iterations", "check_every"}


class LaxityProtocolError(ValueError):
    """Invalid laxity protocol; the message names the file and field."""


class LaxityCanceled(RuntimeError):
    """Raised by :func:`run_laxity` when the progress callback asks to stop."""


@dataclass(frozen=True)
class LaxityTest:
    """One load curve of a protocol.

    Attributes
    ----------
    name : str, e.g. ``ie_torque``; unique within a protocol
    load_kind : str, a key of ``LOAD_KINDS``
    loads : (n,) float64, N or N m, signed; 0 is the unloaded state
    flexion_rad : tuple of float or None, rad; angles of this test (None: all protocol angles)
    """

    name: str
    load_kind: str
    loads: np.ndarray
    flexion_rad: tuple[float, ...] | None = None


@dataclass(frozen=True)
class SettleSettings:
    """Tolerances of every ``KneeModel.settle`` call of a protocol (see its docstring)."""

    force_tol_n: float = 0.2
    moment_tol_nm: float = 0.02
    kinetic_energy_tol_j: float = 1e-6
    max_iterations: int = 40_000
    check_every: int = 200


@dataclass(frozen=True)
class LaxityProtocol:
    """A laxity test protocol.

    Attributes
    ----------
    name, description, source : str (source: file it came from)
    flexion_rad : tuple of float, rad
    compression_n : float, N, compressive preload through the hip (>= 0)
    gravity : bool, keep the rig's gravity (its hip-side weight is compensated)
    modes : Mapping[str, str], rig channel -> mode during the test
    settle : SettleSettings
    tests : tuple of LaxityTest
    """

    name: str
    description: str
    source: str
    flexion_rad: tuple[float, ...]
    compression_n: float
    gravity: bool
    modes: Mapping[str, str]
    settle: SettleSettings
    tests: tuple[LaxityTest, ...]

    def angles(self, test: LaxityTest) -> tuple[float, ...]:
        """Flexion angles (rad) at which ``test`` runs."""
        return self.flexion_rad if test.flexion_rad is None else test.flexion_rad

    def to_dict(self) -> dict:
        """Plain-dict form (YAML-ready, SI units)."""
        return {
            "format": FORMAT, "name": self.name, "description": self.description,
            "flexion_rad": list(self.flexion_rad), "compression_n": self.compression_n,
            "gravity": self.gravity, "modes": dict(self.modes),
            "settle": dataclasses.asdict(self.settle),
            "tests": [{"name": t.name, "load_kind": t.load_kind, "loads": t.loads.tolist(),
                       **({} if t.flexion_rad is None else {"flexion_rad": list(t.flexion_rad)})}
                      for t in self.tests],
        }


@dataclass(frozen=True)
class LaxityStep:
    """Progress report after one settle (passed to ``run_laxity``'s ``progress``)."""

    test: str
    flexion_rad: float
    step: int
    n_steps: int
    load: float
    response: float
    converged: bool


@dataclass(frozen=True)
class LaxityCurveResult:
    """One load-response curve at one flexion angle.

    Attributes
    ----------
    test : str
    load_kind : str, key of ``LOAD_KINDS``
    flexion_rad : float, rad, the protocol's (held) angle
    settled_flexion_rad : float, rad, flexion of the unloaded settled state
    load : (n,) float64, N or N m, ascending
    response : (n,) float64, rad or m, relative to the unloaded settled state
    converged : (n,) bool
    residual_force_n, residual_moment_nm : (n,) float64, N, N m, at the end of each settle
    iterations : (n,) int64, explicit increments of each settle
    """

    test: str
    load_kind: str
    flexion_rad: float
    settled_flexion_rad: float
    load: np.ndarray
    response: np.ndarray
    converged: np.ndarray
    residual_force_n: np.ndarray
    residual_moment_nm: np.ndarray
    iterations: np.ndarray

    @property
    def curve_kind(self) -> str:
        """``'force'`` (N, m) or ``'torque'`` (N m, rad), as in knee_msgs/LaxityCurve."""
        return LOAD_KINDS[self.load_kind][3]


# ---------------------------------------------------------------- parsing

def _fail(source: str, field_name: str, reason: str):
    raise LaxityProtocolError(f"{source}: {field_name}: {reason}")


def _num(source, where, value, *, positive=False, nonnegative=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        hint = " (YAML 1.1 reads 1.0e5 as text: write 1.0e+5)" if isinstance(value, str) else ""
        _fail(source, where, f"expected a finite number, got {value!r}{hint}")
    if positive and not value > 0:
        _fail(source, where, f"must be > 0, got {value}")
    if nonnegative and value < 0:
        _fail(source, where, f"must be >= 0, got {value}")
    return float(value)


def _angles(source, where, entry) -> tuple[float, ...] | None:
    has_deg, has_rad = "flexion_deg" in entry, "flexion_rad" in entry
    if has_deg and has_rad:
        _fail(source, where, "give flexion_deg or flexion_rad, not both")
    if not (has_deg or has_rad):
        return None
    key = "flexion_deg" if has_deg else "flexion_rad"
    raw = entry[key]
    if not isinstance(raw, Sequence) or isinstance(raw, str) or not raw:
        _fail(source, f"{where}{key}", f"expected a non-empty list of numbers, got {raw!r}")
    vals = [_num(source, f"{where}{key}[{i}]", v) for i, v in enumerate(raw)]
    if has_deg:
        vals = [math.radians(v) for v in vals]
    return tuple(vals)


def parse_protocol(raw: Any, *, source: str = "<protocol>") -> LaxityProtocol:
    """Validate a parsed protocol mapping.

    Angles are given in degrees (``flexion_deg``, an edge unit, converted
    here) or radians (``flexion_rad``).

    :raises LaxityProtocolError: naming ``source`` and the offending field.
    """
    if not isinstance(raw, Mapping):
        _fail(source, "<top>", f"expected a mapping, got {type(raw).__name__}")
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        _fail(source, "<top>", f"unknown key(s) {unknown}; allowed: {sorted(_TOP_KEYS)}")
    if raw.get("format") != FORMAT:
        _fail(source, "format", f"expected {FORMAT!r}, got {raw.get('format')!r}")
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        _fail(source, "name", "expected a non-empty string")
    angles = _angles(source, "", raw)
    if angles is None:
        _fail(source, "flexion_deg", "missing (or flexion_rad)")
    compression = _num(source, "compression_n", raw.get("compression_n", 0.0), nonnegative=True)
    gravity = raw.get("gravity", False)
    if not isinstance(gravity, bool):
        _fail(source, "gravity", f"expected true or false, got {gravity!r}")
    modes_raw = raw.get("modes", {}) or {}
    if not isinstance(modes_raw, Mapping):
        _fail(source, "modes", "expected a mapping channel -> mode")
    modes = {c: "free" for c in rg.CHANNELS}
    modes["hip_is"] = "load"
    for ch, m in modes_raw.items():
        if ch not in rg.CHANNEL_INDEX:
            _fail(source, f"modes.{ch}", f"unknown channel; known: {list(rg.CHANNELS)}")
        if m not in rg.MODES:
            _fail(source, f"modes.{ch}", f"{m!r} not one of {list(rg.MODES)}")
        modes[ch] = m
    if modes["hip_is"] != "load":
        _fail(source, "modes.hip_is", "must be 'load': it carries the compression")
    st_raw = raw.get("settle", {}) or {}
    if not isinstance(st_raw, Mapping):
        _fail(source, "settle", "expected a mapping")
    bad = sorted(set(st_raw) - _SETTLE_KEYS)
    if bad:
        _fail(source, "settle", f"unknown key(s) {bad}; allowed: {sorted(_SETTLE_KEYS)}")
    st = {}
    for key in ("force_tol_n", "moment_tol_nm", "kinetic_energy_tol_j"):
        if key in st_raw:
            st[key] = _num(source, f"settle.{key}", st_raw[key], positive=True)
    for key in ("max_iterations", "check_every"):
        if key in st_raw:
            v = _num(source, f"settle.{key}", st_raw[key], positive=True)
            if int(v) != v:
                _fail(source, f"settle.{key}", f"expected an integer, got {v}")
            st[key] = int(v)
    tests_raw = raw.get("tests")
    if not isinstance(tests_raw, Sequence) or isinstance(tests_raw, str) or not tests_raw:
        _fail(source, "tests", "expected a non-empty list")
    tests = []
    for i, entry in enumerate(tests_raw):
        where = f"tests[{i}]"
        if not isinstance(entry, Mapping):
            _fail(source, where, "expected a mapping")
        bad = sorted(set(entry) - _TEST_KEYS)
        if bad:
            _fail(source, where, f"unknown key(s) {bad}; allowed: {sorted(_TEST_KEYS)}")
        kind = entry.get("load_kind")
        if kind not in LOAD_KINDS:
            _fail(source, f"{where}.load_kind", f"{kind!r} not one of {list(LOAD_KINDS)}")
        tname = entry.get("name", kind)
        if not isinstance(tname, str) or not tname:
            _fail(source, f"{where}.name", "expected a non-empty string")
        loads_raw = entry.get("loads")
        if not isinstance(loads_raw, Sequence) or isinstance(loads_raw, str) or not loads_raw:
            _fail(source, f"{where}.loads", f"expected a non-empty list of numbers, got {loads_raw!r}")
        loads = np.array([_num(source, f"{where}.loads[{j}]", v) for j, v in enumerate(loads_raw)])
        if np.unique(loads).size != loads.size:
            _fail(source, f"{where}.loads", "loads must be distinct")
        tests.append(LaxityTest(tname, kind, np.sort(loads), _angles(source, f"{where}.", entry)))
    names = [t.name for t in tests]
    if len(set(names)) != len(names):
        _fail(source, "tests", f"test names must be unique, got {names}")
    return LaxityProtocol(name=name, description=str(raw.get("description", "")), source=source,
                          flexion_rad=angles, compression_n=compression, gravity=gravity, modes=modes,
                          settle=SettleSettings(**st), tests=tuple(tests))


def load_protocol(path: str | os.PathLike) -> LaxityProtocol:
    """Read and validate a protocol YAML file.

    :raises LaxityProtocolError: unreadable file or invalid field (named in the message).
    """
    path = pathlib.Path(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise LaxityProtocolError(f"{path}: cannot read protocol: {err}") from None
    return parse_protocol(raw, source=str(path))


# ---------------------------------------------------------------- running

def build_laxity_model(specimen: Specimen, protocol: LaxityProtocol, *, rig_config: rg.RigConfig | None = None,
                       options=None, contact_model=None):
    """A :class:`~.model.KneeModel` set up for ``protocol`` (gravity per the protocol).

    Parameters
    ----------
    specimen : Specimen
    protocol : LaxityProtocol
    rig_config : RigConfig, optional (default: the bundled KKS)
    options : ModelOptions, optional
    contact_model : ContactModel, optional, reused (its geometry does not depend on ligaments)
    """
    from .model import KneeModel

    cfg = rig_config if rig_config is not None else rg.load_rig_config()
    if not protocol.gravity:
        cfg = dataclasses.replace(cfg, gravity_m_per_s2=np.zeros(3))
    return KneeModel(specimen, cfg, options, contact_model=contact_model)


class _Snapshot:
    """Every writable ndarray attribute of the model, restored in place (kernels keep their views)."""

    def __init__(self, model):
        self.saved = {k: v.copy() for k, v in vars(model).items()
                      if isinstance(v, np.ndarray) and v.flags.writeable}

    def restore(self, model):
        for k, v in self.saved.items():
            getattr(model, k)[...] = v


def _load_vector(model, kind: str, value: float):
    """BodyLoad on the tibia for a load of ``kind`` and signed size ``value`` (body axes)."""
    from .model import BodyLoad

    T = model.frames.T_tibia_anat
    s = kin.side_sign(model.side)
    x, z = T[:3, 0], T[:3, 2]
    zero = np.zeros(3)
    if kind == "ie_torque":
        return BodyLoad("tibia", zero, s * value * z, T[:3, 3].copy(), frame="body")
    if kind == "vv_torque":
        return BodyLoad("tibia", zero, s * value * x, T[:3, 3].copy(), frame="body")
    return BodyLoad("tibia", value * x, zero, T[:3, 3].copy(), frame="body")


def _hip_command_n(model, protocol: LaxityProtocol) -> float:
    """hip_is force: -compression, plus the hip-side weight when gravity is on."""
    g = np.asarray(model.rig.gravity_m_per_s2, dtype=np.float64)
    weight = float(np.linalg.norm(g)) * float(np.sum(np.asarray(model.rig.link_mass_kg)[:3]))
    return -protocol.compression_n + weight


def _response(model, kind: str) -> float:
    tf = model.tibiofemoral()
    return float(getattr(tf, LOAD_KINDS[kind][1])[0])


def run_laxity(model, protocol: LaxityProtocol, *,
               progress: Callable[[LaxityStep], bool | None] | None = None) -> list[LaxityCurveResult]:
    """Run every test of ``protocol`` on ``model`` (quasi-static, ``KneeModel.settle``).

    Parameters
    ----------
    model : KneeModel
        Left in the last settled state; ``build_laxity_model`` makes one with
        the protocol's gravity setting.
    protocol : LaxityProtocol
    progress : callable, optional
        ``progress(LaxityStep)`` after every settle of a load step; returning
        True stops the run with :class:`LaxityCanceled`.

    Returns
    -------
    list of LaxityCurveResult
        Ordered by flexion angle, then by the protocol's test order.
    """
    st = protocol.settle
    kw = dict(force_tol_n=st.force_tol_n, moment_tol_nm=st.moment_tol_nm,
              kinetic_energy_tol_j=st.kinetic_energy_tol_j, max_iterations=st.max_iterations,
              check_every=st.check_every)
    modes = dict(protocol.modes)
    hip = _hip_command_n(model, protocol)
    angles = sorted({a for t in protocol.tests for a in protocol.angles(t)})
    curves: list[LaxityCurveResult] = []
    for angle in angles:
        tests = [t for t in protocol.tests if any(abs(a - angle) < 1e-12 for a in protocol.angles(t))]
        model.reset()
        base = model.settle(modes=modes, loads={"hip_is": hip}, hold_flexion_rad=angle, **kw)
        snap = _Snapshot(model)
        for test in tests:
            ref = _response(model, test.load_kind)
            n = test.loads.size
            resp = np.zeros(n)
            conv = np.zeros(n, dtype=bool)
            rf = np.zeros(n)
            rm = np.zeros(n)
            its = np.zeros(n, dtype=np.int64)
            order = ([i for i in range(n) if test.loads[i] > 0],
                     [i for i in range(n - 1, -1, -1) if test.loads[i] < 0])
            for i in range(n):
                if test.loads[i] == 0.0:
                    resp[i], conv[i] = 0.0, base.converged
                    rf[i], rm[i], its[i] = base.residual_force_n, base.residual_moment_nm, base.iterations
            step = 0
            for branch in order:
                snap.restore(model)
                for i in branch:
                    res = model.settle(modes=modes, loads={"hip_is": hip}, hold_flexion_rad=angle,
                                       body_loads=[_load_vector(model, test.load_kind, float(test.loads[i]))], **kw)
                    resp[i] = _response(model, test.load_kind) - ref
                    conv[i] = res.converged
                    rf[i], rm[i], its[i] = res.residual_force_n, res.residual_moment_nm, res.iterations
                    step += 1
                    if progress is not None and progress(LaxityStep(test.name, angle, step, n, float(test.loads[i]),
                                                                    float(resp[i]), bool(conv[i]))):
                        raise LaxityCanceled(f"laxity test {protocol.name} canceled at {test.name}, "
                                             f"flexion {angle:.4f} rad, step {step}")
            snap.restore(model)
            curves.append(LaxityCurveResult(test.name, test.load_kind, float(angle), float(base.flexion_rad),
                                            test.loads.copy(), resp, conv, rf, rm, its))
    return curves


# ---------------------------------------------------------------- parameter overrides

#: attachment offset parameters: ``<body>_offset_<axis>_m``
_BODY_PREFIX = {"femoral": "femur", "tibial": "tibia", "patellar": "patella"}
_AXES = ("anterior", "superior", "medial")


def override_parameters() -> tuple[str, ...]:
    """Parameter names accepted by :func:`apply_overrides` (after ``<target>.``)."""
    offsets = tuple(f"{b}_offset_{a}_m" for b in _BODY_PREFIX for a in _AXES)
    return ("linear_stiffness", "reference_strain") + offsets


def _parse_overrides(overrides: Mapping) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for key, value in overrides.items():
        if isinstance(value, Mapping):
            for param, v in value.items():
                out.setdefault(str(key), {})[str(param)] = v
            continue
        if not isinstance(key, str) or "." not in key:
            raise ValueError(f"overrides: key {key!r} must be '<ligament or bundle>.<parameter>'")
        target, param = key.rsplit(".", 1)
        out.setdefault(target, {})[param] = value
    return out


def apply_overrides(specimen: Specimen, overrides: Mapping[str, Any]) -> Specimen:
    """Copy of ``specimen`` with ligament parameters changed.

    Parameters
    ----------
    specimen : Specimen
    overrides : mapping
        ``{"<target>.<parameter>": value}`` or ``{"<target>": {"<parameter>": value}}``.
        ``target`` is a ligament name (``sMCL_anterior``) or a bundle name
        (``LCL``: every ligament of the bundle). Parameters:

        - ``reference_strain`` (strain): set on every targeted ligament;
        - ``linear_stiffness`` (N per unit strain): the target's *total*,
          split over a bundle's ligaments in proportion to their current values;
        - ``<body>_offset_<axis>_m`` (m), body one of femoral, tibial,
          patellar and axis one of anterior, superior, medial: move the
          attachment on that bone along the bone's anatomical axis (medial is
          side-aware), relative to ``specimen``'s points.

    Returns
    -------
    Specimen

    Raises
    ------
    ValueError
        Unknown target or parameter, a non-finite value, or an offset on a
        bone the ligament is not attached to (the message names the key).
    """
    parsed = _parse_overrides(overrides)
    names = {lg.name for lg in specimen.ligaments}
    bundles: dict[str, list[str]] = {}
    for lg in specimen.ligaments:
        bundles.setdefault(lg.bundle, []).append(lg.name)
    frames = kin.anatomical_frames_from_specimen(specimen)
    s = kin.side_sign(specimen.side)
    T_by_body = {"femur": frames.T_femur_anat, "tibia": frames.T_tibia_anat, "patella": frames.T_patella_anat}
    allowed = set(override_parameters())
    changes: dict[str, dict[str, Any]] = {}
    current = {lg.name: lg for lg in specimen.ligaments}

    def _get(name, attr):
        return changes.get(name, {}).get(attr, getattr(current[name], attr))

    for target, params in parsed.items():
        if target in names:
            members = [target]
        elif target in bundles:
            members = bundles[target]
        else:
            raise ValueError(f"overrides: unknown ligament or bundle {target!r}; ligaments: {sorted(names)}, "
                             f"bundles: {sorted(bundles)}")
        for param, value in params.items():
            key = f"{target}.{param}"
            if param not in allowed:
                raise ValueError(f"overrides: {key}: unknown parameter; allowed: {sorted(allowed)}")
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(float(value)):
                raise ValueError(f"overrides: {key}: expected a finite number, got {value!r}")
            value = float(value)
            if param == "reference_strain":
                for m in members:
                    changes.setdefault(m, {})["reference_strain"] = value
            elif param == "linear_stiffness":
                if not value > 0:
                    raise ValueError(f"overrides: {key}: must be > 0, got {value}")
                old = np.array([_get(m, "linear_stiffness_n_per_strain") for m in members])
                for m, k_old in zip(members, old):
                    changes.setdefault(m, {})["linear_stiffness_n_per_strain"] = value * k_old / old.sum()
            else:
                prefix, _, rest = param.partition("_offset_")
                body = _BODY_PREFIX[prefix]
                axis = rest[: -len("_m")]
                T = T_by_body[body]
                direction = {"anterior": T[:3, 0], "superior": T[:3, 2], "medial": s * T[:3, 1]}[axis]
                for m in members:
                    lig = current[m]
                    moved = False
                    for end in ("origin", "insertion"):
                        if getattr(lig, f"{end}_body") == body:
                            pts = np.array(_get(m, f"{end}_m"), dtype=np.float64)
                            changes.setdefault(m, {})[f"{end}_m"] = pts + value * direction
                            moved = True
                    if not moved:
                        raise ValueError(f"overrides: {key}: ligament {m} is not attached to the {body}")
    return specimen.with_ligament_params(**changes) if changes else specimen
