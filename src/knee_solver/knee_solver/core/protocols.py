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
from collections.abc import Callable, Collection, Mapping, Sequence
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
    "SETTLE_METHODS",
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
    "check_override_key",
    "component_transforms",
    "nest_overrides",
    "OverrideError",
    "override_parameters",
    "protocol_dirs",
    "resolve_protocol",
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
#: ``settle`` keys of solver protocols -> the kind of value each takes. All but ``approach_step_deg``
#: (a laxity protocol's staged approach, see SettleSettings) are ``KneeModel.settle`` keywords.
SETTLE_FIELDS = {"force_tol_n": "number", "moment_tol_nm": "number", "kinetic_energy_tol_j": "number",
                 "max_iterations": "integer", "check_every": "integer", "stall_increments": "integer",
                 "method": "method", "newton_approach_force_n": "number", "newton_approach_moment_nm": "number",
                 "approach_step_deg": "number"}
#: tolerances of the intermediate settles of a staged approach (``settle.approach_step_deg``), N and N m
APPROACH_FORCE_TOL_N = 5.0
APPROACH_MOMENT_TOL_NM = 0.5
#: settle methods of a protocol (``KneeModel.settle(method=...)``)
SETTLE_METHODS = ("relaxation", "newton")


class LaxityProtocolError(ValueError):
    """Invalid laxity protocol; the message names the file and field."""


class SettleFieldError(ValueError):
    """A bad ``settle`` entry of a protocol: ``key`` names it ('' for the mapping itself)."""

    def __init__(self, key: str, reason: str):
        super().__init__(f"{key}: {reason}" if key else reason)
        self.key = key
        self.reason = reason


def parse_settle_fields(raw: Any, allowed: Collection[str] = tuple(SETTLE_FIELDS)) -> dict[str, Any]:
    """Checked values of a protocol's ``settle`` mapping (its file form), for laxity protocols and
    the solver protocols of ``trials`` alike.

    Numbers must be finite and positive (integers also whole); ``method`` one of
    ``SETTLE_METHODS``; keys among ``allowed`` (a subset of ``SETTLE_FIELDS``). None is no
    settings. Raises :class:`SettleFieldError` naming the key; callers add the file or field path.
    """
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise SettleFieldError("", "expected a mapping")
    bad = sorted(set(raw) - set(allowed))
    if bad:
        raise SettleFieldError("", f"unknown key(s) {bad}; allowed: {sorted(allowed)}")
    out: dict[str, Any] = {}
    for key, value in raw.items():
        kind = SETTLE_FIELDS[key]
        if kind == "method":
            if value not in SETTLE_METHODS:
                raise SettleFieldError(key, f"{value!r} not one of {list(SETTLE_METHODS)}")
            out[key] = value
            continue
        problem = _not_a_number(value)
        if problem:
            raise SettleFieldError(key, problem)
        if not value > 0:
            raise SettleFieldError(key, f"must be positive, got {value}")
        if kind == "integer":
            if int(value) != value:
                raise SettleFieldError(key, f"must be an integer, got {value}")
            out[key] = int(value)
        else:
            out[key] = float(value)
    return out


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
    """Tolerances and method of every ``KneeModel.settle`` call of a protocol (see its docstring).

    ``method``: ``'relaxation'`` (default: dynamic relaxation throughout, the reference path) or
    ``'newton'`` (relaxation only until near equilibrium, then a static Newton solve of the same
    out-of-balance forces; ``KneeModel.settle``). On ps_tka's calibration protocol, which uses
    it, the Newton path matches the reference within 0.19 deg at 30, 60 and 90 deg and takes
    a tenth of the time per evaluation (``bench_calibration.py --laxity-only`` prints both).
    ``kinetic_energy_tol_j`` applies to relaxation only (a Newton equilibrium is at rest).
    ``newton_approach_force_n`` / ``newton_approach_moment_nm``: the residual below which
    ``'newton'`` stops relaxing and starts Newton (``KneeModel.settle``'s defaults).

    ``stall_increments``: stop a relaxation (not converged) once its residual has not fallen by
    10 % in this many increments (``KneeModel.settle``); None (default) runs every relaxation to
    ``max_iterations``. It was set for two load steps of ps_tka's calibration protocol at 60 deg
    that limit-cycled for the whole 40 000 increments while the ALC's origin sat 12 mm anterior
    of the flexion axis; on the 37 relaxations of that protocol that converged then and the 123
    of the chapter 4 study's laxity cases, a limit of 10 000 increments never stopped one early.

    ``approach_step_rad`` (file: ``approach_step_deg``): flex the knee to each test angle from
    the reference pose in steps of at most this size, each settled loosely (``APPROACH_*``, by
    relaxation), as an operator flexes the knee on the rig, instead of one settle from the
    reference pose; None (default) for the one settle. On the natural knee at 90 deg the one
    settle left the patella off the femur (no patellofemoral contact, 15 deg of spin) for some
    ligament parameters, a second equilibrium that made the I-E curve jump by 1.2 deg between
    neighbouring inputs; 30 deg steps keep it on the femur.
    """

    force_tol_n: float = 0.2
    moment_tol_nm: float = 0.02
    kinetic_energy_tol_j: float = 1e-6
    max_iterations: int = 40_000
    check_every: int = 200
    method: str = "relaxation"
    approach_step_rad: float | None = None
    stall_increments: int | None = None
    newton_approach_force_n: float = 5.0
    newton_approach_moment_nm: float = 0.5


