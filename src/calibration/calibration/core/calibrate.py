"""Dual-phase (multi-phase) calibration driver on plain callables.

A calibration is a set of named variables, each with an initial value, bounds
and the phases that optimise it, and an ordered list of phases, each with its
annealing settings. Phase k minimises its cost over its own variables; every
other variable is held at its current value, which is the optimum of the
latest phase that optimised it (or its initial value). So phase II starts
from phase I's optimum, as in the seed's calibration: phase I with fast
spring ligaments over 16 variables, phase II re-optimising only strains with
fibre-reinforced ligaments.

The cost of a phase is a callable taking a ``dict`` of *all* variable values
(name -> float, in the variables' own units) and returning a float. Each
phase draws its random numbers from ``SeedSequence(seed).spawn(n_phases)[k]``,
so the whole calibration is a function of config and seed.

Config form (a dict, or a YAML/JSON file of the same shape)::

    seed: 7
    variables:
      - {name: alc_strain, initial: 0.02, lower: -0.02, upper: 0.06, phases: [I, II]}
      - {name: alc_stiffness_n_per_strain, initial: 3000, lower: 1200, upper: 4800, phases: [I]}
    phases:
      - {name: I, T0: 1.0, rt: 0.85, ns: 20, nt: 5, neps: 4, eps: 1.0e-6, max_evals: 20000}
      - {name: II, T0: 0.1, max_evals: 5000}

Unknown keys are errors.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .annealing import AnnealResult, AnnealState, anneal

__all__ = [
    "CalibrationConfig",
    "CalibrationResult",
    "PhaseResult",
    "PhaseCost",
    "PhaseSettings",
    "Variable",
    "calibrate",
    "load_config",
    "parse_config",
]


@dataclass(frozen=True)
class Variable:
    """One calibration variable.

    Attributes
    ----------
    name : str
        Unique name; the key of the cost's input dict. Put the unit in it.
    initial, lower, upper : float
        Start value and bounds, in the variable's unit, lower <= initial <= upper.
    phases : tuple of str
        Names of the phases that optimise it.
    """

    name: str
    initial: float
    lower: float
    upper: float
    phases: tuple[str, ...]


@dataclass(frozen=True)
class PhaseSettings:
    """Annealing settings of one phase (see ``annealing.anneal``)."""

    name: str
    T0: float
    rt: float = 0.85
    ns: int = 20
    nt: int = 5
    neps: int = 4
    eps: float = 1e-6
    max_evals: int = 100_000
    max_temperatures: int | None = None


@dataclass(frozen=True)
class CalibrationConfig:
    """Resolved calibration config.

    Attributes
    ----------
    variables : tuple of Variable
    phases : tuple of PhaseSettings
        In execution order.
    seed : int
    """

    variables: tuple[Variable, ...]
    phases: tuple[PhaseSettings, ...]
    seed: int

    def to_dict(self) -> dict:
        """Plain-dict form with every default filled in (the form written to reports)."""
        return {
            "seed": self.seed,
            "variables": [dict(asdict(v), phases=list(v.phases)) for v in self.variables],
            "phases": [asdict(p) for p in self.phases],
        }


@dataclass(frozen=True)
class PhaseResult:
    """Outcome of one phase.

    Attributes
    ----------
    name : str
    variables : tuple of str
        Names optimised in this phase, in the order of ``result.x``.
    start : dict of str to float
        All variable values at the start of the phase.
    values : dict of str to float
        All variable values at the end of the phase.
    result : AnnealResult
    seed : dict
        ``{"entropy": seed, "spawn_key": [k]}`` of the phase's SeedSequence.
    wall_time_s : float, s
        Wall time of this call's part of the phase (a resumed phase counts only
        what ran after the resume); not part of the result's equality.
    """

    name: str
    variables: tuple[str, ...]
    start: dict
    values: dict
    result: AnnealResult
    seed: dict
    wall_time_s: float = field(default=math.nan, compare=False)


@dataclass(frozen=True)
class CalibrationResult:
    """Result of ``calibrate``, shaped like scipy's OptimizeResult.

    Attributes
    ----------
    x : dict of str to float
        Final value of every variable.
    fun : float
        Cost of the last phase at ``x``.
    nfev, nit : int
        Summed over phases.
    status : int
        0 when every phase converged, else the first non-zero phase status.
    message : str
    success : bool
    seed : int
    revision : str
    phases : tuple of PhaseResult
    config : dict
        Resolved config (``CalibrationConfig.to_dict``).
    """

    x: dict
    fun: float
    nfev: int
    nit: int
    status: int
    message: str
    success: bool
    seed: int
    revision: str
    phases: tuple = field(repr=False)
    config: dict = field(repr=False)

    def report(self) -> dict:
        """JSON-ready report: resolved config, seed, revision and every phase with its history."""
        return {
            "revision": self.revision,
            "seed": self.seed,
            "config": self.config,
            "x": self.x,
            "fun": self.fun,
            "nfev": self.nfev,
            "nit": self.nit,
            "status": self.status,
            "message": self.message,
            "success": self.success,
            "phases": [
                {
                    "name": p.name,
                    "variables": list(p.variables),
                    "seed": p.seed,
                    "start": p.start,
                    "values": p.values,
                    "fun": p.result.fun,
                    "nfev": p.result.nfev,
                    "nfev_total": p.result.nfev_total,
                    "nit": p.result.nit,
                    "wall_time_s": p.wall_time_s,
                    "status": p.result.status,
                    "message": p.result.message,
                    "success": p.result.success,
                    "history": list(p.result.history),
                }
                for p in self.phases
            ],
        }


# ----------------------------------------------------------------------------
# config parsing
# ----------------------------------------------------------------------------

_VARIABLE_KEYS = {"name", "initial", "lower", "upper", "phases"}
_PHASE_KEYS = {f for f in PhaseSettings.__dataclass_fields__}
_TOP_KEYS = {"seed", "variables", "phases"}


def _number(where: str, key: str, entry: Mapping, *, integer: bool = False, optional: bool = False) -> Any:
    if key not in entry:
        if optional:
            return None
        raise ValueError(f"{where}: missing field '{key}'")
    value = entry[key]
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where}: field '{key}' must be a number, got {value!r}")
    if integer:
        if int(value) != value:
            raise ValueError(f"{where}: field '{key}' must be an integer, got {value!r}")
        return int(value)
    if not math.isfinite(value):
        raise ValueError(f"{where}: field '{key}' must be finite, got {value!r}")
    return float(value)


def parse_config(data: Mapping, *, source: str = "config") -> CalibrationConfig:
    """Validate a config dict and fill in defaults.

    Parameters
    ----------
    data : mapping
        See the module docstring for the form.
    source : str
        Name used in error messages (e.g. the file path).

    Returns
    -------
    CalibrationConfig

    Raises
    ------
    ValueError
        Naming the offending field, e.g. ``variables[2] ('lcl_strain'):
        initial 0.2 outside [lower, upper] = [0.0, 0.1]``.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: top level must be a mapping, got {type(data).__name__}")
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {sorted(unknown)}; expected {sorted(_TOP_KEYS)}")
    seed = _number(source, "seed", data, integer=True)
    if seed < 0:
        raise ValueError(f"{source}: seed must be >= 0, got {seed}")

    raw_phases = data.get("phases")
    if not isinstance(raw_phases, Sequence) or isinstance(raw_phases, str) or not raw_phases:
        raise ValueError(f"{source}: 'phases' must be a non-empty list")
    phases = []
    for k, entry in enumerate(raw_phases):
        where = f"{source}: phases[{k}]"
        if not isinstance(entry, Mapping):
            raise ValueError(f"{where}: must be a mapping")
        unknown = set(entry) - _PHASE_KEYS
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; expected {sorted(_PHASE_KEYS)}")
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}: 'name' must be a non-empty string")
        where = f"{source}: phases[{k}] ('{name}')"
        kwargs: dict[str, Any] = {"name": name, "T0": _number(where, "T0", entry)}
        for key in ("rt", "eps"):
            if key in entry:
                kwargs[key] = _number(where, key, entry)
        for key in ("ns", "nt", "neps", "max_evals"):
            if key in entry:
                kwargs[key] = _number(where, key, entry, integer=True)
        if "max_temperatures" in entry:
            kwargs["max_temperatures"] = _number(where, "max_temperatures", entry, integer=True, optional=True)
        phase = PhaseSettings(**kwargs)
        if phase.T0 <= 0:
            raise ValueError(f"{where}: T0 must be > 0, got {phase.T0}")
        if not 0 < phase.rt < 1:
            raise ValueError(f"{where}: rt must lie in (0, 1), got {phase.rt}")
        for key in ("ns", "nt", "neps", "max_evals"):
            if getattr(phase, key) < 1:
                raise ValueError(f"{where}: {key} must be >= 1, got {getattr(phase, key)}")
        if phase.eps < 0:
            raise ValueError(f"{where}: eps must be >= 0, got {phase.eps}")
        phases.append(phase)
    phase_names = [p.name for p in phases]
    if len(set(phase_names)) != len(phase_names):
        raise ValueError(f"{source}: phase names must be unique, got {phase_names}")

    raw_vars = data.get("variables")
    if not isinstance(raw_vars, Sequence) or isinstance(raw_vars, str) or not raw_vars:
        raise ValueError(f"{source}: 'variables' must be a non-empty list")
    variables = []
    for i, entry in enumerate(raw_vars):
        where = f"{source}: variables[{i}]"
        if not isinstance(entry, Mapping):
            raise ValueError(f"{where}: must be a mapping")
        unknown = set(entry) - _VARIABLE_KEYS
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; expected {sorted(_VARIABLE_KEYS)}")
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}: 'name' must be a non-empty string")
        where = f"{source}: variables[{i}] ('{name}')"
        initial = _number(where, "initial", entry)
        lower = _number(where, "lower", entry)
        upper = _number(where, "upper", entry)
        if not lower < upper:
            raise ValueError(f"{where}: lower {lower} must be < upper {upper}")
        if not lower <= initial <= upper:
            raise ValueError(f"{where}: initial {initial} outside [lower, upper] = [{lower}, {upper}]")
        member = entry.get("phases")
        if not isinstance(member, Sequence) or isinstance(member, str):
            raise ValueError(f"{where}: 'phases' must be a list of phase names")
        for p in member:
            if p not in phase_names:
                raise ValueError(f"{where}: unknown phase {p!r}; phases are {phase_names}")
        variables.append(Variable(name, initial, lower, upper, tuple(member)))
    names = [v.name for v in variables]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"{source}: duplicate variable name(s) {dup}")
    for p in phase_names:
        if not any(p in v.phases for v in variables):
            raise ValueError(f"{source}: phase '{p}' optimises no variable")
    return CalibrationConfig(variables=tuple(variables), phases=tuple(phases), seed=seed)


