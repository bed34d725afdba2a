"""Simulated annealing of Corana et al. (1987) with the refinements of Goffe et al. (1994).

Algorithm
---------
Minimises ``fun(x)`` over a box ``lower <= x <= upper``, x a (n,) float64
vector in the caller's units.

- One *trial* perturbs a single coordinate ``h`` of the current point:
  ``x'_h = x_h + (2 r - 1) v_h`` with ``r ~ U[0, 1)`` and ``v`` the step
  vector. A trial point outside the box is redrawn uniformly inside it along
  that coordinate and counted (Goffe 1994).
- Metropolis criterion: downhill (or equal) moves are accepted; an uphill move
  of size ``df`` is accepted with probability ``exp(-df / T)``. The best point
  seen is kept.
- One *cycle* is a sweep of trials over coordinates ``0 .. n-1``. After ``ns``
  cycles each step component is adjusted from that coordinate's acceptance
  ratio ``a = n_accepted / ns`` (Corana 1987, ``c_u = 2``)::

      a > 0.6:  v <- v (1 + c (a - 0.6) / 0.4)
      a < 0.4:  v <- v / (1 + c (0.4 - a) / 0.4)

  and capped at ``upper - lower`` (Goffe 1994).
- After ``nt`` step adjustments the temperature ends: if the current value
  agrees within ``eps`` with the values at the end of the previous
  ``neps - 1`` temperatures and with the best value, the search stops.
  Otherwise ``T <- rt T`` and the chain restarts from the best point.
- It also stops after ``max_evals`` evaluations (the last one is still used)
  or ``max_temperatures`` temperatures, or when the callback returns True.

Random numbers
--------------
Every trial draws exactly three uniforms (step, out-of-bounds redraw,
Metropolis test), pre-drawn per step-adjustment block as a (ns n, 3) array
from the caller's ``numpy.random.Generator``. Consuming a fixed count per trial
(Goffe's code draws the last two only when needed; the distribution of the
chain is the same) is what makes exact speculative parallel evaluation
possible: the trial point of every hypothetical future of the chain is known
before any evaluation.

Parallel evaluation
-------------------
The Metropolis chain is serial: trial ``t + 1`` starts from the point trial
``t`` accepted or rejected. With ``workers = k > 1`` the chain is evaluated
*speculatively*: the tree of possible futures (each trial branches into
"accepted" and "rejected") is expanded best-first, using the chain's running
acceptance ratio as the branch probability, to its ``k`` most probable nodes;
their trial points are evaluated concurrently; then the actual path is
walked through the evaluated nodes until it reaches one that was not
evaluated. Decisions are made exactly as in the serial chain, from the same
random numbers, so the result (x, fun, nfev, history, RNG state) is
bit-identical to ``workers=1`` whatever ``k`` and whatever order the
evaluations finish in. The price is wasted evaluations: with acceptance held
near 0.5 by the step control, each round advances the chain by the expected
depth of the resolved path, about 1.5 trials for k = 2, 2 for k = 3, 2.3 for
k = 4 and 3 for k = 7 (roughly log2(k + 1)). ``nfev`` counts the serial
chain's evaluations; ``nfev_total`` counts all, ``n_rounds`` the parallel
rounds (the critical path in evaluation latencies). Speculation never crosses
a step-adjustment block. Independent chains (Goffe's multiple-seed check for
the global optimum) are parallel without waste: see ``anneal_multistart``.

Checkpoints
-----------
With ``checkpoint_path`` the full state (point, best point, step vector,
temperature, counters, the last ``neps`` values, history and the RNG's
``bit_generator.state``) is written atomically as JSON after every
temperature. A run resumed from it gives exactly the result of an
uninterrupted run. A checkpoint of a different problem (start point, bounds,
settings or initial RNG state) is refused.
"""

from __future__ import annotations

import hashlib
import heapq
import json
import math
import os
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

__all__ = [
    "AnnealResult",
    "AnnealState",
    "MultistartResult",
    "anneal",
    "anneal_multistart",
]

#: Acceptance-ratio window of Corana's step control.
RATIO_LOW = 0.4
RATIO_HIGH = 0.6