def _settle_dict(settle: SettleSettings) -> dict:
    """The file form of settle settings (the approach step in degrees; unset options left out)."""
    out = dataclasses.asdict(settle)
    step = out.pop("approach_step_rad")
    if step is not None:
        out["approach_step_deg"] = math.degrees(step)
    if out["stall_increments"] is None:
        del out["stall_increments"]
    return out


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
            "settle": _settle_dict(self.settle),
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
    iterations : (n,) int64, explicit increments of each settle (``settle.method: newton``:
        Newton iterations plus the increments of its relaxation approach or fallback)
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


def _not_a_number(value) -> str | None:
    """Why a file value is not a finite number (None if it is)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        hint = " (YAML 1.1 reads 1.0e5 as text: write 1.0e+5)" if isinstance(value, str) else ""
        return f"expected a finite number, got {value!r}{hint}"
    return None


def _num(source, where, value, *, positive=False, nonnegative=False) -> float:
    problem = _not_a_number(value)
    if problem:
        _fail(source, where, problem)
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
    try:
        st = parse_settle_fields(raw.get("settle"))
    except SettleFieldError as exc:
        _fail(source, f"settle.{exc.key}" if exc.key else "settle", exc.reason)
    if "approach_step_deg" in st:
        st["approach_step_rad"] = math.radians(st.pop("approach_step_deg"))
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


def protocol_dirs() -> tuple[pathlib.Path, ...]:
    """Directories searched for bundled protocol names: ``$KNEESIM_PROTOCOL_PATH`` (``:``-separated),
    then the ``protocols`` directory of the installed ``calibration`` package (located, not imported)."""
    import importlib.util

    dirs = [pathlib.Path(d) for d in os.environ.get("KNEESIM_PROTOCOL_PATH", "").split(os.pathsep) if d]
    spec = importlib.util.find_spec("calibration")
    if spec is not None and spec.submodule_search_locations:
        dirs += [pathlib.Path(d) / "protocols" for d in spec.submodule_search_locations]
    return tuple(d for d in dirs if d.is_dir())


def resolve_protocol(name_or_path: str | os.PathLike | Mapping, *, base_dir: str | os.PathLike | None = None,
                     field_name: str = "protocol") -> LaxityProtocol:
    """A laxity protocol given inline (a mapping), as a YAML path, or as a bundled name.

    A relative path is also tried against ``base_dir``; a name without a
    ``.yaml``/``.yml`` suffix is looked up in :func:`protocol_dirs`.

    :raises LaxityProtocolError: unknown name, unreadable file or invalid field (named).
    """
    if isinstance(name_or_path, Mapping):
        return parse_protocol(name_or_path, source=f"{field_name} (inline)")
    if not isinstance(name_or_path, (str, os.PathLike)) or not str(name_or_path).strip():
        raise LaxityProtocolError(f"{field_name}: expected a protocol mapping, a YAML path or a bundled name, "
                                  f"got {name_or_path!r}")
    p = pathlib.Path(name_or_path)
    if base_dir is not None and not p.is_absolute() and (pathlib.Path(base_dir) / p).exists():
        p = pathlib.Path(base_dir) / p
    if p.suffix.lower() in (".yaml", ".yml"):
        return load_protocol(p)
    for d in protocol_dirs():
        if (d / f"{p.name}.yaml").is_file():
            return load_protocol(d / f"{p.name}.yaml")
    known = sorted({q.stem for d in protocol_dirs() for q in d.glob("*.yaml")})
    raise LaxityProtocolError(f"{field_name}: no bundled protocol {str(name_or_path)!r}; known: {known}")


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
    """Every writable ndarray attribute of the model, restored in place (kernels keep their views).

    The contact active set (``model._cact``, a tuple of arrays, with its reference poses
    ``model._cref``) is a cache: restoring the reference poses without the selection made at
    them would leave a stale selection that misses samples in contact, so the restore marks
    it for reselection instead (the next force evaluation selects afresh, exactly).
    """

    def __init__(self, model):
        self.saved = {k: v.copy() for k, v in vars(model).items()
                      if isinstance(v, np.ndarray) and v.flags.writeable}

    def restore(self, model):
        for k, v in self.saved.items():
            getattr(model, k)[...] = v
        cref = getattr(model, "_cref", None)
        if cref is not None:
            cref[...] = np.nan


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


def hip_command_n(model, compression_n: float) -> float:
    """hip_is load command (N) that makes the knee carry ``compression_n``: minus the compression,
    plus the hip-side link weight when the model has gravity."""
    g = np.asarray(model.rig.gravity_m_per_s2, dtype=np.float64)
    weight = float(np.linalg.norm(g)) * float(np.sum(np.asarray(model.rig.link_mass_kg)[:3]))
    return -float(compression_n) + weight


def _hip_command_n(model, protocol: LaxityProtocol) -> float:
    return hip_command_n(model, protocol.compression_n)


def _response(model, kind: str) -> float:
    tf = model.tibiofemoral()
    return float(getattr(tf, LOAD_KINDS[kind][1])[0])


def settle_kwargs(settle: SettleSettings) -> dict:
    """``KneeModel.settle`` keyword arguments of a protocol's settle settings."""
    return dict(force_tol_n=settle.force_tol_n, moment_tol_nm=settle.moment_tol_nm,
                kinetic_energy_tol_j=settle.kinetic_energy_tol_j, max_iterations=settle.max_iterations,
                check_every=settle.check_every, method=settle.method, stall_increments=settle.stall_increments,
                newton_approach_force_n=settle.newton_approach_force_n,
                newton_approach_moment_nm=settle.newton_approach_moment_nm)