def load_config(path: str | os.PathLike) -> CalibrationConfig:
    """Read a calibration config from a YAML (``.yaml``/``.yml``) or JSON file."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: not valid YAML: {exc}") from exc
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: not valid JSON: {exc}") from exc
    return parse_config(data, source=str(path))


# ----------------------------------------------------------------------------
# driver
# ----------------------------------------------------------------------------


class PhaseCost:
    """Maps a phase's (n,) vector to the full variable dict and calls the cost.

    Picklable when ``cost`` is, so it can run in a process pool.
    """

    def __init__(self, cost: Callable[[dict], float], names: Sequence[str], fixed: Mapping[str, float]):
        self.cost = cost
        self.names = tuple(names)
        self.fixed = dict(fixed)

    def values(self, x: np.ndarray) -> dict:
        """All variable values with the phase's variables taken from x."""
        out = dict(self.fixed)
        out.update({name: float(v) for name, v in zip(self.names, x)})
        return out

    def __call__(self, x: np.ndarray) -> float:
        return float(self.cost(self.values(x)))


class _PhaseProgress:
    """Adapts ``progress(phase_name, state)`` to annealing's ``callback(state)``."""

    def __init__(self, progress: Callable[[str, AnnealState], bool | None], name: str):
        self.progress = progress
        self.name = name

    def __call__(self, state: AnnealState) -> bool | None:
        return self.progress(self.name, state)