#: Status codes of ``AnnealResult.status``.
STATUS_CONVERGED = 0
STATUS_MAX_EVALS = 1
STATUS_CALLBACK = 2
STATUS_MAX_TEMPERATURES = 3

_MESSAGES = {
    STATUS_CONVERGED: "converged: last {neps} temperatures agree within eps with the optimum",
    STATUS_MAX_EVALS: "maximum number of function evaluations reached",
    STATUS_CALLBACK: "stopped by callback",
    STATUS_MAX_TEMPERATURES: "maximum number of temperatures reached",
}

_CHECKPOINT_VERSION = 1


@dataclass(frozen=True)
class AnnealState:
    """Snapshot passed to the callback after each temperature.

    Attributes
    ----------
    nit : int
        Temperatures completed.
    temperature : float
        Temperature of the next temperature step (already reduced), in cost units.
    x_best : (n,) float64 ndarray
        Best point so far.
    fun_best : float
        Cost at ``x_best``.
    fun_current : float
        Cost of the chain at the end of the temperature, before the restart
        from the best point.
    nfev : int
        Chain evaluations so far.
    acceptance_ratio : float
        Accepted / trials during the temperature just completed.
    step : (n,) float64 ndarray
        Step vector after the temperature.
    """

    nit: int
    temperature: float
    x_best: np.ndarray
    fun_best: float
    fun_current: float
    nfev: int
    acceptance_ratio: float
    step: np.ndarray


@dataclass(frozen=True)
class AnnealResult:
    """Result of ``anneal``, shaped like ``scipy.optimize.OptimizeResult``.

    Attributes
    ----------
    x : (n,) float64 ndarray
        Best point found.
    fun : float
        Cost at ``x``.
    nfev : int
        Evaluations of the serial chain (including the one at ``x0``).
    nit : int
        Temperatures completed.
    status : int
        0 converged, 1 ``max_evals`` reached, 2 stopped by callback,
        3 ``max_temperatures`` reached.
    message : str
    success : bool
        ``status == 0``.
    seed : int or dict or None
        Integer seed, ``{"entropy": ..., "spawn_key": [...]}`` for a
        ``SeedSequence``, or None when a Generator was passed in.
    history : tuple of dict
        One record per temperature: ``temperature``, ``fun_current``,
        ``fun_best``, ``nfev``, ``acceptance_ratio``, ``n_out_of_bounds``,
        ``step`` (list).
    nfev_total : int
        All evaluations, including discarded speculative ones.
    n_rounds : int
        Rounds of concurrent evaluation (equals ``nfev`` when serial).
    n_out_of_bounds : int
        Trial points redrawn inside the bounds.
    step : (n,) float64 ndarray
        Final step vector.
    temperature : float
        Final temperature.
    """

    x: np.ndarray
    fun: float
    nfev: int
    nit: int
    status: int
    message: str
    success: bool
    seed: Any
    history: tuple = field(repr=False)
    nfev_total: int = 0
    n_rounds: int = 0
    n_out_of_bounds: int = 0
    step: np.ndarray = field(default=None, repr=False)
    temperature: float = float("nan")


@dataclass(frozen=True)
class MultistartResult:
    """Independent annealing runs from different seeds (Goffe 1994's global check).

    Attributes
    ----------
    results : tuple of AnnealResult
        One per seed, in seed order.
    best : AnnealResult
        The run with the lowest cost (first of equals).
    agree : bool
        True when every run's cost is within ``eps`` of the best, Goffe's
        evidence that the global optimum was found.
    """

    results: tuple
    best: AnnealResult
    agree: bool


# ----------------------------------------------------------------------------
# argument handling
# ----------------------------------------------------------------------------


