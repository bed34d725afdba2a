"""Statistics of sampled studies: bounds, moments, sensitivities and design comparisons.

Data form: inputs ``x`` are (n_trials, n_inputs) float64, outputs ``y`` are
(n_trials, n_points) float64 (a curve per trial: a point per load level or
flexion angle); a 1-D ``y`` is one point. Failed trials must be removed (or
are NaN and removed by ``drop_failed``) before these functions are called.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import stats as _st

__all__ = [
    "OutputSummary",
    "RegressionResult",
    "WelchResult",
    "correlations",
    "cycle_average",
    "drop_failed",
    "slopes",
    "summarize",
    "welch_t_test",
]


def _as_2d(name: str, a) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must have shape (n_trials,) or (n_trials, n), got {arr.shape}")
    return arr


def _pair(x, y) -> tuple[np.ndarray, np.ndarray]:
    x = _as_2d("x", x)
    y = _as_2d("y", y)
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"x and y must have the same number of trials, got {x.shape[0]} and {y.shape[0]}")
    if x.shape[0] < 3:
        raise ValueError(f"need at least 3 trials, got {x.shape[0]}")
    return x, y


def drop_failed(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Remove trials whose output row contains NaN (failed trials).

    Returns
    -------
    x : (n_ok, n_inputs) float64 ndarray
    y : (n_ok, n_points) float64 ndarray
    """
    x = _as_2d("x", x)
    y = _as_2d("y", y)
    ok = ~np.any(np.isnan(y), axis=1)
    return x[ok], y[ok]


@dataclass(frozen=True)
class OutputSummary:
    """Per-point distribution summary.

    Attributes
    ----------
    mean, sd : (n_points,) float64 ndarray
        Sample mean and SD (ddof = 1), output units.
    lower, upper : (n_points,) float64 ndarray
        Empirical quantiles at ``levels`` (default 5% and 95%).
    levels : tuple of float
    n_trials : int
    """

    mean: np.ndarray
    sd: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    levels: tuple[float, float]
    n_trials: int


def summarize(y, *, levels: tuple[float, float] = (0.05, 0.95)) -> OutputSummary:
    """Mean, SD and 5-95% bounds per output point.

    Parameters
    ----------
    y : (n_trials, n_points) array_like of float
    levels : (float, float)
        Lower and upper probability of the bounds; empirical quantiles with
        linear interpolation (numpy's default, Hyndman & Fan type 7).
    """
    y = _as_2d("y", y)
    if y.shape[0] < 2:
        raise ValueError(f"need at least 2 trials, got {y.shape[0]}")
    lo, hi = levels
    if not 0 < lo < hi < 1:
        raise ValueError(f"levels must satisfy 0 < lower < upper < 1, got {levels}")
    q = np.quantile(y, [lo, hi], axis=0)
    return OutputSummary(mean=y.mean(axis=0), sd=y.std(axis=0, ddof=1), lower=q[0], upper=q[1],
                         levels=(float(lo), float(hi)), n_trials=y.shape[0])


