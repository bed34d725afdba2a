"""Monte Carlo and Latin hypercube sampling of independent inputs.

Samples are drawn in standard normal space ``u`` ((n_trials, n_inputs)
float64) from a caller's ``numpy.random.Generator`` and mapped to physical
space through each input's ``x = F^-1(Phi(u))``. Because the map is separate
from the draw, two designs can share the same ``u`` (common random numbers),
so differences between them are not blurred by sampling noise.

Latin hypercube: each column is stratified into ``n_trials`` equal-probability
bins, one point per bin at a uniform position inside it, and the bins are
put in an independent random order per column (McKay, Beckman & Conover
1979).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri

from .distributions import P_TINY, InputSet

__all__ = ["Samples", "common_random_numbers", "lhs_uniform", "sample", "standard_normal_samples"]

METHODS = ("mc", "lhs")


@dataclass(frozen=True)
class Samples:
    """Trials of a sampled study.

    Attributes
    ----------
    x : (n_trials, n_inputs) float64 ndarray
        Physical-space inputs, column k in ``inputs[k]``'s unit.
    u : (n_trials, n_inputs) float64 ndarray
        The same trials in standard normal space.
    method : str
        ``"mc"`` or ``"lhs"``.
    """

    x: np.ndarray
    u: np.ndarray
    method: str


def _check_counts(n_trials: int, n_inputs: int) -> None:
    if int(n_trials) != n_trials or n_trials < 1:
        raise ValueError(f"n_trials must be a positive integer, got {n_trials}")
    if int(n_inputs) != n_inputs or n_inputs < 1:
        raise ValueError(f"n_inputs must be a positive integer, got {n_inputs}")


def lhs_uniform(rng: np.random.Generator, n_trials: int, n_inputs: int) -> np.ndarray:
    """Latin hypercube sample of the unit cube.

    Returns
    -------
    p : (n_trials, n_inputs) float64 ndarray
        In (0, 1); each column has exactly one value in each interval
        ``[i / n_trials, (i + 1) / n_trials)``.
    """
    _check_counts(n_trials, n_inputs)
    offsets = rng.random((n_trials, n_inputs))
    strata = np.empty((n_trials, n_inputs), dtype=np.int64)
    for k in range(n_inputs):
        strata[:, k] = rng.permutation(n_trials)
    p = (strata + offsets) / n_trials
    return np.clip(p, P_TINY, 1.0 - P_TINY)


def standard_normal_samples(rng: np.random.Generator, n_trials: int, n_inputs: int, *,
                            method: str = "mc") -> np.ndarray:
    """Standard normal draws, plain Monte Carlo or Latin hypercube.

    Returns
    -------
    u : (n_trials, n_inputs) float64 ndarray
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if method == "mc":
        _check_counts(n_trials, n_inputs)
        return rng.standard_normal((n_trials, n_inputs))
    if method == "lhs":
        return ndtri(lhs_uniform(rng, n_trials, n_inputs))
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def sample(inputs: InputSet, n_trials: int, *, rng: np.random.Generator, method: str = "mc") -> Samples:
    """Draw ``n_trials`` trials of ``inputs``.

    Parameters
    ----------
    inputs : InputSet
    n_trials : int
    rng : numpy.random.Generator
    method : {"mc", "lhs"}

    Returns
    -------
    Samples
    """
    u = standard_normal_samples(rng, n_trials, len(inputs), method=method)
    return Samples(x=inputs.from_standard(u), u=u, method=method)


def common_random_numbers(u: np.ndarray, *input_sets: InputSet) -> list[np.ndarray]:
    """Map one set of standard normal draws through several designs' inputs.

    Parameters
    ----------
    u : (n_trials, n_inputs) array_like of float
    *input_sets : InputSet
        Each with ``n_inputs`` inputs (e.g. two implant designs' tolerances).

    Returns
    -------
    list of (n_trials, n_inputs) float64 ndarray
        Physical-space trials per input set, row i of each from row i of u.
    """
    if not input_sets:
        raise ValueError("common_random_numbers needs at least one input set")
    return [s.from_standard(u) for s in input_sets]
