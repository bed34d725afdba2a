"""Studies as files: cases (load cases, designs), random inputs mapped to trial overrides, analyses.

Form (YAML)::

    name: ch4_natural_laxity
    description: ...
    trial:                         # defaults of every case (a knee_msgs/RunTrial goal)
      specimen: natural
      rig_config: ""
      protocol: {type: laxity, ...}
      outputs: [ap_0deg_m]         # empty / absent = every output of the protocol
      timeout_s: 600
    cases:                         # optional; each entry overrides fields of ``trial``
      - {name: ap_0deg, protocol: {...}, outputs: [...]}
    inputs:                        # distributions (see distributions.parse_inputs) plus a target
      - {name: amACL_strain, distribution: normal, mean: 0.0, sd: 0.02,
         target: ligaments.amACL.reference_strain_delta}
    factors:                       # design-of-experiments factors instead of inputs
      - {name: pt_length_m, target: ..., levels: [-0.01, 0.0, 0.01]}
    analyses:
      - {name: mc, method: mc, n_trials: 200, seed: 4}
      - {name: amv, method: amv, levels: [0.05, 0.95]}
      - {name: doe, method: full_factorial}
    report: {compare: [domed, anatomic], points_deg: [0, 10, ...]}

A target is a dotted path into the trial's overrides (``knee_solver.core.trials``,
vocabulary of ``knee_solver.core.protocols.apply_overrides``):
``ligaments.<ligament or bundle>.<parameter>[.<axis>]``,
``components.<component>.<parameter>.<axis>``, ``loads.quadriceps_share.VMO``
(``pf_squat``) or ``inputs.<name>`` (the analytic protocol; the default target
when absent). The sampled value of the
input is placed there, so the trial's overrides are a function of its inputs.

Every case runs every analysis. Sampled analyses use the analysis seed for
every case, so two designs (cases) see the same standard-normal draws
(common random numbers). The revision of each case's trials is the solver's
code revision plus a hash of the case (specimen, rig, protocol, outputs,
targets), so one result store serves every case and analysis.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import os
import threading
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from .distributions import InputSet, parse_inputs
from .study import Dispatcher, ResultStore, parse_study, run_study, run_trials

__all__ = ["StudyCase", "StudyFile", "TrialFailed", "TrialModel", "load_study_file", "parse_study_file",
           "run_study_file", "CaseResult"]

_TOP = {"name", "description", "trial", "cases", "inputs", "factors", "analyses", "report"}
_TRIAL = {"specimen", "rig_config", "protocol", "outputs", "timeout_s", "seed"}
_ANALYSIS_METHODS = ("mc", "lhs", "amv", "full_factorial")


class TrialFailed(RuntimeError):
    """A trial came back with a non-OK status (the study runner retries once, then records it)."""

    def __init__(self, status: str, message: str):
        super().__init__(f"{status}: {message}")
        self.status = status
        self.message = message

    def __reduce__(self):  # picklable across a process pool (a failed trial comes back as this)
        return (TrialFailed, (self.status, self.message))


@dataclass(frozen=True)
class StudyCase:
    """One case: the RunTrial goal template shared by its trials."""

    name: str
    specimen: str
    protocol: Mapping[str, Any]
    outputs: tuple[str, ...] = ()
    rig_config: str = ""
    timeout_s: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class StudyFile:
    """A parsed study file (see the module docstring)."""

    name: str
    description: str
    cases: tuple[StudyCase, ...]
    names: tuple[str, ...]
    targets: tuple[str, ...]
    inputs: InputSet | None
    factor_levels: tuple[tuple[float, ...], ...] | None
    analyses: tuple[Mapping[str, Any], ...]
    report: Mapping[str, Any] = field(default_factory=dict)
    source: str = "study"
    input_specs: tuple[Mapping[str, Any], ...] = ()


def _set_path(tree: dict, path: str, value: float) -> None:
    parts = path.split(".")
    node = tree
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value


@functools.lru_cache(maxsize=1)
def _runner():
    """One TrialRunner per process (its model cache lives as long as the process)."""
    from knee_solver.core.trials import TrialRunner
    return TrialRunner()


@dataclass(frozen=True)
class TrialModel:
    """The batch model of one case: inputs (1, n_inputs) -> concatenated outputs (1, n_points).

    Picklable (for process pools). ``goal_fields`` gives the RunTrial goal of
    a trial, ``outputs_from`` turns a result back into the output row, so a
    ROS dispatcher and a local pool run exactly the same request.
    """

    case: StudyCase
    names: tuple[str, ...]
    targets: tuple[str, ...]
    revision: str

    def overrides(self, x_row: np.ndarray) -> dict:
        tree: dict = {}
        for target, value in zip(self.targets, x_row):
            _set_path(tree, target, float(value))
        return tree

    def goal_fields(self, x: np.ndarray) -> dict[str, Any]:
        """RunTrial goal fields of one trial; ``x`` (1, n_inputs) or (n_inputs,) float64."""
        from .study import trial_key

        row = np.asarray(x, dtype=np.float64).reshape(-1)
        return {
            "trial_id": trial_key(row, self.names, self.revision),
            "specimen_path": self.case.specimen,
            "rig_config_path": self.case.rig_config,
            "protocol": json.dumps(dict(self.case.protocol), sort_keys=True),
            "overrides_yaml": json.dumps(self.overrides(row)),  # JSON is YAML; repr floats round-trip exactly
            "outputs": list(self.case.outputs),
            "seed": int(self.case.seed),
            "timeout_s": float(self.case.timeout_s),
        }

    def outputs_from(self, status: str, message: str, names: Sequence[str], lengths: Sequence[int],
                     values: Sequence[float], model_revision: str) -> np.ndarray:
        """Output row (1, n_points) of a trial result; raises ``TrialFailed`` for a failed one."""
        if status != "ok":
            raise TrialFailed(status, message)
        expected = self.revision.split("|", 1)[0]
        if model_revision != expected:
            raise TrialFailed("bad_input", f"worker model revision {model_revision!r} differs from the "
                                           f"study's {expected!r}")
        return np.asarray(values, dtype=np.float64)[None, :]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Run the trial in this process (the local pool and the single-worker reference)."""
        from knee_solver.core.trials import TrialError, parse_request

        f = self.goal_fields(x)
        try:
            req = parse_request(specimen=f["specimen_path"], protocol=f["protocol"], overrides=f["overrides_yaml"],
                                outputs=f["outputs"], rig_config=f["rig_config_path"], seed=f["seed"],
                                timeout_s=f["timeout_s"], trial_id=f["trial_id"])
        except TrialError as exc:
            raise TrialFailed(exc.status, str(exc)) from exc
        o = _runner().run(req)
        return self.outputs_from(o.status, o.message, o.output_names, o.output_lengths, o.output_values,
                                 o.model_revision)


