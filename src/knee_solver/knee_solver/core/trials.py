"""One complete trial: a specimen with parameter overrides, a protocol, named outputs (no ROS).

This is what the ``trial_worker`` node runs for each ``knee_msgs/action/RunTrial``
goal, and what a study's local process pool runs, so the two give identical
numbers for the same request.

Request
-------
``specimen``      bundled name (``natural``, ``ps_tka``, ...) or a specimen directory
``rig_config``    rig YAML path, empty = bundled KKS
``protocol``      mapping (or YAML text / path of a YAML file) with a ``type`` key
``overrides``     mapping (or YAML text) of parameter overrides, see below
``outputs``       names of the outputs to return (empty = every output of the protocol)
``seed``          passed to the protocol (the bundled protocols draw no random numbers)
``timeout_s``     wall-time limit, 0 = none (control only: never enters the physics)

Overrides (all optional, SI units, a study maps each random input to one entry)::

    ligaments:
      <name or bundle>:                     # a bundle name applies to all its ligaments
        reference_strain: 0.03              # absolute
        reference_strain_delta: -0.01       # added to the specimen's value
        slack_length_delta_m: 0.01          # slack length change (via the reference strain of the
                                            # mean fibre: eps' = L / (L / (1 + eps) + d) - 1)
        linear_stiffness_n_per_strain: 5000 # absolute
        stiffness_scale: 1.2                # multiplies the specimen's value
        origin_shift_m: [dx, dy, dz]        # added to every fibre origin, specimen frame
        insertion_shift_m: [dx, dy, dz]
        origin_shift_anatomical_m: {anterior: 0.001, superior: -0.001, medial: 0.0}
        insertion_shift_anatomical_m: {...} # along the body's anatomical axes (Grood-Suntay frames)
    inputs: {name: value}                   # the analytic protocol's inputs

Protocols (``protocol["type"]``):

``analytic``
    A closed-form function of ``overrides["inputs"]`` with a configurable
    per-trial cost (for testing the distributed machinery, the OpenTURNS
    cross-check and the scaling benchmark). No model is built.
``laxity``
    Quasi-static laxity test of the natural knee (METHODS 8): settle under a
    compressive load, hold flexion, apply A-P force or I-E torque steps on the
    tibia, report the tibial displacement relative to the unloaded state.
``pf_squat``
    Quasi-static squat: settle at flexion angles with quadriceps and
    tibiofemoral compression, report patellofemoral kinematics over flexion.

Status of a trial: ``ok``, ``diverged`` (the solver did not converge or
produced non-finite values), ``timeout``, ``bad_input`` (the message names
the field) or ``canceled``. :meth:`TrialRunner.run` never raises for a bad
trial: it returns an outcome with that status.

Built models are cached per (specimen, rig, model options) within a runner:
the contact model (signed-distance fields, seconds to build) is reused and
only the ligaments are rebuilt when overrides change them.
"""

from __future__ import annotations

import functools
import hashlib
import math
import time
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

__all__ = [
    "PROTOCOLS",
    "STATUSES",
    "TrialError",
    "TrialOutcome",
    "TrialRequest",
    "TrialRunner",
    "analytic_function",
    "apply_overrides",
    "model_revision",
    "parse_request",
]

STATUSES = ("ok", "diverged", "timeout", "bad_input", "canceled")
_CORE_DIR = Path(__file__).resolve().parent


class TrialError(Exception):
    """A trial that cannot produce outputs; ``status`` is one of ``STATUSES`` (not ``ok``)."""

    def __init__(self, status: str, message: str):
        assert status in STATUSES[1:], status
        super().__init__(message)
        self.status = status


def _bad(message: str) -> TrialError:
    return TrialError("bad_input", message)


# ---------------------------------------------------------------- request

@dataclass(frozen=True)
class TrialRequest:
    """A validated trial request (see the module docstring)."""

    specimen: str
    protocol: Mapping[str, Any]
    overrides: Mapping[str, Any] = field(default_factory=dict)
    outputs: tuple[str, ...] = ()
    rig_config: str = ""
    seed: int = 0
    timeout_s: float = 0.0
    trial_id: str = ""


