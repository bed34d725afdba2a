"""Probabilistic study runner: trials, an on-disk result store, retries and pluggable dispatch.

A study spec names its inputs, a method (``mc``, ``lhs`` or ``amv``) and the
method's settings. The runner turns it into trials, each keyed by a SHA-256
of its input names and values (float64 bytes) and the model revision string,
so a trial's result is reused whenever the same inputs meet the same model.

Results go to an append-only JSONL store as they arrive (one line per
finished trial, flushed at once). A rerun of an interrupted study reads the
store, dispatches only the missing trials and assembles outputs in trial
order, so its result is identical to an uninterrupted single-worker run
(floats round-trip exactly through JSON). A trial that raises is submitted
once more; if it fails again it is recorded as failed (with the error text),
its outputs are NaN and it is reported; failed trials are not rerun unless
``rerun_failed=True``.

Dispatch: any object with ``submit(fn, x) -> concurrent.futures.Future``
(a ``ProcessPoolExecutor``, a ``ThreadPoolExecutor`` or a ROS worker pool).
``fn`` is the batch model called on a (1, n_inputs) array; it must return
(1, n_points) or (1,) outputs.

Spec form (dict or YAML)::

    method: lhs            # mc | lhs | amv
    n_trials: 200          # mc / lhs
    seed: 42               # mc / lhs
    levels: [0.05, 0.95]   # amv
    perturbation_sd: 0.1   # amv
    amv_plus_iterations: 0 # amv
    inputs: [...]          # see distributions.parse_inputs
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np

from .amv import AMVResult, amv
from .distributions import InputSet, parse_inputs
from .sampling import sample

__all__ = [
    "Dispatcher",
    "ResultStore",
    "StudyResult",
    "StudyInterrupted",
    "StudySpec",
    "TrialBatchResult",
    "parse_study",
    "run_study",
    "run_trials",
    "trial_key",
]

Model = Callable[[np.ndarray], np.ndarray]


class Dispatcher(Protocol):
    """Where trials run: ``submit(fn, x)`` returns a Future of ``fn(x)``."""

    def submit(self, fn: Callable, /, *args: Any) -> Future: ...


class StudyInterrupted(Exception):
    """Raised by ``run_trials`` / ``run_study`` when ``should_stop()`` turned true; stored results are kept."""


class _Inline:
    """Serial dispatcher in this process (the single-worker reference)."""

    def submit(self, fn: Callable, /, *args: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - relayed to the caller through the future
            if not isinstance(exc, Exception):
                raise
            fut.set_exception(exc)
        return fut


def trial_key(x: np.ndarray, names: tuple[str, ...], revision: str) -> str:
    """SHA-256 hex key of one trial: model revision, input names and float64 values."""
    h = hashlib.sha256()
    h.update(revision.encode("utf-8"))
    h.update(b"\0")
    h.update("\0".join(names).encode("utf-8"))
    h.update(b"\0")
    h.update(np.ascontiguousarray(x, dtype="<f8").tobytes())
    return h.hexdigest()


class ResultStore:
    """Append-only JSONL store of trial results, keyed by ``trial_key``.

    Each line: ``{"key", "status": "ok" | "failed", "y": [...] | null,
    "error": str | null, "attempts": int}``. The last line of a key wins.
    An unterminated final line (a crash mid-write) is dropped from the file
    on opening; a corrupt complete line is an error naming the file and line.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        # Everything before the last newline is complete lines; after it, a torn write (or nothing).
        tail = lines.pop()
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                raise ValueError(f"{self.path}:{number}: corrupt result record: {exc}") from exc
            self.records[rec["key"]] = rec
        if tail:
            with open(self.path, "r+b") as handle:
                handle.truncate(len(data) - len(tail))  # drop the torn last line

    def get(self, key: str) -> dict | None:
        return self.records.get(key)

    def append(self, record: dict) -> None:
        """Write one record and flush it to disk before returning."""
        line = json.dumps(record, allow_nan=True)
        with open(self.path, "a", encoding="utf-8") as handle:
            handle.write(line + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        self.records[record["key"]] = record


@dataclass(frozen=True)
class TrialBatchResult:
    """Outputs of a batch of trials, in trial order.

    Attributes
    ----------
    y : (n_trials, n_points) float64 ndarray
        NaN rows for failed trials.
    ok : (n_trials,) bool ndarray
    keys : tuple of str
    failures : tuple of dict
        ``{"index", "key", "error", "attempts"}`` per failed trial.
    n_dispatched : int
        Trials run in this call (the rest came from the store).
    """

    y: np.ndarray
    ok: np.ndarray
    keys: tuple
    failures: tuple
    n_dispatched: int


def _as_row(y: Any) -> list[float]:
    arr = np.asarray(y, dtype=np.float64)
    if arr.ndim == 2 and arr.shape[0] == 1:
        arr = arr[0]
    if arr.ndim == 0:
        arr = arr[None]
    if arr.ndim != 1:
        raise ValueError(f"a trial must return (1, n_points), (n_points,) or a scalar, got shape {arr.shape}")
    return [float(v) for v in arr]


def run_trials(
    model: Model,
    x: np.ndarray,
    *,
    names: tuple[str, ...],
    revision: str,
    store: ResultStore | None = None,
    dispatcher: Dispatcher | None = None,
    max_in_flight: int | None = None,
    retries: int = 1,
    rerun_failed: bool = False,
    progress: Callable[[int, int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> TrialBatchResult:
    """Run the trials of ``x`` not already in the store.

    Parameters
    ----------
    model : callable
        Batch model, called as ``model(x_row[None, :])``.
    x : (n_trials, n_inputs) array_like of float
    names : tuple of str
        Input names (part of the trial key).
    revision : str
        Model revision (part of the trial key).
    store : ResultStore, optional
        Default: an in-memory run with no persistence.
    dispatcher : Dispatcher, optional
        Default: inline, serial.
    max_in_flight : int, optional
        Trials submitted at once (default: all missing ones).
    retries : int
        Extra attempts for a failing trial.
    rerun_failed : bool
        Run trials recorded as failed again.
    progress : callable, optional
        ``progress(n_done, n_total)`` after each finished trial (stored ones
        count as done). An exception raised here interrupts the run; results
        stored so far are kept.
    should_stop : callable, optional
        Polled every 0.1 s while trials run; when it returns True the pending
        trials are cancelled and ``StudyInterrupted`` is raised (stored
        results are kept, so a rerun resumes).
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != len(names):
        raise ValueError(f"x must have shape (n_trials, {len(names)}), got {x.shape}")
    if not isinstance(revision, str) or not revision:
        raise ValueError("revision must be a non-empty string")
    dispatcher = _Inline() if dispatcher is None else dispatcher
    n_total = x.shape[0]
    keys = [trial_key(row, names, revision) for row in x]
    records: dict[str, dict] = {}
    todo: list[int] = []
    seen_keys: set[str] = set()
    for i, key in enumerate(keys):
        rec = store.get(key) if store is not None else None
        if rec is not None and (rec["status"] == "ok" or not rerun_failed):
            records[key] = rec
        elif key not in seen_keys:
            todo.append(i)
        seen_keys.add(key)
    done = n_total - sum(1 for k in keys if k not in records)
    if progress is not None and done:
        progress(done, n_total)

    def finish(rec: dict) -> None:
        nonlocal done
        if store is not None:
            store.append(rec)
        records[rec["key"]] = rec
        done += sum(1 for k in keys if k == rec["key"])
        if progress is not None:
            progress(done, n_total)

    limit = len(todo) if max_in_flight is None else max(1, int(max_in_flight))
    pending: dict[Future, tuple[int, int]] = {}
    queue = list(todo)
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                i = queue.pop(0)
                pending[dispatcher.submit(model, x[i:i + 1].copy())] = (i, 1)
            if should_stop is not None and should_stop():
                raise StudyInterrupted(f"stopped with {len(pending)} trial(s) in flight")
            finished, _ = wait(list(pending), return_when=FIRST_COMPLETED,
                               timeout=None if should_stop is None else 0.1)
            # Handle in trial order so the store's line order does not depend on timing.
            for fut in sorted(finished, key=lambda f: pending[f][0]):
                i, attempt = pending.pop(fut)
                try:
                    row = _as_row(fut.result())
                except Exception as exc:  # noqa: BLE001 - a failed trial is data
                    if attempt <= retries:
                        pending[dispatcher.submit(model, x[i:i + 1].copy())] = (i, attempt + 1)
                        continue
                    finish({"key": keys[i], "status": "failed", "y": None,
                            "error": f"{type(exc).__name__}: {exc}", "attempts": attempt})
                    continue
                finish({"key": keys[i], "status": "ok", "y": row, "error": None, "attempts": attempt})
    finally:
        for fut in pending:
            fut.cancel()

    widths = {len(r["y"]) for r in records.values() if r["status"] == "ok"}
    if len(widths) > 1:
        raise ValueError(f"trials returned different numbers of output points: {sorted(widths)}")
    n_points = widths.pop() if widths else 1
    y = np.full((n_total, n_points), np.nan)
    ok = np.zeros(n_total, dtype=bool)
    failures = []
    for i, key in enumerate(keys):
        rec = records[key]
        if rec["status"] == "ok":
            y[i] = rec["y"]
            ok[i] = True
        else:
            failures.append({"index": i, "key": key, "error": rec["error"], "attempts": rec["attempts"]})
    return TrialBatchResult(y=y, ok=ok, keys=tuple(keys), failures=tuple(failures), n_dispatched=len(todo))


# ----------------------------------------------------------------------------
# study specs
# ----------------------------------------------------------------------------

METHODS = ("mc", "lhs", "amv")
_KEYS = {
    "mc": {"method", "inputs", "n_trials", "seed"},
    "lhs": {"method", "inputs", "n_trials", "seed"},
    "amv": {"method", "inputs", "levels", "perturbation_sd", "amv_plus_iterations", "tolerance"},
}


@dataclass(frozen=True)
class StudySpec:
    """Resolved study spec (see the module docstring)."""

    method: str
    inputs: InputSet
    n_trials: int | None = None
    seed: int | None = None
    levels: tuple[float, ...] = (0.05, 0.95)
    perturbation_sd: float = 0.1
    amv_plus_iterations: int = 0
    tolerance: float = 1e-3


def parse_study(data: Mapping, *, source: str = "study") -> StudySpec:
    """Validate a study spec dict; errors name the field."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: must be a mapping")
    method = data.get("method")
    if method not in METHODS:
        raise ValueError(f"{source}: 'method' must be one of {METHODS}, got {method!r}")
    unknown = set(data) - _KEYS[method]
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {sorted(unknown)} for method {method!r}; "
                         f"expected {sorted(_KEYS[method])}")
    if "inputs" not in data:
        raise ValueError(f"{source}: missing field 'inputs'")
    inputs = parse_inputs(data["inputs"], source=f"{source}: inputs")

    def integer(key: str, minimum: int) -> int:
        if key not in data:
            raise ValueError(f"{source}: missing field '{key}' for method {method!r}")
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise ValueError(f"{source}: field '{key}' must be an integer >= {minimum}, got {v!r}")
        return v

    if method in ("mc", "lhs"):
        return StudySpec(method=method, inputs=inputs, n_trials=integer("n_trials", 2), seed=integer("seed", 0))
    kwargs: dict[str, Any] = {}
    if "levels" in data:
        lv = data["levels"]
        if not isinstance(lv, (list, tuple)) or not lv or not all(
                isinstance(p, (int, float)) and not isinstance(p, bool) and 0 < p < 1 for p in lv):
            raise ValueError(f"{source}: field 'levels' must be a list of probabilities in (0, 1), got {lv!r}")
        kwargs["levels"] = tuple(float(p) for p in lv)
    for key in ("perturbation_sd", "tolerance"):
        if key in data:
            v = data[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"{source}: field '{key}' must be a number > 0, got {v!r}")
            kwargs[key] = float(v)
    if "amv_plus_iterations" in data:
        kwargs["amv_plus_iterations"] = integer("amv_plus_iterations", 0)
    return StudySpec(method=method, inputs=inputs, **kwargs)


@dataclass(frozen=True)
class StudyResult:
    """Outcome of ``run_study``.

    Attributes
    ----------
    spec : StudySpec
    x : (n_trials, n_inputs) float64 ndarray
        Every trial's inputs, in trial order.
    y : (n_trials, n_points) float64 ndarray
        Outputs, NaN rows for failed trials.
    ok : (n_trials,) bool ndarray
    failures : tuple of dict
    n_dispatched : int
        Trials run by this call (not taken from the store).
    u : (n_trials, n_inputs) float64 ndarray or None
        Standard-normal draws of a sampled study.
    amv : AMVResult or None
        For ``method == "amv"``.
    revision : str
    """

    spec: StudySpec
    x: np.ndarray
    y: np.ndarray
    ok: np.ndarray
    failures: tuple
    n_dispatched: int
    revision: str
    u: np.ndarray | None = field(default=None, repr=False)
    amv: AMVResult | None = field(default=None, repr=False)


def run_study(
    spec: StudySpec | Mapping,
    model: Model,
    *,
    revision: str,
    store_path: str | os.PathLike | None = None,
    dispatcher: Dispatcher | None = None,
    max_in_flight: int | None = None,
    retries: int = 1,
    progress: Callable[[int, int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> StudyResult:
    """Run a study: build its trials, run the missing ones, assemble the outputs.

    Parameters
    ----------
    spec : StudySpec or mapping
    model : callable
        Batch model ``x (m, n_inputs) -> y (m, n_points)``; each trial is
        dispatched as a (1, n_inputs) batch.
    revision : str
        Model revision string, part of every trial key.
    store_path : path, optional
        JSONL result store; rerunning with the same path resumes.
    dispatcher, max_in_flight, retries, progress, should_stop
        See ``run_trials``.

    Notes
    -----
    AMV runs its batches (gradient, MPP, AMV+) through the same store and
    dispatcher. A failed AMV trial makes its quantities NaN; it is reported
    in ``failures``.
    """
    if not isinstance(spec, StudySpec):
        spec = parse_study(spec)
    store = ResultStore(store_path) if store_path is not None else None
    names = spec.inputs.names
    common = dict(names=names, revision=revision, store=store, dispatcher=dispatcher,
                  max_in_flight=max_in_flight, retries=retries, progress=progress, should_stop=should_stop)
    if spec.method in ("mc", "lhs"):
        samples = sample(spec.inputs, spec.n_trials, rng=np.random.default_rng(spec.seed), method=spec.method)
        batch = run_trials(model, samples.x, **common)
        return StudyResult(spec=spec, x=samples.x, y=batch.y, ok=batch.ok, failures=batch.failures,
                           n_dispatched=batch.n_dispatched, revision=revision, u=samples.u)

    failures: list[dict] = []
    dispatched = 0
    offset = 0

    def evaluate(_model: Model, x: np.ndarray) -> np.ndarray:
        nonlocal dispatched, offset
        batch = run_trials(_model, x, **common)
        dispatched += batch.n_dispatched
        failures.extend(dict(f, index=f["index"] + offset) for f in batch.failures)
        offset += x.shape[0]
        return batch.y

    result = amv(model, spec.inputs, levels=spec.levels, perturbation_sd=spec.perturbation_sd,
                 amv_plus_iterations=spec.amv_plus_iterations, tolerance=spec.tolerance, evaluate=evaluate)
    ok = ~np.any(np.isnan(result.trials_y), axis=1)
    return StudyResult(spec=spec, x=result.trials_x, y=result.trials_y, ok=ok, failures=tuple(failures),
                       n_dispatched=dispatched, revision=revision, amv=result)