def settle_unloaded(model, protocol: LaxityProtocol, angle_rad: float):
    """Reset ``model``, flex it to ``angle_rad`` (in the protocol's approach steps) and settle it there
    under the protocol's compression with no other load; returns the last settle's result."""
    st = protocol.settle
    kw = settle_kwargs(st)
    modes = dict(protocol.modes)
    hip = _hip_command_n(model, protocol)
    model.reset()
    if st.approach_step_rad is not None:
        start = float(model.tibiofemoral().flexion_rad[0])
        n_steps = int(math.ceil(abs(angle_rad - start) / st.approach_step_rad - 1e-9))
        for k in range(1, n_steps):
            model.settle(modes=modes, loads={"hip_is": hip},
                         hold_flexion_rad=start + (angle_rad - start) * k / n_steps,
                         **dict(kw, force_tol_n=APPROACH_FORCE_TOL_N, moment_tol_nm=APPROACH_MOMENT_TOL_NM,
                                kinetic_energy_tol_j=math.inf, method="relaxation"))
    return model.settle(modes=modes, loads={"hip_is": hip}, hold_flexion_rad=angle_rad, **kw)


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
    kw = settle_kwargs(protocol.settle)
    modes = dict(protocol.modes)
    hip = _hip_command_n(model, protocol)
    angles = sorted({a for t in protocol.tests for a in protocol.angles(t)})
    curves: list[LaxityCurveResult] = []
    for angle in angles:
        tests = [t for t in protocol.tests if any(abs(a - angle) < 1e-12 for a in protocol.angles(t))]
        base = settle_unloaded(model, protocol, angle)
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