def _as_vector(name: str, value: Any, n: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must have length {n}, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _parse_bounds(bounds: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    arr = np.asarray(bounds, dtype=np.float64)
    if arr.shape != (n, 2):
        raise ValueError(f"bounds must have shape ({n}, 2) as (lower, upper) per variable, got {arr.shape}")
    lower = np.ascontiguousarray(arr[:, 0])
    upper = np.ascontiguousarray(arr[:, 1])
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise ValueError("bounds must be finite")
    bad = np.nonzero(upper <= lower)[0]
    if bad.size:
        raise ValueError(f"bounds: upper must exceed lower for variable(s) {bad.tolist()}")
    return lower, upper


def _seed_record(seed: Any) -> Any:
    if seed is None:
        return None
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": int(seed.entropy), "spawn_key": [int(k) for k in seed.spawn_key]}
    return int(seed)


def _make_rng(seed: Any, rng: np.random.Generator | None) -> np.random.Generator:
    if rng is not None and seed is not None:
        raise ValueError("pass either seed or rng, not both")
    if rng is not None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        return rng
    if seed is None:
        raise ValueError("a seed or rng is required: results must be a function of config and seed")
    if isinstance(seed, (bool, float)) or not isinstance(seed, (int, np.integer, np.random.SeedSequence)):
        raise TypeError(f"seed must be an int or numpy.random.SeedSequence, got {type(seed).__name__}")
    return np.random.default_rng(seed)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__}")


# ----------------------------------------------------------------------------
# the chain
# ----------------------------------------------------------------------------


class _Chain:
    """Mutable state of one annealing run; everything a checkpoint holds."""

    def __init__(self, x: np.ndarray, f: float, temperature: float, step: np.ndarray, neps: int):
        self.x = x.copy()
        self.f = f
        self.x_best = x.copy()
        self.f_best = f
        self.temperature = temperature
        self.step = step.copy()
        self.fstar = [math.inf] * neps
        self.nfev = 1
        self.nfev_total = 1
        self.n_rounds = 1
        self.nit = 0
        self.n_trials = 0
        self.n_accepted = 0
        self.n_out_of_bounds = 0
        self.history: list[dict] = []

    def to_json(self) -> dict:
        return {
            "x": self.x.tolist(),
            "f": self.f,
            "x_best": self.x_best.tolist(),
            "f_best": self.f_best,
            "temperature": self.temperature,
            "step": self.step.tolist(),
            "fstar": [None if math.isinf(v) else v for v in self.fstar],
            "nfev": self.nfev,
            "nfev_total": self.nfev_total,
            "n_rounds": self.n_rounds,
            "nit": self.nit,
            "n_trials": self.n_trials,
            "n_accepted": self.n_accepted,
            "n_out_of_bounds": self.n_out_of_bounds,
            "history": self.history,
        }

    @classmethod
    def from_json(cls, data: dict) -> "_Chain":
        chain = cls.__new__(cls)
        chain.x = np.array(data["x"], dtype=np.float64)
        chain.f = float(data["f"])
        chain.x_best = np.array(data["x_best"], dtype=np.float64)
        chain.f_best = float(data["f_best"])
        chain.temperature = float(data["temperature"])
        chain.step = np.array(data["step"], dtype=np.float64)
        chain.fstar = [math.inf if v is None else float(v) for v in data["fstar"]]
        for key in ("nfev", "nfev_total", "n_rounds", "nit", "n_trials", "n_accepted", "n_out_of_bounds"):
            setattr(chain, key, int(data[key]))
        chain.history = list(data["history"])
        return chain


class _Node:
    """One hypothetical trial of the speculation tree."""

    __slots__ = ("depth", "x", "parent", "accepted_branch", "xp", "oob", "fp")

    def __init__(self, depth: int, x: np.ndarray, parent: "_Node | None", accepted_branch: bool):
        self.depth = depth
        self.x = x
        self.parent = parent
        self.accepted_branch = accepted_branch
        self.xp: np.ndarray | None = None
        self.oob = False
        self.fp = math.nan


def _propose(x: np.ndarray, h: int, u: np.ndarray, step: np.ndarray, lower: np.ndarray,
             upper: np.ndarray) -> tuple[np.ndarray, bool]:
    xp = x.copy()
    value = x[h] + (2.0 * u[0] - 1.0) * step[h]
    oob = value < lower[h] or value > upper[h]
    if oob:
        value = lower[h] + (upper[h] - lower[h]) * u[1]
    xp[h] = value
    return xp, oob


def _accept(fp: float, f: float, temperature: float, u_metropolis: float) -> bool:
    if fp <= f:
        return True
    if not fp < math.inf:  # +inf or nan: never accepted
        return False
    return u_metropolis < math.exp(-(fp - f) / temperature)


def _evaluate(fun: Callable, points: list[np.ndarray], executor: Executor | None) -> list[float]:
    if executor is None or len(points) == 1:
        return [float(fun(p.copy())) for p in points]
    futures = [executor.submit(fun, p.copy()) for p in points]
    return [float(fut.result()) for fut in futures]


def _run_block(chain: _Chain, fun: Callable, uniforms: np.ndarray, n_accept_per_var: np.ndarray,
               lower: np.ndarray, upper: np.ndarray, width: int, executor: Executor | None,
               max_evals: int, temp_stats: dict) -> bool:
    """Run one step-adjustment block (ns sweeps). Returns False if max_evals stopped it."""
    n = chain.x.shape[0]
    n_block = uniforms.shape[0]
    t = 0
    while t < n_block:
        budget = max_evals - chain.nfev
        if budget <= 0:
            return False
        # Expand the tree of futures best-first to its `width` most probable nodes.
        p_acc = chain.n_accepted / chain.n_trials if chain.n_trials else 0.5
        p_acc = min(max(p_acc, 1e-3), 1.0 - 1e-3)
        root = _Node(0, chain.x, None, False)
        heap: list = [(-1.0, 0, root)]
        counter = 1
        selected: list[_Node] = []
        children: dict[int, tuple[_Node | None, _Node | None]] = {}
        while heap and len(selected) < width:
            neg_prob, _, node = heapq.heappop(heap)
            ti = t + node.depth
            node.xp, node.oob = _propose(node.x, ti % n, uniforms[ti], chain.step, lower, upper)
            selected.append(node)
            if ti + 1 < n_block and node.depth + 1 < budget:
                acc = _Node(node.depth + 1, node.xp, node, True)
                rej = _Node(node.depth + 1, node.x, node, False)
                heapq.heappush(heap, (neg_prob * p_acc, counter, acc))
                heapq.heappush(heap, (neg_prob * (1.0 - p_acc), counter + 1, rej))
                children[id(node)] = (acc, rej)
                counter += 2
        values = _evaluate(fun, [node.xp for node in selected], executor)
        evaluated = set()
        for node, value in zip(selected, values):
            node.fp = value
            evaluated.add(id(node))
        chain.nfev_total += len(selected)
        chain.n_rounds += 1
        # Walk the actual path.
        t_round = t
        node = root
        while node is not None and id(node) in evaluated:
            ti = t_round + node.depth
            h = ti % n
            fp = node.fp
            chain.nfev += 1
            chain.n_trials += 1
            temp_stats["trials"] += 1
            if node.oob:
                chain.n_out_of_bounds += 1
                temp_stats["oob"] += 1
            accepted = _accept(fp, chain.f, chain.temperature, uniforms[ti, 2])
            if accepted:
                chain.x = node.xp
                chain.f = fp
                chain.n_accepted += 1
                temp_stats["accepted"] += 1
                n_accept_per_var[h] += 1
                if fp < chain.f_best:
                    chain.x_best = node.xp.copy()
                    chain.f_best = fp
            if chain.nfev >= max_evals:
                return False
            pair = children.get(id(node))
            node = None if pair is None else (pair[0] if accepted else pair[1])
            t = ti + 1
    return True


def _adjust_step(step: np.ndarray, ratio: np.ndarray, c: np.ndarray, span: np.ndarray) -> np.ndarray:
    new = step.copy()
    high = ratio > RATIO_HIGH
    low = ratio < RATIO_LOW
    new[high] = step[high] * (1.0 + c[high] * (ratio[high] - RATIO_HIGH) / RATIO_LOW)
    new[low] = step[low] / (1.0 + c[low] * (RATIO_LOW - ratio[low]) / RATIO_LOW)
    return np.minimum(new, span)


# ----------------------------------------------------------------------------
# checkpoint files
# ----------------------------------------------------------------------------


def _write_checkpoint(path: Path, payload: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as handle:
        json.dump(payload, handle, default=_json_default)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def _read_checkpoint(path: Path, fingerprint: str) -> dict:
    try:
        with open(path, encoding="utf-8") as handle:
            payload = json.load(handle)
    except json.JSONDecodeError as exc:
        raise ValueError(f"checkpoint {path} is not valid JSON: {exc}") from exc
    if payload.get("version") != _CHECKPOINT_VERSION:
        raise ValueError(f"checkpoint {path} has version {payload.get('version')}, expected {_CHECKPOINT_VERSION}")
    if payload.get("fingerprint") != fingerprint:
        raise ValueError(
            f"checkpoint {path} belongs to a different problem (start point, bounds, settings or seed differ); "
            "delete it or pass resume=False"
        )
    return payload


# ----------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------


def anneal(
    fun: Callable[[np.ndarray], float],
    x0: Sequence[float] | np.ndarray,
    bounds: Sequence[Sequence[float]] | np.ndarray,
    *,
    T0: float,
    rt: float = 0.85,
    ns: int = 20,
    nt: int = 5,
    neps: int = 4,
    eps: float = 1e-6,
    max_evals: int = 100_000,
    max_temperatures: int | None = None,
    step0: Sequence[float] | np.ndarray | None = None,
    c: float | Sequence[float] = 2.0,
    seed: int | np.random.SeedSequence | None = None,
    rng: np.random.Generator | None = None,
    callback: Callable[[AnnealState], bool | None] | None = None,
    checkpoint_path: str | os.PathLike | None = None,
    resume: bool = True,
    workers: int | None = None,
    executor: Executor | None = None,
) -> AnnealResult:
    """Minimise ``fun`` over a box by simulated annealing (Corana 1987, Goffe 1994).

    Parameters
    ----------
    fun : callable
        ``fun(x) -> float`` with x a (n,) float64 array (a private copy). It
        must be a pure function of x; it is called from worker threads or
        processes when ``workers > 1`` (picklable for a process pool). A
        non-finite value is never accepted.
    x0 : (n,) array_like of float
        Start point, inside ``bounds``.
    bounds : (n, 2) array_like of float
        ``(lower, upper)`` per variable, finite, ``upper > lower``.
    T0 : float
        Initial temperature, in cost units, > 0.
    rt : float
        Temperature reduction factor, 0 < rt < 1.
    ns : int
        Cycles (sweeps over all variables) between step adjustments.
    nt : int
        Step adjustments per temperature. Goffe (1994) suggests
        ``max(100, 5 n)``; the default 5 is Corana's choice for cheap runs.
    neps : int
        Number of final values per temperature that must agree.
    eps : float
        Absolute agreement tolerance, cost units.
    max_evals : int
        Limit on chain evaluations (``nfev``).
    max_temperatures : int, optional
        Limit on temperatures (``nit``).
    step0 : (n,) array_like of float, optional
        Initial step vector, same units as x; default half the box width.
    c : float or (n,) array_like of float
        Corana's step-control factor ``c_u``.
    seed : int or numpy.random.SeedSequence, optional
        Seed of a new ``numpy.random.default_rng``; recorded in the result.
    rng : numpy.random.Generator, optional
        Generator to use instead of ``seed``.
    callback : callable, optional
        ``callback(state: AnnealState)`` after every temperature (after the
        checkpoint is written); returning True stops with status 2.
    checkpoint_path : path, optional
        JSON checkpoint written after every temperature.
    resume : bool
        Continue from ``checkpoint_path`` when it exists.
    workers : int, optional
        Concurrent evaluations per round (speculative, see module docs);
        default 1, or 1 if None.
    executor : concurrent.futures.Executor, optional
        Where evaluations run when ``workers > 1``; default a private
        ``ThreadPoolExecutor(workers)``. Any object with
        ``submit(fn, x) -> Future`` works.

    Returns
    -------
    AnnealResult

    Raises
    ------
    ValueError
        Bad shapes or settings, x0 outside bounds, non-finite ``fun(x0)``, or
        a checkpoint from another problem.
    """
    x0_arr = _as_vector("x0", x0)
    n = x0_arr.shape[0]
    lower, upper = _parse_bounds(bounds, n)
    outside = np.nonzero((x0_arr < lower) | (x0_arr > upper))[0]
    if outside.size:
        raise ValueError(f"x0 lies outside bounds for variable(s) {outside.tolist()}")
    if not (T0 > 0 and math.isfinite(T0)):
        raise ValueError(f"T0 must be positive and finite, got {T0}")
    if not 0.0 < rt < 1.0:
        raise ValueError(f"rt must lie in (0, 1), got {rt}")
    for name, value in (("ns", ns), ("nt", nt), ("neps", neps), ("max_evals", max_evals)):
        if int(value) != value or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value}")
    if max_temperatures is not None and (int(max_temperatures) != max_temperatures or max_temperatures < 1):
        raise ValueError(f"max_temperatures must be a positive integer, got {max_temperatures}")
    if not eps >= 0:
        raise ValueError(f"eps must be >= 0, got {eps}")
    span = upper - lower
    step = 0.5 * span if step0 is None else _as_vector("step0", step0, n)
    if np.any(step <= 0):
        raise ValueError("step0 must be positive")
    step = np.minimum(step, span)
    c_arr = np.broadcast_to(np.asarray(c, dtype=np.float64), (n,)).copy()
    if np.any(c_arr <= 0):
        raise ValueError("c must be positive")
    width = 1 if workers is None else int(workers)
    if width < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")

    generator = _make_rng(seed, rng)
    seed_info = _seed_record(seed)
    fingerprint_src = {
        "x0": x0_arr.tolist(), "lower": lower.tolist(), "upper": upper.tolist(), "T0": T0, "rt": rt,
        "ns": ns, "nt": nt, "neps": neps, "eps": eps, "step0": step.tolist(), "c": c_arr.tolist(),
        "rng": generator.bit_generator.state,
    }
    fingerprint = hashlib.sha256(
        json.dumps(fingerprint_src, sort_keys=True, default=_json_default).encode()
    ).hexdigest()

    ckpt = Path(checkpoint_path) if checkpoint_path is not None else None
    chain: _Chain | None = None
    if ckpt is not None and resume and ckpt.exists():
        payload = _read_checkpoint(ckpt, fingerprint)
        chain = _Chain.from_json(payload["chain"])
        generator.bit_generator.state = payload["rng_state"]
        if payload.get("converged"):
            return _result(chain, STATUS_CONVERGED, neps, seed_info)

    own_executor = None
    if width > 1 and executor is None:
        own_executor = executor = ThreadPoolExecutor(max_workers=width)
    try:
        if chain is None:
            f0 = float(fun(x0_arr.copy()))
            if not math.isfinite(f0):
                raise ValueError(f"fun(x0) is not finite: {f0}")
            chain = _Chain(x0_arr, f0, float(T0), step, neps)
        n_block = ns * n
        while True:
            if chain.nfev >= max_evals:
                return _result(chain, STATUS_MAX_EVALS, neps, seed_info)
            stats = {"trials": 0, "accepted": 0, "oob": 0}
            for _ in range(nt):
                n_accept = np.zeros(n, dtype=np.int64)
                uniforms = generator.random((n_block, 3))
                if not _run_block(chain, fun, uniforms, n_accept, lower, upper, width,
                                  executor if width > 1 else None, max_evals, stats):
                    return _result(chain, STATUS_MAX_EVALS, neps, seed_info)
                chain.step = _adjust_step(chain.step, n_accept / ns, c_arr, span)
            chain.nit += 1
            f_current = chain.f
            chain.fstar = [f_current] + chain.fstar[: neps - 1]
            converged = (f_current - chain.f_best <= eps) and all(abs(f_current - v) <= eps for v in chain.fstar)
            ratio = stats["accepted"] / stats["trials"]
            chain.history.append({
                "temperature": chain.temperature,
                "fun_current": f_current,
                "fun_best": chain.f_best,
                "nfev": chain.nfev,
                "acceptance_ratio": ratio,
                "n_out_of_bounds": stats["oob"],
                "step": chain.step.tolist(),
            })
            if not converged:
                chain.temperature *= rt
                chain.x = chain.x_best.copy()
                chain.f = chain.f_best
            if ckpt is not None:
                _write_checkpoint(ckpt, {
                    "version": _CHECKPOINT_VERSION,
                    "fingerprint": fingerprint,
                    "converged": converged,
                    "chain": chain.to_json(),
                    "rng_state": generator.bit_generator.state,
                })
            if converged:
                return _result(chain, STATUS_CONVERGED, neps, seed_info)
            if callback is not None:
                state = AnnealState(
                    nit=chain.nit, temperature=chain.temperature, x_best=chain.x_best.copy(),
                    fun_best=chain.f_best, fun_current=f_current, nfev=chain.nfev,
                    acceptance_ratio=ratio, step=chain.step.copy(),
                )
                if callback(state):
                    return _result(chain, STATUS_CALLBACK, neps, seed_info)
            if max_temperatures is not None and chain.nit >= max_temperatures:
                return _result(chain, STATUS_MAX_TEMPERATURES, neps, seed_info)
    finally:
        if own_executor is not None:
            own_executor.shutdown(wait=True)


def _result(chain: _Chain, status: int, neps: int, seed_info: Any) -> AnnealResult:
    return AnnealResult(
        x=chain.x_best.copy(),
        fun=chain.f_best,
        nfev=chain.nfev,
        nit=chain.nit,
        status=status,
        message=_MESSAGES[status].format(neps=neps),
        success=status == STATUS_CONVERGED,
        seed=seed_info,
        history=tuple(chain.history),
        nfev_total=chain.nfev_total,
        n_rounds=chain.n_rounds,
        n_out_of_bounds=chain.n_out_of_bounds,
        step=chain.step.copy(),
        temperature=chain.temperature,
    )


def _anneal_job(args: tuple) -> AnnealResult:
    fun, x0, bounds, seed, kwargs = args
    return anneal(fun, x0, bounds, seed=seed, **kwargs)


def anneal_multistart(
    fun: Callable[[np.ndarray], float],
    x0: Sequence[float] | np.ndarray,
    bounds: Sequence[Sequence[float]] | np.ndarray,
    *,
    seeds: Sequence[int],
    executor: Executor | None = None,
    **anneal_kwargs: Any,
) -> MultistartResult:
    """Run independent annealing chains, one per seed, and compare their optima.

    Goffe et al. (1994) test whether the global optimum was found by
    rerunning with different seeds and checking that the optima agree. The
    chains are independent, so they run concurrently without waste; each
    chain's result equals ``anneal(fun, x0, bounds, seed=s, **anneal_kwargs)``.

    Parameters
    ----------
    fun, x0, bounds
        As for ``anneal`` (``fun`` picklable for a process pool).
    seeds : sequence of int
        One chain per seed.
    executor : concurrent.futures.Executor, optional
        Runs the chains; default serial in this process.
    **anneal_kwargs
        Passed to ``anneal`` (not ``seed``, ``rng`` or ``checkpoint_path``).

    Returns
    -------
    MultistartResult
    """
    for key in ("seed", "rng", "checkpoint_path"):
        if key in anneal_kwargs:
            raise ValueError(f"anneal_multistart: '{key}' cannot be shared by the chains")
    if len(seeds) < 1:
        raise ValueError("seeds must not be empty")
    jobs = [(fun, x0, bounds, s, anneal_kwargs) for s in seeds]
    if executor is None:
        results = [_anneal_job(job) for job in jobs]
    else:
        results = [fut.result() for fut in [executor.submit(_anneal_job, job) for job in jobs]]
    best = min(results, key=lambda r: r.fun)
    eps = anneal_kwargs.get("eps", 1e-6)
    agree = all(r.fun - best.fun <= eps for r in results)
    return MultistartResult(results=tuple(results), best=best, agree=agree)