def _case_hash(case: StudyCase, targets: tuple[str, ...]) -> str:
    blob = json.dumps({"specimen": case.specimen, "rig": case.rig_config, "protocol": case.protocol,
                       "outputs": list(case.outputs), "targets": list(targets), "seed": case.seed},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def case_model(study: StudyFile, case: StudyCase) -> TrialModel:
    from knee_solver.core.trials import model_revision

    kind = case.protocol.get("type")
    try:
        rev = model_revision(kind)
    except ValueError as exc:
        raise ValueError(f"{study.source}: case {case.name!r}: {exc}") from exc
    return TrialModel(case=case, names=study.names, targets=study.targets,
                      revision=f"{rev}|case-{_case_hash(case, study.targets)}")


def parse_study_file(data: Mapping, *, source: str = "study") -> StudyFile:
    """Validate a study-file mapping; errors name the field."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: must be a mapping")
    unknown = set(data) - _TOP
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {sorted(unknown)}; expected {sorted(_TOP)}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise ValueError(f"{source}: 'name' must be a non-empty string")
    trial = data.get("trial")
    if not isinstance(trial, Mapping):
        raise ValueError(f"{source}: 'trial' must be a mapping")

    def make_case(raw: Mapping, where: str, case_name: str) -> StudyCase:
        bad = set(raw) - _TRIAL - {"name"}
        if bad:
            raise ValueError(f"{where}: unknown key(s) {sorted(bad)}; expected {sorted(_TRIAL)}")
        merged = {**dict(trial), **{k: v for k, v in raw.items() if k != "name"}}
        proto = merged.get("protocol")
        if not isinstance(proto, Mapping) or "type" not in proto:
            raise ValueError(f"{where}: 'protocol' must be a mapping with a 'type'")
        outs = merged.get("outputs") or []
        if not isinstance(outs, Sequence) or isinstance(outs, str) or not all(isinstance(o, str) for o in outs):
            raise ValueError(f"{where}: 'outputs' must be a list of names")
        timeout = merged.get("timeout_s", 0.0)
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or timeout < 0:
            raise ValueError(f"{where}: 'timeout_s' must be a number >= 0")
        return StudyCase(name=case_name, specimen=str(merged.get("specimen", "")), protocol=dict(proto),
                         outputs=tuple(outs), rig_config=str(merged.get("rig_config", "") or ""),
                         timeout_s=float(timeout), seed=int(merged.get("seed", 0)))

    bad = set(trial) - _TRIAL
    if bad:
        raise ValueError(f"{source}: trial: unknown key(s) {sorted(bad)}; expected {sorted(_TRIAL)}")
    raw_cases = data.get("cases")
    if raw_cases is None:
        cases = (make_case({}, f"{source}: trial", "main"),)
    else:
        if not isinstance(raw_cases, Sequence) or not raw_cases:
            raise ValueError(f"{source}: 'cases' must be a non-empty list")
        cases = []
        for k, rc in enumerate(raw_cases):
            if not isinstance(rc, Mapping) or not isinstance(rc.get("name"), str):
                raise ValueError(f"{source}: cases[{k}]: must be a mapping with a 'name'")
            cases.append(make_case(rc, f"{source}: cases[{k}] ('{rc['name']}')", rc["name"]))
        if len({c.name for c in cases}) != len(cases):
            raise ValueError(f"{source}: case names must be unique")
        cases = tuple(cases)

    has_inputs, has_factors = "inputs" in data, "factors" in data
    if has_inputs == has_factors:
        raise ValueError(f"{source}: give exactly one of 'inputs' (random) or 'factors' (design of experiments)")
    entries = data["inputs"] if has_inputs else data["factors"]
    key = "inputs" if has_inputs else "factors"
    if not isinstance(entries, Sequence) or not entries:
        raise ValueError(f"{source}: '{key}' must be a non-empty list")
    targets, clean, levels = [], [], []
    for k, e in enumerate(entries):
        if not isinstance(e, Mapping) or not isinstance(e.get("name"), str):
            raise ValueError(f"{source}: {key}[{k}]: must be a mapping with a 'name'")
        t = e.get("target", f"inputs.{e['name']}")
        if not isinstance(t, str) or not t.startswith(("ligaments.", "inputs.", "components.", "loads.")) \
                or len(t.split(".")) < 2:
            raise ValueError(f"{source}: {key}[{k}] ('{e['name']}'): 'target' must be a dotted override path "
                             f"like ligaments.LCL.stiffness_scale or inputs.x, got {t!r}")
        targets.append(t)
        if has_inputs:
            clean.append({kk: v for kk, v in e.items() if kk != "target"})
        else:
            lv = e.get("levels")
            if set(e) - {"name", "target", "levels"} or not isinstance(lv, Sequence) or not lv:
                raise ValueError(f"{source}: factors[{k}] ('{e['name']}'): needs 'levels' (a list of numbers) "
                                 "and only name, target, levels")
            levels.append(tuple(float(v) for v in lv))
    names = tuple(e["name"] for e in entries)
    if len(set(names)) != len(names):
        raise ValueError(f"{source}: duplicate {key} names")
    inputs = parse_inputs(clean, source=f"{source}: inputs") if has_inputs else None

    analyses = data.get("analyses")
    if not isinstance(analyses, Sequence) or not analyses:
        raise ValueError(f"{source}: 'analyses' must be a non-empty list")
    parsed = []
    for k, a in enumerate(analyses):
        where = f"{source}: analyses[{k}]"
        if not isinstance(a, Mapping) or not isinstance(a.get("name"), str):
            raise ValueError(f"{where}: must be a mapping with a 'name'")
        m = a.get("method")
        if m not in _ANALYSIS_METHODS:
            raise ValueError(f"{where}: 'method' must be one of {_ANALYSIS_METHODS}, got {m!r}")
        if m == "full_factorial":
            if has_inputs:
                raise ValueError(f"{where}: full_factorial needs 'factors', not 'inputs'")
            if set(a) - {"name", "method"}:
                raise ValueError(f"{where}: unknown key(s) {sorted(set(a) - {'name', 'method'})}")
        else:
            if not has_inputs:
                raise ValueError(f"{where}: method {m!r} needs random 'inputs'")
            spec = {kk: v for kk, v in a.items() if kk != "name"}
            parse_study({**spec, "inputs": clean}, source=where)  # validate now
        parsed.append(dict(a))
    if len({a["name"] for a in parsed}) != len(parsed):
        raise ValueError(f"{source}: analysis names must be unique")
    report = data.get("report") or {}
    if not isinstance(report, Mapping):
        raise ValueError(f"{source}: 'report' must be a mapping")
    return StudyFile(name=name, description=str(data.get("description", "")), cases=cases, names=names,
                     targets=tuple(targets), inputs=inputs,
                     factor_levels=tuple(levels) if has_factors else None, analyses=tuple(parsed),
                     report=dict(report), source=source, input_specs=tuple(clean))


def load_study_file(path: str | os.PathLike) -> StudyFile:
    """Read and validate a study file (a path, or a bundled study name like ``ch4_natural_laxity``)."""
    p = Path(path)
    if not p.exists():
        bundled = Path(__file__).resolve().parent.parent / "studies" / f"{path}.yaml"
        if bundled.is_file():
            p = bundled
        else:
            raise FileNotFoundError(f"study file {str(path)!r} not found (nor a bundled study of that name)")
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML: {exc}") from exc
    return parse_study_file(data, source=str(p))


def estimate_trials(study: StudyFile, n_points: int = 1) -> int:
    """Trials the study will run (AMV counted with ``n_points`` output points per case)."""
    n = len(study.names)
    per_case = 0
    for a in study.analyses:
        m = a["method"]
        if m in ("mc", "lhs"):
            per_case += int(a["n_trials"])
        elif m == "amv":
            per_case += n + 1 + n_points * len(a.get("levels", (0.05, 0.95)))
        else:
            per_case += int(np.prod([len(lv) for lv in study.factor_levels]))
    return per_case * len(study.cases)


@dataclass(frozen=True)
class CaseResult:
    """One (case, analysis): inputs, outputs, and the method's result."""

    case: str
    analysis: str
    method: str
    x: np.ndarray
    y: np.ndarray
    ok: np.ndarray
    failures: tuple
    n_dispatched: int
    revision: str
    u: np.ndarray | None = None
    amv: Any = None
    output_names: tuple[str, ...] = ()
    output_lengths: tuple[int, ...] = ()


def factorial_design(levels: Sequence[Sequence[float]]) -> np.ndarray:
    """Full factorial design, (prod(len(levels)), n_factors) float64, last factor varying fastest."""
    return np.ascontiguousarray(np.array(list(itertools.product(*levels)), dtype=np.float64))


def run_study_file(study: StudyFile, out_dir: str | os.PathLike, *, dispatcher: Dispatcher | None = None,
                   max_in_flight: int | None = None, retries: int = 1,
                   progress: Callable[[int, int, int], None] | None = None,
                   should_stop: Callable[[], bool] | None = None) -> list[CaseResult]:
    """Run every analysis of every case, storing each trial as it finishes in ``out_dir/trials.jsonl``.

    Rerunning with the same ``out_dir`` resumes: only missing trials are dispatched.

    Parameters
    ----------
    progress : callable, optional
        ``progress(n_done, n_total_estimate, n_failed)`` after each trial.
    should_stop : callable, optional
        See ``study.run_trials``; raises ``StudyInterrupted``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    store_path = out / "trials.jsonl"
    ResultStore(store_path)  # opening it drops a torn last line before any case reads the store
    total = [estimate_trials(study)]
    done_before = [0]
    failed = [0]

    lock = threading.Lock()  # the counters are shared by the cases' threads

    def make_progress():
        last = [0, -1]  # done and total of the current run_trials batch (AMV runs several)

        def cb(done: int, n: int) -> None:
            with lock:
                if last[0] == last[1] or n != last[1]:  # previous batch complete: a new one starts
                    last[0] = 0
                last[1] = n
                delta = done - last[0]
                last[0] = done
                done_before[0] += delta
                if progress is not None:
                    progress(done_before[0], max(total[0], done_before[0]), failed[0])
        return cb

    def run_case(case: StudyCase) -> list[CaseResult]:
        model = case_model(study, case)
        out_case = []
        for a in study.analyses:
            cb = make_progress()
            if a["method"] == "full_factorial":
                x = factorial_design(study.factor_levels)
                batch = run_trials(model, x, names=study.names, revision=model.revision, store=ResultStore(store_path),
                                   dispatcher=dispatcher, max_in_flight=max_in_flight, retries=retries,
                                   progress=cb, should_stop=should_stop)
                r = CaseResult(case.name, a["name"], a["method"], x, batch.y, batch.ok, batch.failures,
                               batch.n_dispatched, model.revision)
            else:
                spec = {k: v for k, v in a.items() if k != "name"}
                spec["inputs"] = [dict(e) for e in study.input_specs]
                res = run_study(parse_study(spec, source=f"{study.source}: {a['name']}"), model,
                                revision=model.revision, store_path=store_path, dispatcher=dispatcher,
                                max_in_flight=max_in_flight, retries=retries, progress=cb,
                                should_stop=should_stop)
                r = CaseResult(case.name, a["name"], a["method"], res.x, res.y, res.ok, res.failures,
                               res.n_dispatched, model.revision, u=res.u, amv=res.amv)
            with lock:
                failed[0] += len(r.failures)
            out_case.append(r)
        return out_case

    # With a dispatcher the cases run side by side, so the workers stay busy across the batch
    # boundaries of each case (AMV: its gradient batch, then its most-probable-point batch); each
    # case keeps its own analyses in order. Results are keyed by inputs, so the order trials
    # finish in does not change them.
    if dispatcher is not None and len(study.cases) > 1:
        with ThreadPoolExecutor(max_workers=len(study.cases), thread_name_prefix="study-case") as pool:
            per_case = [f.result() for f in [pool.submit(run_case, c) for c in study.cases]]
    else:
        per_case = [run_case(c) for c in study.cases]
    results: list[CaseResult] = [r for rs in per_case for r in rs]
    return results