class OverrideError(ValueError):
    """Invalid override; the message names the field (``overrides.<path>``)."""


#: ligament parameters; a ``*_shift_*`` key is prefixed by the bone the moved end is attached to
LIGAMENT_PARAMETERS = ("reference_strain", "reference_strain_delta", "slack_length_delta_m",
                       "linear_stiffness_n_per_strain", "stiffness_scale")
#: bones whose attachments can be shifted: ``<bone>_shift_m`` (specimen axes) and
#: ``<bone>_shift_anatomical_m`` (that bone's anatomical axes)
SHIFT_BODIES = ("femur", "tibia", "patella", "quadriceps")
ANATOMICAL_AXES = ("anterior", "superior", "medial")
#: component rotations per body: name -> (anatomical axis index 0 x / 1 y / 2 z, sign factor per side)
#: (sign ``'s'``: multiplied by the side sign, +1 right, -1 left)
COMPONENT_ROTATIONS = {
    "femur": {"flexion": (1, 1.0), "internal": (2, "s")},
    "tibia": {"flexion": (1, 1.0), "internal": (2, "s")},
    "patella": {"flexion": (1, 1.0), "spin": (0, "-s"), "tilt": (2, "-s")},
}
COMPONENT_PARAMETERS = ("shift_m", "shift_anatomical_m", "rotate_anatomical_rad")
OVERRIDE_SECTIONS = ("ligaments", "components")


def override_parameters() -> tuple[str, ...]:
    """Leaf names accepted under ``ligaments.<target>.`` (a ``*_anatomical_*`` one takes ``.<axis>``)."""
    shifts = tuple(f"{b}_shift_m" for b in SHIFT_BODIES)
    anat = tuple(f"{b}_shift_anatomical_m.{a}" for b in SHIFT_BODIES[:3] for a in ANATOMICAL_AXES)
    return LIGAMENT_PARAMETERS + shifts + anat


def check_override_key(key: str) -> None:
    """Check the form of a flat override key without a specimen (calibration variable names).

    :raises OverrideError: naming the key.
    """
    parts = str(key).split(".")
    if parts[0] == "ligaments":
        if len(parts) < 3 or ".".join(parts[2:]) not in override_parameters():
            raise OverrideError(f"overrides.{key}: expected ligaments.<ligament or bundle>.<parameter>, "
                                f"parameter one of {list(override_parameters())}")
        return
    if parts[0] == "components":
        ok = len(parts) >= 3 and parts[2] in COMPONENT_PARAMETERS and (len(parts) == 3) == (parts[2] == "shift_m")
        if not ok:
            raise OverrideError(f"overrides.{key}: expected components.<component>.<parameter>[.<axis>], "
                                f"parameter one of {list(COMPONENT_PARAMETERS)}")
        return
    raise OverrideError(f"overrides.{key}: must start with one of {list(OVERRIDE_SECTIONS)}")


