"""Advanced Mean Value (AMV, AMV+) quantiles and importance factors (Wu, Millwater & Cruse 1990).

Method, per output point j (a response may be a curve: laxity over load
points, kinematics over flexion angles), in standard normal space u of the
independent inputs (``x = T(u)``, see ``distributions``):

1. Mean-value first-order model. One trial at the input means,
   ``u0 = T^-1(mean)`` (0 for symmetric inputs), and one forward perturbation
   per input, ``u0 + h e_i`` (h = ``perturbation_sd``, in standard
   deviations; for a normal input this is the mean plus h SD), give the
   gradient ``g_j = (y_j(u0 + h e_i) - y_j(u0)) / h`` and the linear model
   ``Z_j(u) = y_j(u0) + g_j . (u - u0)``.
2. For probability level p, ``beta = Phi^-1(p)``. The most probable point of
   the linear model at that level is ``u* = beta alpha_j`` with
   ``alpha_j = g_j / |g_j|`` (closed form); the MV estimate of the
   p-quantile is ``Z_j(u*) = y_j(u0) - g_j . u0 + beta |g_j|``.
3. AMV: one true-model trial at ``u*`` gives the AMV p-quantile ``y_j(u*)``.
4. Importance factors ``alpha_ij^2`` (they sum to 1 per point).
5. AMV+ (optional): re-linearise at the MPP (n more trials), take the new
   MPP ``beta n_k`` of that linearisation (``n_k`` its unit gradient) and
   evaluate it; repeat until the quantile changes by less than ``tolerance``
   (relative to the first-order output SD ``|g_j|``) or
   ``amv_plus_iterations`` is reached. This fixed-point iteration oscillates
   for responses that are concave about the MPP, so by default the step
   follows the hybrid mean value rule of Youn, Choi & Du (2003, J Mech Des
   125:221): where ``zeta = (n_k - n_k-1) . (n_k-1 - n_k-2) <= 0`` the
   direction is the conjugate ``n_k + n_k-1 + n_k-2`` (normalised).

Trial count: the ``n_inputs + 1`` gradient trials are shared by every point
and level; the MPP trials are per point and per level, ``n_points *
n_levels``; each AMV+ iteration adds ``n_inputs + 1`` trials per point and
level still iterating. So AMV costs ``n_inputs + 1 + n_points * n_levels``
trials, e.g. 36 inputs, 2 levels, 1 point: 39.

Batches go to the model as (n_trials, n_inputs) physical-space arrays, so a
study runner can farm each batch out to workers. The method draws no random
numbers: the result is a function of the inputs, the settings and the model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.special import ndtri

from .distributions import InputSet

__all__ = ["AMVResult", "amv"]

Model = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class AMVResult:
    """Result of ``amv``.

    Attributes
    ----------
    levels : (n_levels,) float64 ndarray
        Probability levels p.
    quantiles : (n_levels, n_points) float64 ndarray
        AMV (or AMV+ when iterated) p-quantile of every output point, output units.
    mv_quantiles : (n_levels, n_points) float64 ndarray
        Mean-value first-order estimates of the same quantiles.
    importance_factors : (n_points, n_inputs) float64 ndarray
        Squared direction cosines of the mean-value gradient, rows sum to 1
        (0 where the gradient vanishes).
    y_mean : (n_points,) float64 ndarray
        Output at the input means (the deterministic trial).
    u_mean : (n_inputs,) float64 ndarray
        The means in standard normal space.
    gradient_u : (n_points, n_inputs) float64 ndarray
        Mean-value gradient in u-space, output units per SD.
    mpp_u : (n_levels, n_points, n_inputs) float64 ndarray
        Final most probable points in u-space.
    mpp_x : (n_levels, n_points, n_inputs) float64 ndarray
        The same in physical space.
    iterations : (n_levels, n_points) int64 ndarray
        AMV+ iterations done (0 for AMV).
    converged : (n_levels, n_points) bool ndarray
        AMV+ convergence (True for AMV).
    n_trials : int
        Model trials used (rows passed to the model).
    trials_x : (n_trials, n_inputs) float64 ndarray
        Every trial's physical inputs, in evaluation order.
    trials_y : (n_trials, n_points) float64 ndarray
        Their outputs.
    perturbation_sd : float
    """

    levels: np.ndarray
    quantiles: np.ndarray
    mv_quantiles: np.ndarray
    importance_factors: np.ndarray
    y_mean: np.ndarray
    u_mean: np.ndarray
    gradient_u: np.ndarray
    mpp_u: np.ndarray
    mpp_x: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    n_trials: int
    trials_x: np.ndarray
    trials_y: np.ndarray
    perturbation_sd: float


def _call(model: Model, evaluate, x: np.ndarray, n_points: int | None) -> np.ndarray:
    y = model(x) if evaluate is None else evaluate(model, x)
    y = np.asarray(y, dtype=np.float64)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != x.shape[0]:
        raise ValueError(f"model must return (n_trials, n_points) or (n_trials,) outputs for "
                         f"{x.shape[0]} trials, got shape {y.shape}")
    if n_points is not None and y.shape[1] != n_points:
        raise ValueError(f"model returned {y.shape[1]} output points, expected {n_points}")
    return np.ascontiguousarray(y)


def _direction(grad: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(grad, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0, grad / np.where(norm > 0, norm, 1.0), 0.0)


def amv(
    model: Model,
    inputs: InputSet,
    *,
    levels: Sequence[float] = (0.05, 0.95),
    perturbation_sd: float = 0.1,
    amv_plus_iterations: int = 0,
    tolerance: float = 1e-3,
    mpp_update: str = "hmv",
    evaluate: Callable[[Model, np.ndarray], np.ndarray] | None = None,
) -> AMVResult:
    """AMV quantiles of every output point.

    Parameters
    ----------
    model : callable
        ``model(x) -> y``: x (n_trials, n_inputs) float64 physical inputs,
        y (n_trials, n_points) or (n_trials,) outputs.
    inputs : InputSet
        Independent random inputs.
    levels : sequence of float
        Probability levels in (0, 1).
    perturbation_sd : float
        Forward-difference step, in standard deviations (u units), > 0.
    amv_plus_iterations : int
        Maximum AMV+ re-linearisations per point and level (0 = plain AMV).
    tolerance : float
        AMV+ stops when the quantile changes by less than
        ``tolerance * |g_j|`` (the first-order output SD).
    mpp_update : {"hmv", "amv+"}
        AMV+ step: ``"amv+"`` always ``u = beta n_k`` (Wu 1990);
        ``"hmv"`` switches to the conjugate step where the response is
        concave (Youn, Choi & Du 2003), which converges where plain AMV+
        oscillates.
    evaluate : callable, optional
        ``evaluate(model, x) -> y`` used instead of ``model(x)`` for every
        batch (e.g. a study runner with a result store and workers).

    Returns
    -------
    AMVResult
    """
    if not isinstance(inputs, InputSet):
        raise TypeError(f"inputs must be an InputSet, got {type(inputs).__name__}")
    lv = np.asarray(levels, dtype=np.float64)
    if lv.ndim != 1 or lv.size == 0 or np.any((lv <= 0) | (lv >= 1)):
        raise ValueError(f"levels must be a non-empty list of probabilities in (0, 1), got {levels}")
    if not perturbation_sd > 0:
        raise ValueError(f"perturbation_sd must be > 0, got {perturbation_sd}")
    if int(amv_plus_iterations) != amv_plus_iterations or amv_plus_iterations < 0:
        raise ValueError(f"amv_plus_iterations must be a non-negative integer, got {amv_plus_iterations}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0, got {tolerance}")
    if mpp_update not in ("hmv", "amv+"):
        raise ValueError(f"mpp_update must be 'hmv' or 'amv+', got {mpp_update!r}")

    n = len(inputs)
    h = float(perturbation_sd)
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []

    def run(x: np.ndarray, n_points: int | None) -> np.ndarray:
        y = _call(model, evaluate, x, n_points)
        xs.append(x)
        ys.append(y)
        return y

    # 1. mean trial + one forward perturbation per input (shared by all points).
    x_mean = inputs.means
    u0 = inputs.to_standard(x_mean)
    u_grad = np.repeat(u0[None, :], n + 1, axis=0)
    u_grad[1:] += h * np.eye(n)
    x_grad = inputs.from_standard(u_grad)
    x_grad[0] = x_mean  # exact means, not a round trip
    y_grad = run(x_grad, None)
    n_points = y_grad.shape[1]
    y0 = y_grad[0]
    grad = ((y_grad[1:] - y0) / h).T  # (n_points, n)
    alpha = _direction(grad)
    gnorm = np.linalg.norm(grad, axis=1)
    beta = ndtri(lv)  # (n_levels,)
    n_levels = lv.size

    mv_q = (y0 - grad @ u0)[None, :] + beta[:, None] * gnorm[None, :]
    # 2-3. MPP of the linear model per level and point, one true trial each.
    mpp_u = beta[:, None, None] * alpha[None, :, :]  # (n_levels, n_points, n)
    flat_u = mpp_u.reshape(-1, n)
    y_mpp = run(inputs.from_standard(flat_u), n_points)
    # Trial (l, j) is row l * n_points + j; only its own point j is used.
    rows = np.arange(n_levels * n_points)
    quant = y_mpp[rows, np.tile(np.arange(n_points), n_levels)].reshape(n_levels, n_points)

    iterations = np.zeros((n_levels, n_points), dtype=np.int64)
    converged = np.ones((n_levels, n_points), dtype=bool)
    if amv_plus_iterations > 0:
        pairs = [(li, j) for li in range(n_levels) for j in range(n_points) if gnorm[j] > 0]
        for li, j in pairs:
            converged[li, j] = False
        history = {pair: [alpha[pair[1]]] for pair in pairs}  # unit gradients n_0, n_1, ...
        active = list(pairs)
        for _ in range(int(amv_plus_iterations)):
            if not active:
                break
            m = len(active)
            base = np.array([mpp_u[li, j] for li, j in active])  # (m, n)
            # Re-linearise at the current MPPs: n forward perturbations each.
            pert = base[:, None, :] + h * np.eye(n)[None, :, :]
            y_pert = run(inputs.from_standard(pert.reshape(-1, n)), n_points).reshape(m, n, n_points)
            new_u = np.empty((m, n))
            for a, (li, j) in enumerate(active):
                grad_k = (y_pert[a, :, j] - quant[li, j]) / h
                hist = history[(li, j)]
                hist.append(_direction(grad_k))
                step_dir = hist[-1]
                if mpp_update == "hmv" and len(hist) >= 3:
                    zeta = float(np.dot(hist[-1] - hist[-2], hist[-2] - hist[-3]))
                    if zeta <= 0.0:  # concave: conjugate mean value step
                        step_dir = _direction(hist[-1] + hist[-2] + hist[-3])
                new_u[a] = beta[li] * step_dir
            y_all = run(inputs.from_standard(new_u), n_points)
            still = []
            for a, (li, j) in enumerate(active):
                y_new = y_all[a, j]
                change = abs(y_new - quant[li, j])
                mpp_u[li, j] = new_u[a]
                quant[li, j] = y_new
                iterations[li, j] += 1
                if change <= tolerance * gnorm[j]:
                    converged[li, j] = True
                else:
                    still.append((li, j))
            active = still

    trials_x = np.concatenate(xs, axis=0)
    trials_y = np.concatenate(ys, axis=0)
    return AMVResult(
        levels=lv,
        quantiles=quant,
        mv_quantiles=mv_q,
        importance_factors=alpha ** 2,
        y_mean=y0.copy(),
        u_mean=u0,
        gradient_u=grad,
        mpp_u=mpp_u,
        mpp_x=inputs.from_standard(mpp_u.reshape(-1, n)).reshape(mpp_u.shape),
        iterations=iterations,
        converged=converged,
        n_trials=trials_x.shape[0],
        trials_x=trials_x,
        trials_y=trials_y,
        perturbation_sd=h,
    )