def correlations(x, y) -> np.ndarray:
    """Pearson correlation of every output point with every input.

    Parameters
    ----------
    x : (n_trials, n_inputs) array_like of float
    y : (n_trials, n_points) array_like of float

    Returns
    -------
    r : (n_points, n_inputs) float64 ndarray
        NaN where an input or output is constant. ``r**2`` is the fraction of
        the point's variance explained by a linear fit on that input alone.
    """
    x, y = _pair(x, y)
    xc = x - x.mean(axis=0)
    yc = y - y.mean(axis=0)
    cov = yc.T @ xc
    norm = np.sqrt(np.sum(yc * yc, axis=0))[:, None] * np.sqrt(np.sum(xc * xc, axis=0))[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(norm > 0, cov / np.where(norm > 0, norm, 1.0), np.nan)
    return np.clip(r, -1.0, 1.0)


def cycle_average(r: np.ndarray, *, absolute: bool = False) -> np.ndarray:
    """Average correlation coefficients over the cycle (the output points).

    Parameters
    ----------
    r : (n_points, n_inputs) array_like of float
        From ``correlations``.
    absolute : bool
        Average ``|r|`` instead of ``r`` (so sign changes along the cycle do
        not cancel).

    Returns
    -------
    (n_inputs,) float64 ndarray
    """
    r = np.asarray(r, dtype=np.float64)
    if r.ndim != 2:
        raise ValueError(f"r must have shape (n_points, n_inputs), got {r.shape}")
    return np.nanmean(np.abs(r) if absolute else r, axis=0)


@dataclass(frozen=True)
class RegressionResult:
    """Simple linear regression of one output point on each input separately.

    Attributes
    ----------
    slope : (n_inputs,) float64 ndarray
        Output units per input unit.
    intercept : (n_inputs,) float64 ndarray
    r2 : (n_inputs,) float64 ndarray
        Coefficient of determination of each fit.
    """

    slope: np.ndarray
    intercept: np.ndarray
    r2: np.ndarray


def slopes(x, y, point: int) -> RegressionResult:
    """Least-squares slope of output point ``point`` on each input (e.g. at 90 deg flexion).

    Parameters
    ----------
    x : (n_trials, n_inputs) array_like of float
    y : (n_trials, n_points) array_like of float
    point : int
        Column of y.
    """
    x, y = _pair(x, y)
    if not -y.shape[1] <= point < y.shape[1]:
        raise ValueError(f"point {point} out of range for {y.shape[1]} output points")
    yj = y[:, point]
    xc = x - x.mean(axis=0)
    yc = yj - yj.mean()
    sxx = np.sum(xc * xc, axis=0)
    sxy = xc.T @ yc
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(sxx > 0, sxy / np.where(sxx > 0, sxx, 1.0), np.nan)
    intercept = yj.mean() - slope * x.mean(axis=0)
    r = correlations(x, yj)[0]
    return RegressionResult(slope=slope, intercept=intercept, r2=r * r)


@dataclass(frozen=True)
class WelchResult:
    """Unequal-variance two-sample t-test per output point.

    Attributes
    ----------
    t : (n_points,) float64 ndarray
        ``(mean_a - mean_b) / sqrt(s_a^2/n_a + s_b^2/n_b)``.
    df : (n_points,) float64 ndarray
        Welch-Satterthwaite degrees of freedom.
    p_value : (n_points,) float64 ndarray
        Two-sided.
    mean_difference : (n_points,) float64 ndarray
        ``mean_a - mean_b``, output units.
    points : (n_points,) int64 ndarray
        Columns tested.
    """

    t: np.ndarray
    df: np.ndarray
    p_value: np.ndarray
    mean_difference: np.ndarray
    points: np.ndarray


def welch_t_test(y_a, y_b, *, points: Sequence[int] | None = None) -> WelchResult:
    """Compare two designs point by point (e.g. every 10 deg of flexion) with Welch's t-test.

    Parameters
    ----------
    y_a : (n_a, n_points) array_like of float
    y_b : (n_b, n_points) array_like of float
    points : sequence of int, optional
        Columns to test; default all.
    """
    a = _as_2d("y_a", y_a)
    b = _as_2d("y_b", y_b)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"y_a and y_b must have the same number of points, got {a.shape[1]} and {b.shape[1]}")
    if a.shape[0] < 2 or b.shape[0] < 2:
        raise ValueError("each design needs at least 2 trials")
    cols = np.arange(a.shape[1]) if points is None else np.asarray(points, dtype=np.int64)
    a, b = a[:, cols], b[:, cols]
    na, nb = a.shape[0], b.shape[0]
    va = a.var(axis=0, ddof=1) / na
    vb = b.var(axis=0, ddof=1) / nb
    diff = a.mean(axis=0) - b.mean(axis=0)
    se2 = va + vb
    with np.errstate(invalid="ignore", divide="ignore"):
        t = diff / np.sqrt(se2)
        df = se2 ** 2 / (va ** 2 / (na - 1) + vb ** 2 / (nb - 1))
    p = 2.0 * _st.t.sf(np.abs(t), df)
    return WelchResult(t=t, df=df, p_value=p, mean_difference=diff, points=cols)