def nest_overrides(overrides: Mapping[str, Any]) -> dict:
    """Nested form of an overrides mapping whose keys may be dotted paths.

    ``{"ligaments.LCL.reference_strain": 0.05}`` and
    ``{"ligaments": {"LCL": {"reference_strain": 0.05}}}`` are the same
    override; both forms may be mixed. A path given twice is an error.
    """
    out: dict = {}

    def put(path: list[str], value, where: str):
        node = out
        for p in path[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise OverrideError(f"overrides.{where}: conflicts with a value set at a shorter path")
        if path[-1] in node:
            raise OverrideError(f"overrides.{where}: given twice")
        node[path[-1]] = value

    def walk(prefix: list[str], tree: Mapping):
        for k, v in tree.items():
            path = prefix + str(k).split(".")
            if isinstance(v, Mapping):
                walk(path, v)
            else:
                put(path, v, ".".join(path))

    if not isinstance(overrides, Mapping):
        raise OverrideError(f"overrides: expected a mapping, got {type(overrides).__name__}")
    walk([], overrides)
    return out


def _finite(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(float(value)):
        raise OverrideError(f"overrides.{where}: expected a finite number, got {value!r}")
    return float(value)


def _vector3(value: Any, where: str) -> np.ndarray:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 3:
        raise OverrideError(f"overrides.{where}: expected a list of 3 finite numbers (m), got {value!r}")
    return np.array([_finite(v, f"{where}[{i}]") for i, v in enumerate(value)])


def _anatomical_axes(specimen) -> dict[str, np.ndarray]:
    """(3, 3) columns anterior, superior, medial (side-aware) of each bone's anatomical frame, specimen axes."""
    frames = kin.anatomical_frames_from_specimen(specimen)
    s = kin.side_sign(specimen.side)
    out = {}
    for body, T in (("femur", frames.T_femur_anat), ("tibia", frames.T_tibia_anat),
                    ("patella", frames.T_patella_anat)):
        R = np.asarray(T)[:3, :3]
        out[body] = np.column_stack([R[:, 0], R[:, 2], s * R[:, 1]])
    return out


def _axis_mapping(value: Any, where: str, names: Sequence[str]) -> dict[str, float]:
    if not isinstance(value, Mapping) or not value or set(value) - set(names):
        raise OverrideError(f"overrides.{where}: expected a mapping of some of {list(names)} to numbers, "
                            f"got {value!r}")
    return {k: _finite(v, f"{where}.{k}") for k, v in value.items()}


def _rotation(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """(3, 3) rotation by ``angle_rad`` about unit ``axis`` (Rodrigues)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle_rad) * K + (1.0 - math.cos(angle_rad)) * (K @ K)


def component_transforms(specimen: Specimen, overrides: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Rigid transforms of the components named in ``overrides["components"]`` (see :func:`apply_overrides`).

    Returns
    -------
    dict component name -> (4, 4) float64 ``T_body_moved`` acting on the
    component's points in its body frame (m): ``x' = R (x - c) + c + t``.

    :raises OverrideError: naming the field.
    """
    comps = nest_overrides(overrides).get("components") or {}
    if not isinstance(comps, Mapping):
        raise OverrideError("overrides.components: expected a mapping component -> parameters")
    out: dict[str, np.ndarray] = {}
    axes = None
    s = kin.side_sign(specimen.side)
    for name, params in comps.items():
        where = f"components.{name}"
        if name not in specimen.components:
            raise OverrideError(f"overrides.{where}: specimen {specimen.name!r} has no component {name!r}; "
                                f"known: {sorted(specimen.components)}")
        if not isinstance(params, Mapping) or set(params) - set(COMPONENT_PARAMETERS):
            raise OverrideError(f"overrides.{where}: expected a mapping with some of {list(COMPONENT_PARAMETERS)}, "
                                f"got {params!r}")
        comp = specimen.components[name]
        body = comp.body
        R = np.eye(3)
        t = np.zeros(3)
        if "shift_m" in params:
            t = t + _vector3(params["shift_m"], f"{where}.shift_m")
        if "shift_anatomical_m" in params or "rotate_anatomical_rad" in params:
            if axes is None:
                axes = _anatomical_axes(specimen)
            if body not in axes:
                raise OverrideError(f"overrides.{where}: its body {body!r} has no anatomical frame")
        if "shift_anatomical_m" in params:
            d = _axis_mapping(params["shift_anatomical_m"], f"{where}.shift_anatomical_m", ANATOMICAL_AXES)
            for ax, dist in d.items():
                t = t + dist * axes[body][:, ANATOMICAL_AXES.index(ax)]
        if "rotate_anatomical_rad" in params:
            allowed = COMPONENT_ROTATIONS[body]
            ang = _axis_mapping(params["rotate_anatomical_rad"], f"{where}.rotate_anatomical_rad", list(allowed))
            frames = kin.anatomical_frames_from_specimen(specimen)
            A = np.asarray({"femur": frames.T_femur_anat, "tibia": frames.T_tibia_anat,
                            "patella": frames.T_patella_anat}[body])[:3, :3]
            # body-fixed sequence about the anatomical axes: M-L (y), then A-P (x), then S-I (z)
            for ax_index in (1, 0, 2):
                for rname, (k, sign) in allowed.items():
                    if k != ax_index or rname not in ang:
                        continue
                    f = {"s": s, "-s": -s}.get(sign, sign)
                    R = R @ _rotation(A[:, k], f * ang[rname])
        mesh = comp.mesh
        c = np.asarray(mesh.center_mass if mesh.is_volume else mesh.centroid, dtype=np.float64)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = c - R @ c + t
        out[name] = T
    return out


def apply_overrides(specimen: Specimen, overrides: Mapping[str, Any]) -> Specimen:
    """Copy of ``specimen`` with ligament parameters and component placements changed.

    The one override vocabulary of kneesim (laxity calibration, RunTrial
    goals, study files). SI units; keys are dotted paths or nested mappings
    (:func:`nest_overrides`)::

        ligaments:
          <ligament or bundle>:              # a bundle name: every ligament of the bundle
            reference_strain: 0.03           # absolute
            reference_strain_delta: -0.01    # added to the current value
            slack_length_delta_m: 0.01       # slack length change of the mean fibre, through
                                             # the reference strain: eps' = L / (L / (1 + eps) + d) - 1
            linear_stiffness_n_per_strain: 5000  # absolute; for a bundle the bundle *total*,
                                             # split over its ligaments in proportion to their values
            stiffness_scale: 1.2             # multiplies the current value
            <bone>_shift_m: [dx, dy, dz]     # move the end attached to <bone> (femur, tibia,
                                             # patella, quadriceps), specimen axes
            <bone>_shift_anatomical_m: {anterior: 0.001, superior: 0.0, medial: 0.0}
                                             # the same along <bone>'s anatomical axes (medial
                                             # side-aware); femur, tibia or patella
        components:
          <component>:                       # rigid motion of the mesh in its body frame
            shift_m: [dx, dy, dz]
            shift_anatomical_m: {anterior: .., superior: .., medial: ..}
            rotate_anatomical_rad: {flexion: .., internal: ..}   # femur / tibia components
                                   {flexion: .., tilt: .., spin: ..}   # patellar component

    Within one ligament target the fields apply in the order listed above
    (absolute strain, then delta, then slack change; stiffness absolute, then
    scale). Component rotations are about the component's centre of volume,
    body-fixed about its bone's anatomical axes in the order M-L (``flexion``,
    the sense of positive knee / patellar flexion), A-P (``spin``: distal pole
    lateral positive, as ``kinematics.PatellofemoralKinematics``), S-I
    (``internal``: anterior face turning medial; ``tilt``: anterior face
    turning lateral); then the shift. Contact pairs use the moved mesh (the
    model's contact geometry must be rebuilt for it); the bone, its landmarks
    and every ligament stay where they were.

    Parameters
    ----------
    specimen : Specimen
    overrides : mapping, sections ``ligaments`` and/or ``components``

    Returns
    -------
    Specimen (the same object when nothing changes)

    Raises
    ------
    OverrideError (a ValueError)
        Unknown section, target or parameter, a non-finite value, a shift of
        a bone the ligament is not attached to; the message names the field.
    """
    tree = nest_overrides(overrides)
    bad = sorted(set(tree) - set(OVERRIDE_SECTIONS))
    if bad:
        raise OverrideError(f"overrides: unknown section(s) {bad}; expected {list(OVERRIDE_SECTIONS)}")
    ligs = tree.get("ligaments") or {}
    if not isinstance(ligs, Mapping):
        raise OverrideError("overrides.ligaments: expected a mapping <ligament or bundle> -> parameters")
    names = [lg.name for lg in specimen.ligaments]
    bundles: dict[str, list[str]] = {}
    for lg in specimen.ligaments:
        bundles.setdefault(lg.bundle, []).append(lg.name)
    current = {lg.name: lg for lg in specimen.ligaments}
    changes: dict[str, dict[str, Any]] = {}
    axes = None
    shift_keys = {f"{b}_shift_m": b for b in SHIFT_BODIES}
    anat_keys = {f"{b}_shift_anatomical_m": b for b in SHIFT_BODIES[:3]}
    allowed = set(LIGAMENT_PARAMETERS) | set(shift_keys) | set(anat_keys)

    def get(name, attr):
        return changes.get(name, {}).get(attr, getattr(current[name], attr))

    for target, params in ligs.items():
        where = f"ligaments.{target}"
        if target in current:
            members = [target]
        elif target in bundles:
            members = bundles[target]
        else:
            raise OverrideError(f"overrides.{where}: unknown ligament or bundle {target!r} in specimen "
                                f"{specimen.name!r}; ligaments: {sorted(names)}, bundles: {sorted(bundles)}")
        if not isinstance(params, Mapping):
            raise OverrideError(f"overrides.{where}: expected a mapping parameter -> value")
        unknown = sorted(set(params) - allowed)
        if unknown:
            raise OverrideError(f"overrides.{where}.{unknown[0]}: unknown parameter; allowed: {sorted(allowed)}")
        for m in members:
            ch = changes.setdefault(m, {})
            if "reference_strain" in params:
                ch["reference_strain"] = _finite(params["reference_strain"], f"{where}.reference_strain")
            for key in ("reference_strain_delta", "slack_length_delta_m"):
                if key not in params:
                    continue
                d = _finite(params[key], f"{where}.{key}")
                eps = get(m, "reference_strain")
                if eps is None:
                    raise OverrideError(f"overrides.{where}.{key}: ligament {m} is defined by its slack length, "
                                        "not a reference strain")
                if key == "reference_strain_delta":
                    ch["reference_strain"] = eps + d
                else:
                    rec = current[m].recruitment_length_m
                    length = float(np.mean(current[m].reference_length_m if rec is None else rec))
                    slack = length / (1.0 + eps) + d
                    if not slack > 0:
                        raise OverrideError(f"overrides.{where}.{key}: slack length of {m} would be {slack} m")
                    ch["reference_strain"] = length / slack - 1.0
        if "linear_stiffness_n_per_strain" in params:
            value = _finite(params["linear_stiffness_n_per_strain"], f"{where}.linear_stiffness_n_per_strain")
            if not value > 0:
                raise OverrideError(f"overrides.{where}.linear_stiffness_n_per_strain: must be > 0, got {value}")
            old = np.array([get(m, "linear_stiffness_n_per_strain") for m in members])
            for m, k_old in zip(members, old):
                changes[m]["linear_stiffness_n_per_strain"] = value * k_old / old.sum()
        if "stiffness_scale" in params:
            f = _finite(params["stiffness_scale"], f"{where}.stiffness_scale")
            if not f > 0:
                raise OverrideError(f"overrides.{where}.stiffness_scale: linear stiffness must stay > 0, "
                                    f"got a scale of {f}")
            for m in members:
                changes[m]["linear_stiffness_n_per_strain"] = f * get(m, "linear_stiffness_n_per_strain")
        for key in [k for k in params if k in shift_keys or k in anat_keys]:
            body = shift_keys.get(key) or anat_keys[key]
            if key in shift_keys:
                shift = _vector3(params[key], f"{where}.{key}")
            else:
                if axes is None:
                    axes = _anatomical_axes(specimen)
                d = _axis_mapping(params[key], f"{where}.{key}", ANATOMICAL_AXES)
                shift = sum(dist * axes[body][:, ANATOMICAL_AXES.index(ax)] for ax, dist in d.items())
            for m in members:
                moved = False
                for end in ("origin", "insertion"):
                    if getattr(current[m], f"{end}_body") == body:
                        changes[m][f"{end}_m"] = np.array(get(m, f"{end}_m"), dtype=np.float64) + shift
                        moved = True
                if not moved:
                    raise OverrideError(f"overrides.{where}.{key}: ligament {m} is not attached to the {body}")
    changes = {k: v for k, v in changes.items() if v}
    out = specimen
    if changes:
        try:
            out = specimen.with_ligament_params(**changes)
        except (KeyError, ValueError) as exc:
            raise OverrideError(f"overrides.ligaments: {exc}") from None
    transforms = component_transforms(specimen, tree)
    if transforms:
        comps = dict(out.components)
        for name, T in transforms.items():
            comps[name] = dataclasses.replace(comps[name], mesh=comps[name].mesh.copy().apply_transform(T))
        out = dataclasses.replace(out, components=comps)
    return out