def calibrate(
    config: CalibrationConfig | Mapping,
    cost: Callable[[dict], float] | Mapping[str, Callable[[dict], float]],
    *,
    revision: str,
    report_path: str | os.PathLike | None = None,
    checkpoint_dir: str | os.PathLike | None = None,
    progress: Callable[[str, AnnealState], bool | None] | None = None,
    workers: int | None = None,
    executor: Any = None,
) -> CalibrationResult:
    """Run the phases of a calibration in order.

    Parameters
    ----------
    config : CalibrationConfig or mapping
        A mapping is passed through ``parse_config``.
    cost : callable or mapping of str to callable
        ``cost(values: dict[str, float]) -> float``, one for all phases or one
        per phase name (e.g. spring ligaments for I, fibre-reinforced for II).
    revision : str
        Model/code revision written to the report (e.g. a git hash).
    report_path : path, optional
        Where the JSON report is written (atomically) at the end.
    checkpoint_dir : path, optional
        Per-phase annealing checkpoints ``phase_<name>.json``; an interrupted
        calibration rerun with the same arguments resumes and gives the same
        result as an uninterrupted one.
    progress : callable, optional
        ``progress(phase_name, state)`` after every temperature;
        ``state.fun_best`` is the current best cost. Returning True stops the
        phase (status 2) and the calibration.
    workers, executor
        Speculative parallel evaluation, see ``annealing.anneal``.

    Returns
    -------
    CalibrationResult
    """
    if not isinstance(config, CalibrationConfig):
        config = parse_config(config)
    if not isinstance(revision, str) or not revision:
        raise ValueError("revision must be a non-empty string")
    if isinstance(cost, Mapping):
        missing = [p.name for p in config.phases if p.name not in cost]
        if missing:
            raise ValueError(f"cost: no cost callable for phase(s) {missing}")
        costs = dict(cost)
    elif callable(cost):
        costs = {p.name: cost for p in config.phases}
    else:
        raise TypeError("cost must be a callable or a mapping from phase name to callable")

    values = {v.name: v.initial for v in config.variables}
    phase_seeds = np.random.SeedSequence(config.seed).spawn(len(config.phases))
    phase_results: list[PhaseResult] = []
    for k, phase in enumerate(config.phases):
        free = [v for v in config.variables if phase.name in v.phases]
        names = [v.name for v in free]
        fixed = {n: val for n, val in values.items() if n not in names}
        fun = PhaseCost(costs[phase.name], names, fixed)
        x0 = np.array([values[n] for n in names])
        bounds = np.array([[v.lower, v.upper] for v in free])
        callback = None if progress is None else _PhaseProgress(progress, phase.name)
        ckpt = None if checkpoint_dir is None else Path(checkpoint_dir) / f"phase_{phase.name}.json"
        start = dict(values)
        t0 = time.perf_counter()
        result = anneal(
            fun, x0, bounds, T0=phase.T0, rt=phase.rt, ns=phase.ns, nt=phase.nt, neps=phase.neps,
            eps=phase.eps, max_evals=phase.max_evals, max_temperatures=phase.max_temperatures,
            seed=phase_seeds[k], callback=callback, checkpoint_path=ckpt, workers=workers,
            executor=executor,
        )
        values = fun.values(result.x)
        phase_results.append(PhaseResult(
            name=phase.name, variables=tuple(names), start=start, values=dict(values), result=result,
            seed={"entropy": config.seed, "spawn_key": [k]}, wall_time_s=time.perf_counter() - t0,
        ))
        if result.status == 2:
            break

    statuses = [p.result.status for p in phase_results]
    status = next((s for s in statuses if s != 0), 0)
    if status == 0:
        message = "all phases converged"
    else:
        bad = next(p for p in phase_results if p.result.status != 0)
        message = f"phase {bad.name}: {bad.result.message}"
    out = CalibrationResult(
        x=dict(values),
        fun=phase_results[-1].result.fun,
        nfev=sum(p.result.nfev for p in phase_results),
        nit=sum(p.result.nit for p in phase_results),
        status=status,
        message=message,
        success=status == 0 and len(phase_results) == len(config.phases),
        seed=config.seed,
        revision=revision,
        phases=tuple(phase_results),
        config=config.to_dict(),
    )
    if report_path is not None:
        path = Path(report_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(out.report(), indent=2), encoding="utf-8")
        os.replace(tmp, path)
    return out