def _load_yaml_field(value: Any, field_name: str) -> Mapping:
    if value is None or (isinstance(value, str) and not value.strip()):
        return {}
    if isinstance(value, Mapping):
        return value
    if not isinstance(value, str):
        raise _bad(f"{field_name}: expected a mapping or YAML text, got {type(value).__name__}")
    text = value
    if "\n" not in value and value.strip().endswith((".yaml", ".yml")):
        path = Path(value.strip())
        if not path.is_file():
            raise _bad(f"{field_name}: file {value!r} does not exist")
        text = path.read_text(encoding="utf-8")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise _bad(f"{field_name}: not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise _bad(f"{field_name}: must be a mapping, got {type(data).__name__}")
    return data


def parse_request(*, specimen: str, protocol: Any, overrides: Any = None, outputs: Sequence[str] = (),
                  rig_config: str = "", seed: int = 0, timeout_s: float = 0.0, trial_id: str = "") -> TrialRequest:
    """Validate the fields of a RunTrial goal.

    :raises TrialError: status ``bad_input``, the message naming the field.
    """
    proto = dict(_load_yaml_field(protocol, "protocol"))
    kind = proto.get("type")
    if kind not in PROTOCOLS:
        raise _bad(f"protocol.type: must be one of {sorted(PROTOCOLS)}, got {kind!r}")
    ov = _load_yaml_field(overrides, "overrides_yaml")
    unknown = set(ov) - {"ligaments", "inputs"}
    if unknown:
        # Component alignment (``components``) and muscle load shares (``loads``) are not overridable yet.
        raise _bad(f"overrides_yaml: unsupported key(s) {sorted(unknown)}; supported: 'ligaments', 'inputs'")
    if not isinstance(timeout_s, (int, float)) or not math.isfinite(timeout_s) or timeout_s < 0:
        raise _bad(f"timeout_s: must be a finite number >= 0, got {timeout_s!r}")
    if PROTOCOLS[kind].needs_model and not specimen:
        raise _bad("specimen_path: required by protocol type " + repr(kind))
    return TrialRequest(specimen=str(specimen), protocol=proto, overrides=ov,
                        outputs=tuple(str(o) for o in outputs), rig_config=str(rig_config or ""),
                        seed=int(seed), timeout_s=float(timeout_s), trial_id=str(trial_id))


# ---------------------------------------------------------------- outcome

@dataclass(frozen=True)
class TrialOutcome:
    """Result of one trial.

    Attributes
    ----------
    status : str, one of ``STATUSES``
    message : str
    output_names : tuple of str
    output_lengths : tuple of int
    output_values : (sum(output_lengths),) float64 ndarray, SI units, outputs concatenated
    model_revision : str
    wall_time_s : float, s
    """

    status: str
    message: str
    output_names: tuple[str, ...]
    output_lengths: tuple[int, ...]
    output_values: np.ndarray
    model_revision: str
    wall_time_s: float

    @property
    def success(self) -> bool:
        return self.status == "ok"

    def as_dict(self) -> dict[str, np.ndarray]:
        """Outputs by name, each a (length,) float64 array."""
        out, start = {}, 0
        for name, n in zip(self.output_names, self.output_lengths):
            out[name] = self.output_values[start:start + n]
            start += n
        return out


# ---------------------------------------------------------------- revisions

def _hash_files(paths: Sequence[Path]) -> str:
    h = hashlib.sha256()
    for p in sorted(paths):
        h.update(p.name.encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def model_revision(protocol_type: str) -> str:
    """Revision of the code a protocol's results depend on (part of every trial key).

    Hashed once per process (the code a process runs is the code it imported).

    ``analytic``: this module; solver protocols: every ``knee_solver.core``
    source file. A worker reports it with each result so an orchestrator can
    refuse results from different code.
    """
    if protocol_type not in PROTOCOLS:
        raise ValueError(f"protocol type: must be one of {sorted(PROTOCOLS)}, got {protocol_type!r}")
    if PROTOCOLS[protocol_type].needs_model:
        return f"knee_solver-core-{_hash_files(list(_CORE_DIR.glob('*.py')))}"
    return f"analytic-{_hash_files([Path(__file__)])}"


# ---------------------------------------------------------------- overrides

_LIG_KEYS = {"reference_strain", "reference_strain_delta", "slack_length_delta_m", "linear_stiffness_n_per_strain", "stiffness_scale",
             "origin_shift_m", "insertion_shift_m", "origin_shift_anatomical_m", "insertion_shift_anatomical_m"}
_ANAT_AXES = {"anterior": 0, "superior": 1, "medial": 2}


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _bad(f"{where}: must be a finite number, got {value!r}")
    return float(value)


def _anatomical_axes_world(specimen) -> dict[str, np.ndarray]:
    """(3, 3) rows anterior, superior, medial of each bone's anatomical frame, specimen coordinates.

    The anatomical frames of ``kinematics`` have x anterior, y medial-lateral
    (the flexion axis) and z superior for a right knee; we report the row
    pointing medially whatever the side.
    """
    from . import kinematics as kin

    frames = kin.anatomical_frames_from_specimen(specimen)
    out = {}
    for body, T in (("femur", frames.T_femur_anat), ("tibia", frames.T_tibia_anat),
                    ("patella", frames.T_patella_anat)):
        R = np.asarray(T)[:3, :3]
        out[body] = np.stack([R[:, 0], R[:, 2], R[:, 1]])
    return out


def apply_overrides(specimen, overrides: Mapping[str, Any]):
    """Copy of ``specimen`` with the ``ligaments`` overrides of the module docstring applied.

    :raises TrialError: ``bad_input`` naming the override field.
    """
    ligs = overrides.get("ligaments") or {}
    if not isinstance(ligs, Mapping):
        raise _bad("overrides_yaml.ligaments: must be a mapping")
    if not ligs:
        return specimen
    by_name = {lig.name: lig for lig in specimen.ligaments}
    axes = None
    changes: dict[str, dict[str, Any]] = {}
    for target, fields in ligs.items():
        where = f"overrides_yaml.ligaments.{target}"
        members = [lig for lig in specimen.ligaments if lig.name == target or lig.bundle == target]
        if not members:
            raise _bad(f"{where}: no ligament or bundle {target!r} in specimen {specimen.name!r}; "
                       f"known: {sorted(set(by_name) | {lig.bundle for lig in specimen.ligaments})}")
        if not isinstance(fields, Mapping):
            raise _bad(f"{where}: must be a mapping")
        unknown = set(fields) - _LIG_KEYS
        if unknown:
            raise _bad(f"{where}: unknown field(s) {sorted(unknown)}; expected {sorted(_LIG_KEYS)}")
        for lig in members:
            ch = changes.setdefault(lig.name, {})
            cur_strain = ch.get("reference_strain", lig.reference_strain)
            if "reference_strain" in fields:
                ch["reference_strain"] = _number(fields["reference_strain"], f"{where}.reference_strain")
            if "reference_strain_delta" in fields:
                d = _number(fields["reference_strain_delta"], f"{where}.reference_strain_delta")
                base = ch.get("reference_strain", cur_strain)
                if base is None:
                    raise _bad(f"{where}.reference_strain_delta: ligament {lig.name} is defined by its slack "
                               "length, not a reference strain")
                ch["reference_strain"] = base + d
            if "slack_length_delta_m" in fields:
                d = _number(fields["slack_length_delta_m"], f"{where}.slack_length_delta_m")
                eps = ch.get("reference_strain", cur_strain)
                if eps is None:
                    raise _bad(f"{where}.slack_length_delta_m: ligament {lig.name} has no reference strain")
                length = float(np.mean(lig.reference_length_m))
                slack = length / (1.0 + eps) + d
                if not slack > 0:
                    raise _bad(f"{where}.slack_length_delta_m: slack length would be {slack} m")
                ch["reference_strain"] = length / slack - 1.0
            k = ch.get("linear_stiffness_n_per_strain", lig.linear_stiffness_n_per_strain)
            if "linear_stiffness_n_per_strain" in fields:
                k = _number(fields["linear_stiffness_n_per_strain"], f"{where}.linear_stiffness_n_per_strain")
            if "stiffness_scale" in fields:
                k = k * _number(fields["stiffness_scale"], f"{where}.stiffness_scale")
            if "linear_stiffness_n_per_strain" in fields or "stiffness_scale" in fields:
                if not k > 0:
                    raise _bad(f"{where}: linear stiffness must stay > 0, got {k} N/strain")
                ch["linear_stiffness_n_per_strain"] = k
            for end, body in (("origin", lig.origin_body), ("insertion", lig.insertion_body)):
                pts = np.array(ch.get(f"{end}_m", getattr(lig, f"{end}_m")), dtype=np.float64)
                moved = False
                key = f"{end}_shift_m"
                if key in fields:
                    shift = np.asarray(fields[key], dtype=np.float64) if isinstance(fields[key], Sequence) else None
                    if shift is None or shift.shape != (3,) or not np.all(np.isfinite(shift)):
                        raise _bad(f"{where}.{key}: must be a list of 3 finite numbers (m)")
                    pts = pts + shift
                    moved = True
                key = f"{end}_shift_anatomical_m"
                if key in fields:
                    spec_axes = fields[key]
                    if not isinstance(spec_axes, Mapping) or set(spec_axes) - set(_ANAT_AXES):
                        raise _bad(f"{where}.{key}: must map some of {sorted(_ANAT_AXES)} to distances (m)")
                    if axes is None:
                        axes = _anatomical_axes_world(specimen)
                    if body not in axes:
                        raise _bad(f"{where}.{key}: {end} body {body!r} has no anatomical frame")
                    for ax, dist in spec_axes.items():
                        pts = pts + _number(dist, f"{where}.{key}.{ax}") * axes[body][_ANAT_AXES[ax]]
                    moved = True
                if moved:
                    ch[f"{end}_m"] = pts
    try:
        return specimen.with_ligament_params(**changes)
    except (KeyError, ValueError) as exc:
        raise _bad(f"overrides_yaml.ligaments: {exc}") from exc


# ---------------------------------------------------------------- protocol context

class _Context:
    """What a protocol gets: the request, a model factory, cancel/timeout checks, progress."""

    def __init__(self, runner: "TrialRunner", request: TrialRequest, should_stop: Callable[[], bool] | None,
                 progress: Callable[[float, float], None] | None, start_s: float):
        self.request = request
        self._runner = runner
        self._should_stop = should_stop
        self._progress = progress
        self._deadline = start_s + request.timeout_s if request.timeout_s > 0 else math.inf

    def check(self) -> None:
        """Raise ``canceled`` or ``timeout`` between protocol steps."""
        if self._should_stop is not None and self._should_stop():
            raise TrialError("canceled", "trial canceled")
        if time.monotonic() > self._deadline:
            raise TrialError("timeout", f"trial exceeded timeout_s = {self.request.timeout_s:g} s")

    def remaining_s(self) -> float:
        return self._deadline - time.monotonic()

    def progress(self, fraction: float, sim_time_s: float = 0.0) -> None:
        if self._progress is not None:
            self._progress(float(fraction), float(sim_time_s))

    def model(self, options: Mapping[str, Any] | None = None):
        """A KneeModel of the request's specimen with its overrides, at the mounting pose."""
        return self._runner._model(self.request, dict(options or {}))


@dataclass(frozen=True)
class _Protocol:
    fn: Callable[[_Context, Mapping[str, Any]], dict[str, np.ndarray]]
    needs_model: bool
    keys: frozenset


PROTOCOLS: dict[str, _Protocol] = {}


def _register(name: str, *, needs_model: bool, keys: Sequence[str]):
    def deco(fn):
        PROTOCOLS[name] = _Protocol(fn, needs_model, frozenset({"type", *keys}))
        return fn
    return deco


def _check_keys(proto: Mapping, kind: str) -> None:
    unknown = set(proto) - PROTOCOLS[kind].keys
    if unknown:
        raise _bad(f"protocol: unknown key(s) {sorted(unknown)} for type {kind!r}; "
                   f"expected {sorted(PROTOCOLS[kind].keys)}")


# ---------------------------------------------------------------- analytic protocol

ANALYTIC_FUNCTIONS = ("linear", "smooth")


def analytic_function(name: str, x: np.ndarray, n_points: int) -> np.ndarray:
    """Closed-form test responses of inputs ``x`` over ``n_points`` points ``t in [0, 1]``.

    ``linear``: ``y_k = sum_i c_i x_i (1 + t_k)`` with ``c_i = 1 / (i + 1)``
    (a normal input set gives an exactly normal output, so AMV is exact).
    ``smooth``: the linear part plus ``0.05 sum_i x_i^2 t_k + 0.1 sin(x_0) (1 - t_k)``.

    Parameters
    ----------
    x : (n_inputs,) float64
    n_points : int

    Returns
    -------
    (n_points,) float64
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    t = np.linspace(0.0, 1.0, n_points) if n_points > 1 else np.zeros(1)
    c = 1.0 / (np.arange(x.size) + 1.0)
    lin = float(c @ x)
    if name == "linear":
        return lin * (1.0 + t)
    if name == "smooth":
        return lin * (1.0 + t) + 0.05 * float(x @ x) * t + 0.1 * math.sin(float(x[0])) * (1.0 - t)
    raise _bad(f"protocol.function: must be one of {ANALYTIC_FUNCTIONS}, got {name!r}")


@_register("analytic", needs_model=False, keys=("function", "n_points", "cost_s", "cost_mode", "diverge_if"))
def _analytic(ctx: _Context, proto: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """``{type: analytic, function: smooth, n_points: 5, cost_s: 0.05, cost_mode: sleep | busy,
    diverge_if: {input: name, above: value}}``; inputs from ``overrides.inputs`` in their given order."""
    _check_keys(proto, "analytic")
    inputs = ctx.request.overrides.get("inputs")
    if not isinstance(inputs, Mapping) or not inputs:
        raise _bad("overrides_yaml.inputs: the analytic protocol needs a non-empty mapping of input values")
    x = np.array([_number(v, f"overrides_yaml.inputs.{k}") for k, v in inputs.items()], dtype=np.float64)
    n_points = proto.get("n_points", 1)
    if isinstance(n_points, bool) or not isinstance(n_points, int) or n_points < 1:
        raise _bad(f"protocol.n_points: must be an integer >= 1, got {n_points!r}")
    cost_s = _number(proto.get("cost_s", 0.0), "protocol.cost_s")
    mode = proto.get("cost_mode", "sleep")
    if mode not in ("sleep", "busy"):
        raise _bad(f"protocol.cost_mode: must be 'sleep' or 'busy', got {mode!r}")
    diverge = proto.get("diverge_if")
    if diverge is not None:
        if not isinstance(diverge, Mapping) or set(diverge) != {"input", "above"}:
            raise _bad("protocol.diverge_if: must be {input: name, above: value}")
        if diverge["input"] not in inputs:
            raise _bad(f"protocol.diverge_if.input: {diverge['input']!r} is not one of the inputs {list(inputs)}")
    y = analytic_function(str(proto.get("function", "smooth")), x, n_points)
    # The cost, in slices so cancel and timeout are honoured within ~10 ms: wall time asleep
    # ("sleep"), or CPU time of this thread spinning ("busy", CPU-bound like the solver).
    clock = time.monotonic if mode == "sleep" else time.thread_time
    end = clock() + cost_s
    steps = 0
    while True:
        ctx.check()
        left = end - clock()
        if left <= 0:
            break
        if mode == "sleep":
            time.sleep(min(left, 0.01))
        else:
            stop = clock() + min(left, 0.01)
            while clock() < stop:
                steps += 1
        ctx.progress(1.0 - max(left, 0.0) / cost_s if cost_s > 0 else 1.0)
    if diverge is not None and float(inputs[diverge["input"]]) > _number(diverge["above"], "protocol.diverge_if.above"):
        raise TrialError("diverged", f"analytic protocol: input {diverge['input']} = {inputs[diverge['input']]} "
                                     f"> {diverge['above']} (configured divergence)")
    return {"y": y}


# ---------------------------------------------------------------- solver protocols

def _settle_ok(res, what: str) -> None:
    if not res.converged:
        raise TrialError("diverged", f"{what}: settle did not converge ({res.message}; residual force "
                                     f"{res.residual_force_n:.3g} N, moment {res.residual_moment_nm:.3g} N m)")


def _finite(name: str, a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise TrialError("diverged", f"output {name}: non-finite values")
    return a


def _positive_list(proto: Mapping, key: str, default: Sequence[float]) -> np.ndarray:
    v = proto.get(key, default)
    if not isinstance(v, Sequence) or isinstance(v, str) or not v:
        raise _bad(f"protocol.{key}: must be a non-empty list of numbers")
    return np.array([_number(e, f"protocol.{key}") for e in v], dtype=np.float64)


_SETTLE_KEYS = ("force_tol_n", "moment_tol_nm", "max_iterations")


def _settle_kwargs(proto: Mapping) -> dict:
    s = proto.get("settle", {}) or {}
    if not isinstance(s, Mapping) or set(s) - set(_SETTLE_KEYS):
        raise _bad(f"protocol.settle: must map some of {list(_SETTLE_KEYS)}")
    out = {}
    for k, v in s.items():
        out[k] = int(_number(v, f"protocol.settle.{k}")) if k == "max_iterations" else _number(v, f"protocol.settle.{k}")
    return out


@_register("laxity", needs_model=True,
           keys=("flexion_deg", "loads", "compression_n", "settle", "model_options"))
def _laxity(ctx: _Context, proto: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Natural-knee laxity (METHODS 8, ch. 4): ``{type: laxity, flexion_deg: [0, 90],
    loads: {ap_n: [-134, 134], ie_nm: [-10, 10]}, compression_n: 50}``.

    At each flexion angle the femur is settled with the flexion held and a
    compressive load on the tibia; then each A-P force (tibia, anterior +) and
    each I-E torque (tibia, internal +) is applied alone and the knee settled
    again from the unloaded state. Outputs ``ap_<flex>deg_m`` (the tibial
    anterior translation change, m, one value per A-P load) and
    ``ie_<flex>deg_rad`` (internal rotation change, rad, one per torque).
    """
    _check_keys(proto, "laxity")
    flex = _positive_list(proto, "flexion_deg", [0.0, 90.0])
    loads = proto.get("loads", {"ap_n": [-134.0, 134.0], "ie_nm": [-10.0, 10.0]})
    if not isinstance(loads, Mapping) or not loads or set(loads) - {"ap_n", "ie_nm"}:
        raise _bad("protocol.loads: must map 'ap_n' and/or 'ie_nm' to lists of loads")
    ap = _positive_list(loads, "ap_n", [0.0]) if "ap_n" in loads else np.zeros(0)
    ie = _positive_list(loads, "ie_nm", [0.0]) if "ie_nm" in loads else np.zeros(0)
    compression_n = _number(proto.get("compression_n", 50.0), "protocol.compression_n")
    kw = _settle_kwargs(proto)
    from .model import BodyLoad

    model = ctx.model(proto.get("model_options"))
    frames = model.frames
    out: dict[str, np.ndarray] = {}
    n_total = len(flex) * (1 + ap.size + ie.size)
    n_done = 0
    for f_deg in flex:
        ctx.check()
        model.reset()
        hold = math.radians(float(f_deg))
        R, _, _, _ = model.body_states()
        tib_axes = R[1] @ np.asarray(frames.T_tibia_anat)[:3, :3]  # columns: anterior, M-L, superior
        comp = BodyLoad("tibia", force_n=compression_n * tib_axes[:, 2])
        base = model.settle(hold_flexion_rad=hold, body_loads=[comp], **kw)
        _settle_ok(base, f"laxity at {f_deg:g} deg, unloaded")
        tf0 = model.tibiofemoral()
        state0 = model.state_vector().copy()
        n_done += 1
        ctx.progress(n_done / n_total)
        tag = f"{f_deg:g}deg"
        for kind, values, unit in (("ap", ap, "m"), ("ie", ie, "rad")):
            if values.size == 0:
                continue
            res = np.empty(values.size)
            for i, v in enumerate(values):
                ctx.check()
                _restore(model, state0)
                R, _, _, _ = model.body_states()
                tib = R[1] @ np.asarray(frames.T_tibia_anat)[:3, :3]
                if kind == "ap":
                    load = BodyLoad("tibia", force_n=float(v) * tib[:, 0] + compression_n * tib[:, 2])
                else:
                    sign = 1.0 if model.side == "right" else -1.0  # internal rotation about superior
                    load = BodyLoad("tibia", force_n=compression_n * tib[:, 2],
                                    moment_nm=sign * float(v) * tib[:, 2])
                r = model.settle(hold_flexion_rad=hold, body_loads=[load], **kw)
                _settle_ok(r, f"laxity at {f_deg:g} deg, {kind} load {v:g}")
                tf = model.tibiofemoral()
                if kind == "ap":
                    res[i] = float(tf.anterior_m[0] - tf0.anterior_m[0])
                else:
                    res[i] = float(tf.internal_rad[0] - tf0.internal_rad[0])
                n_done += 1
                ctx.progress(n_done / n_total)
            out[f"{kind}_{tag}_{unit}"] = _finite(f"{kind}_{tag}", res)
    return out


def _restore(model, state: np.ndarray) -> None:
    """Put a model back into a state captured with ``state_vector`` (velocities zeroed)."""
    n = model.node_x.shape[0]
    i = 0
    for attr, size in (("q", 7), ("qd", 7), ("patella_com_m", 3), ("patella_quat", 4), ("patella_v", 3),
                       ("patella_w", 3)):
        getattr(model, attr)[:] = state[i:i + size]
        i += size
    model.act[:] = state[i:i + 14].reshape(7, 2)
    i += 14
    model.node_x[:] = state[i:i + 3 * n].reshape(n, 3)
    i += 3 * n
    model.node_v[:] = 0.0
    model.qd[:] = 0.0
    model.patella_v[:] = 0.0
    model.patella_w[:] = 0.0


PF_OUTPUTS = ("pf_flexion_rad", "pf_tilt_lateral_rad", "pf_spin_lateral_rad", "pf_shift_lateral_m",
              "tf_flexion_rad")


@_register("pf_squat", needs_model=True,
           keys=("flexion_deg", "quadriceps_n", "compression_n", "settle", "model_options"))
def _pf_squat(ctx: _Context, proto: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Quasi-static squat (ch. 5): ``{type: pf_squat, flexion_deg: [0, 10, ..., 120],
    quadriceps_n: 2000, compression_n: 720}``.

    At each flexion angle (in order, each settle starting from the previous
    one) the knee is settled with flexion held, the quadriceps channel loaded
    and a tibiofemoral compression on the tibia along its long axis. Outputs
    over flexion: ``pf_flexion_rad``, ``pf_tilt_lateral_rad``,
    ``pf_spin_lateral_rad``, ``pf_shift_lateral_m``, ``tf_flexion_rad``.
    """
    _check_keys(proto, "pf_squat")
    flex = _positive_list(proto, "flexion_deg", list(range(0, 121, 10)))
    quad = _number(proto.get("quadriceps_n", 2000.0), "protocol.quadriceps_n")
    comp = _number(proto.get("compression_n", 720.0), "protocol.compression_n")
    kw = _settle_kwargs(proto)
    from .model import BodyLoad

    model = ctx.model(proto.get("model_options"))
    cols = {k: np.empty(flex.size) for k in PF_OUTPUTS}
    for i, f_deg in enumerate(flex):
        ctx.check()
        R, _, _, _ = model.body_states()
        tib = R[1] @ np.asarray(model.frames.T_tibia_anat)[:3, :3]
        r = model.settle(hold_flexion_rad=math.radians(float(f_deg)), modes={"quadriceps": "load"},
                         loads={"quadriceps": quad}, body_loads=[BodyLoad("tibia", force_n=comp * tib[:, 2])], **kw)
        _settle_ok(r, f"pf_squat at {f_deg:g} deg")
        o = model.outputs()
        pf, tf = o["patellofemoral"], o["tibiofemoral"]
        cols["pf_flexion_rad"][i] = pf.flexion_rad[0]
        cols["pf_tilt_lateral_rad"][i] = pf.tilt_lateral_rad[0]
        cols["pf_spin_lateral_rad"][i] = pf.spin_lateral_rad[0]
        cols["pf_shift_lateral_m"][i] = pf.shift_lateral_m[0]
        cols["tf_flexion_rad"][i] = tf.flexion_rad[0]
        ctx.progress((i + 1) / flex.size)
    return {k: _finite(k, v) for k, v in cols.items()}


# ---------------------------------------------------------------- runner

class TrialRunner:
    """Runs trials; caches base specimens and contact models per (specimen, rig, options).

    Parameters
    ----------
    max_cached_models : int
        Contact models kept (least recently used dropped first).
    """

    def __init__(self, *, max_cached_models: int = 4):
        self._cache: OrderedDict[tuple, tuple] = OrderedDict()
        self._max = int(max_cached_models)
        self.n_builds = 0

    def _base(self, request: TrialRequest, options: Mapping[str, Any]):
        from . import rig as rg
        from .model import ModelOptions
        from .specimen import SpecimenError, bundled_specimen_path, load_specimen

        key = (request.specimen, request.rig_config, tuple(sorted((k, repr(v)) for k, v in options.items())))
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        path = Path(request.specimen)
        try:
            if not path.exists():
                path = bundled_specimen_path(request.specimen)
            spec = load_specimen(path)
        except (FileNotFoundError, SpecimenError) as exc:
            raise _bad(f"specimen_path: {exc}") from exc
        try:
            rig_cfg = rg.load_rig_config(request.rig_config or None)
        except (FileNotFoundError, ValueError) as exc:
            raise _bad(f"rig_config_path: {exc}") from exc
        try:
            opts = ModelOptions(**options)
        except (TypeError, ValueError) as exc:
            raise _bad(f"protocol.model_options: {exc}") from exc
        from .model import KneeModel
        model = KneeModel(spec, rig_cfg, opts)
        self.n_builds += 1
        entry = (spec, rig_cfg, opts, model)
        self._cache[key] = entry
        while len(self._cache) > self._max:
            self._cache.popitem(last=False)
        return entry

    def _model(self, request: TrialRequest, options: Mapping[str, Any]):
        from .model import KneeModel

        spec, rig_cfg, opts, base = self._base(request, options)
        if not request.overrides.get("ligaments"):
            base.reset()
            return base
        spec2 = apply_overrides(spec, request.overrides)
        return KneeModel(spec2, rig_cfg, opts, contact_model=base.contact)

    def run(self, request: TrialRequest, *, should_stop: Callable[[], bool] | None = None,
            progress: Callable[[float, float], None] | None = None) -> TrialOutcome:
        """Run one trial; never raises for a failed trial (see ``TrialOutcome.status``)."""
        start = time.monotonic()
        kind = request.protocol.get("type")
        revision = model_revision(kind) if kind in PROTOCOLS else ""

        def fail(status: str, message: str) -> TrialOutcome:
            return TrialOutcome(status, message, (), (), np.zeros(0), revision, time.monotonic() - start)

        if kind not in PROTOCOLS:
            return fail("bad_input", f"protocol.type: must be one of {sorted(PROTOCOLS)}, got {kind!r}")
        ctx = _Context(self, request, should_stop, progress, start)
        try:
            ctx.check()
            outputs = PROTOCOLS[kind].fn(ctx, request.protocol)
        except TrialError as exc:
            return fail(exc.status, str(exc))
        except (FloatingPointError, ZeroDivisionError, np.linalg.LinAlgError, OverflowError) as exc:
            return fail("diverged", f"{type(exc).__name__}: {exc}")
        except Exception as exc:  # noqa: BLE001 - a bad trial must not take the worker down
            return fail("diverged", f"unexpected {type(exc).__name__}: {exc}")
        names = request.outputs or tuple(outputs)
        missing = [n for n in names if n not in outputs]
        if missing:
            return fail("bad_input", f"outputs: unknown output(s) {missing} of protocol {kind!r}; "
                                     f"available: {sorted(outputs)}")
        arrays = [np.ascontiguousarray(outputs[n], dtype=np.float64).ravel() for n in names]
        for n, a in zip(names, arrays):
            if not np.all(np.isfinite(a)):
                return fail("diverged", f"output {n}: non-finite values")
        values = np.concatenate(arrays) if arrays else np.zeros(0)
        return TrialOutcome("ok", "", tuple(names), tuple(int(a.size) for a in arrays), values, revision,
                            time.monotonic() - start)
