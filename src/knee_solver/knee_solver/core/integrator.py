"""Explicit central-difference integration, stable increment, mass scaling, relaxation.

Scheme (METHODS 5, the Abaqus/Explicit form)
--------------------------------------------
::

    a_n         = M^-1 (P_n - I_n)
    v_{n+1/2}   = v_{n-1/2} + (dt_new + dt_old) / 2 * a_n
    u_{n+1}     = u_n + dt_new * v_{n+1/2}

The first step uses ``dt_old = 0`` (``v_{1/2} = v_0 + dt/2 a_0``). Forces that
depend on velocity see ``v_{n-1/2}`` (the usual explicit lag). Orientations
of free bodies are integrated with their angular velocity and renormalized
(:func:`knee_solver.core.spatial.quat_integrate`).

Stability: for an undamped linear system ``dt < 2 / omega_max`` with
``omega_max^2`` the largest eigenvalue of ``M^-1 K``; with a damping ratio
``xi`` at that mode the limit is ``2 / omega_max (sqrt(1 + xi^2) - xi)``.
:func:`stable_increment` takes the stiffness and damping matrices assembled
from the stiffest elements (ligament k/l0, contact stiffness estimate,
servos, end stops) in the same generalized coordinates as ``M`` and returns
``safety`` times that limit.

Mass scaling: :func:`mass_scaling` adds a fixed diagonal mass to the
coordinates whose own frequency is too high for a target increment (inertia
only: gravity keeps acting on the physical mass) and reports it.

Quasi-static mode: dynamic relaxation, i.e. explicit steps with kinetic
damping (all velocities zeroed each time the kinetic energy passes a peak,
Cundall's method) plus optional mass-proportional viscous damping, run in
chunks until the out-of-balance force (and moment) norms and the kinetic
energy fall below tolerances; :func:`dynamic_relaxation` drives any system
that offers a chunk kernel.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from .jit import noalloc

__all__ = [
    "cd_velocity_update",
    "cd_position_update",
    "StableIncrement",
    "stable_increment",
    "MassScaling",
    "mass_scaling",
    "RelaxationResult",
    "dynamic_relaxation",
    "integrate_linear_system",
    "relax_linear_chunk",
]


@noalloc
def cd_velocity_update(v, a, dt_old_s, dt_new_s):
    """``v += (dt_old + dt_new) / 2 * a`` in place (mid-step velocities).

    Parameters
    ----------
    v : (n,) float64, in/out, velocity at n-1/2 -> n+1/2
    a : (n,) float64, acceleration at n
    dt_old_s, dt_new_s : float, s
    """
    h = 0.5 * (dt_old_s + dt_new_s)
    for i in range(v.shape[0]):
        v[i] += h * a[i]


@noalloc
def cd_position_update(u, v, dt_new_s):
    """``u += dt_new * v`` in place.

    Parameters
    ----------
    u : (n,) float64, in/out
    v : (n,) float64, velocity at n+1/2
    dt_new_s : float, s
    """
    for i in range(u.shape[0]):
        u[i] += dt_new_s * v[i]


@dataclass(frozen=True)
class StableIncrement:
    """Result of :func:`stable_increment`.

    Attributes
    ----------
    dt_s : float, s, recommended increment (safety times the limit)
    dt_critical_s : float, s, stability limit of central difference
    omega_max_rad_per_s : float, rad/s, highest natural frequency
    damping_ratio : float, damping ratio estimate at omega_max
    mode : (n,) float64, the highest mode shape (M-normalized)
    safety : float
    """

    dt_s: float
    dt_critical_s: float
    omega_max_rad_per_s: float
    damping_ratio: float
    mode: np.ndarray
    safety: float


def _check_square(name: str, A, n: int | None = None) -> np.ndarray:
    A = np.ascontiguousarray(A, dtype=np.float64)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or (n is not None and A.shape[0] != n):
        raise ValueError(f"{name}: expected a square ({n or 'n'}, {n or 'n'}) matrix, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name}: contains non-finite values")
    return 0.5 * (A + A.T)


def stable_increment(M, K, C=None, *, safety: float = 0.8) -> StableIncrement:
    """Stable central-difference increment of ``M u'' + C u' + K u = f``.

    Parameters
    ----------
    M : (n, n) float64, symmetric positive definite mass matrix
    K : (n, n) float64, symmetric positive semidefinite stiffness (tangent or bound)
    C : (n, n) float64, optional, damping matrix
    safety : float in (0, 1]

    Returns
    -------
    StableIncrement
    """
    if not 0.0 < safety <= 1.0:
        raise ValueError(f"safety: must be in (0, 1], got {safety}")
    M = _check_square("M", M)
    n = M.shape[0]
    K = _check_square("K", K, n)
    lam, vec = scipy.linalg.eigh(K, M)
    lam_max = max(float(lam[-1]), 0.0)
    mode = vec[:, -1]
    xi = 0.0
    if C is not None:
        C = _check_square("C", C, n)
        if lam_max > 0.0:
            # modal damping of the highest mode; bounded below by the largest M^-1 C rate
            c_mode = float(mode @ C @ mode)
            xi = c_mode / (2.0 * np.sqrt(lam_max))
    if lam_max <= 0.0:
        if C is None:
            return StableIncrement(np.inf, np.inf, 0.0, 0.0, mode, safety)
        c_max = float(scipy.linalg.eigh(C, M, eigvals_only=True)[-1])
        dt_crit = 2.0 / c_max if c_max > 0.0 else np.inf
        return StableIncrement(safety * dt_crit, dt_crit, 0.0, np.inf, mode, safety)
    omega = np.sqrt(lam_max)
    dt_crit = 2.0 / omega * (np.sqrt(1.0 + xi * xi) - xi)
    if C is not None:
        # a damper alone limits dt < 2 / lambda_max(M^-1 C): keep the stricter of the two
        c_max = float(scipy.linalg.eigh(C, M, eigvals_only=True)[-1])
        if c_max > 0.0:
            dt_crit = min(dt_crit, 2.0 / c_max)
    return StableIncrement(safety * dt_crit, dt_crit, float(omega), float(xi), mode, safety)


@dataclass(frozen=True)
class MassScaling:
    """Result of :func:`mass_scaling`.

    Attributes
    ----------
    added_mass : (n,) float64, diagonal added to M (kg on translations, kg m^2 on rotations)
    dt_target_s : float, s
    increment : StableIncrement of the scaled system
    iterations : int
    """

    added_mass: np.ndarray
    dt_target_s: float
    increment: StableIncrement
    iterations: int


def mass_scaling(M, K, C=None, *, dt_target_s: float, safety: float = 0.8,
                 max_iterations: int = 60) -> MassScaling:
    """Fixed diagonal mass scaling so that ``stable_increment(M + dM, K, C).dt_s >= dt_target_s``.

    Each coordinate i whose own frequency ``sqrt(rowsum|K_i| / M_ii)`` is too
    high for the target gets mass so that it is not (a Gershgorin bound);
    then the true eigenvalue is checked and the added mass of the
    coordinates active in the highest mode is raised until the target holds.

    Parameters
    ----------
    M, K : (n, n) float64; C : (n, n) float64, optional
    dt_target_s : float, s
    safety : float in (0, 1]

    Returns
    -------
    MassScaling
    """
    if not dt_target_s > 0:
        raise ValueError(f"dt_target_s: must be > 0, got {dt_target_s}")
    M = _check_square("M", M)
    n = M.shape[0]
    K = _check_square("K", K, n)
    Cm = None if C is None else _check_square("C", C, n)
    omega_allowed = 2.0 * safety / dt_target_s
    need = np.abs(K).sum(axis=1) / omega_allowed ** 2
    if Cm is not None:
        need = np.maximum(need, np.abs(Cm).sum(axis=1) * dt_target_s / (2.0 * safety))
    added = np.maximum(need - np.diag(M), 0.0)
    for it in range(max_iterations):
        inc = stable_increment(M + np.diag(added), K, Cm, safety=safety)
        if inc.dt_s >= dt_target_s * (1.0 - 1e-9):
            return MassScaling(added, dt_target_s, inc, it)
        share = inc.mode ** 2 * np.diag(M + np.diag(added))
        share /= share.max()
        grow = (dt_target_s / inc.dt_s) ** 2
        added = added + share * (grow - 1.0) * (np.diag(M) + added) * (share > 0.05)
    inc = stable_increment(M + np.diag(added), K, Cm, safety=safety)
    return MassScaling(added, dt_target_s, inc, max_iterations)


@dataclass(frozen=True)
class RelaxationResult:
    """Outcome of a quasi-static settle, in the style of scipy's OptimizeResult.

    Attributes
    ----------
    converged : bool
    residual_force_n : float, N, max out-of-balance force on free translational DOF
    residual_moment_nm : float, N m, max out-of-balance moment on free rotational DOF
    kinetic_energy_j : float, J, at the end
    iterations : int, explicit steps taken
    message : str
    """

    converged: bool
    residual_force_n: float
    residual_moment_nm: float
    kinetic_energy_j: float
    iterations: int
    message: str

    @property
    def success(self) -> bool:
        return self.converged


#: a relaxation with a stall limit of n checks stops when the best residual of its last n checks
#: is not below this fraction of the best before them
STALL_IMPROVEMENT = 0.9


def dynamic_relaxation(chunk: Callable[[int], tuple[float, float, float]], *,
                       force_tol_n: float, moment_tol_nm: float, kinetic_energy_tol_j: float,
                       max_iterations: int, check_every: int = 200,
                       stall_checks: int | None = None) -> RelaxationResult:
    """Run damped explicit chunks until static equilibrium (or give up).

    Parameters
    ----------
    chunk : callable ``chunk(n_steps) -> (kinetic_energy_j, residual_force_n, residual_moment_nm)``
        Advances the system by ``n_steps`` damped explicit steps and returns
        the state at the end of the chunk.
    force_tol_n, moment_tol_nm, kinetic_energy_tol_j : float
        Convergence: every quantity at or below its tolerance.
    max_iterations : int, explicit steps
    check_every : int, steps per chunk
    stall_checks : int, optional
        Give up early (not converged, message ``stalled ...``) once the best residual
        ``max(rf / force_tol_n, rm / moment_tol_nm)`` of the last ``stall_checks`` checks is
        not below ``STALL_IMPROVEMENT`` times the best before them: a relaxation that
        limit-cycles (residual up and down without trend) instead of creeping toward
        equilibrium. None: run to ``max_iterations``.

    Returns
    -------
    RelaxationResult
    """
    if max_iterations <= 0 or check_every <= 0:
        raise ValueError("max_iterations and check_every must be positive")
    if stall_checks is not None and stall_checks <= 0:
        raise ValueError("stall_checks must be positive")
    done = 0
    ke = rf = rm = np.inf
    history: list[float] = []
    while done < max_iterations:
        n = min(check_every, max_iterations - done)
        ke, rf, rm = chunk(n)
        done += n
        if not (np.isfinite(ke) and np.isfinite(rf) and np.isfinite(rm)):
            return RelaxationResult(False, float(rf), float(rm), float(ke), done,
                                    "diverged (non-finite state): reduce the increment")
        if rf <= force_tol_n and rm <= moment_tol_nm and ke <= kinetic_energy_tol_j:
            return RelaxationResult(True, float(rf), float(rm), float(ke), done, "converged")
        if stall_checks is not None:
            history.append(max(rf / force_tol_n, rm / moment_tol_nm))
            if len(history) > stall_checks and \
                    min(history[-stall_checks:]) > STALL_IMPROVEMENT * min(history[:-stall_checks]):
                return RelaxationResult(False, float(rf), float(rm), float(ke), done,
                                        f"stalled: residual not reduced in the last {stall_checks * check_every} "
                                        f"steps")
    return RelaxationResult(False, float(rf), float(rm), float(ke), done,
                            f"not converged in {max_iterations} steps")


@njit(cache=True)
def integrate_linear_system(M, K, C, f, u0, v0, dt_s, n_steps, u_out, v_half_out):
    """Central difference for ``M u'' + C u' + K u = f`` (constant matrices).

    The reference problem of the integrator tests and the template of the
    knee kernel's update order.

    Parameters
    ----------
    M, K, C : (n, n) float64
    f : (n,) float64
    u0, v0 : (n,) float64, state at t = 0
    dt_s : float, s
    n_steps : int
    u_out : (n_steps + 1, n) float64, out, u_0 .. u_N
    v_half_out : (n_steps, n) float64, out, v_{1/2} .. v_{N-1/2}
    """
    Minv = np.linalg.inv(M)
    u = u0.copy()
    v = v0.copy()
    u_out[0] = u
    dt_old = 0.0
    for k in range(n_steps):
        a = Minv @ (f - K @ u - C @ v)
        cd_velocity_update(v, a, dt_old, dt_s)
        cd_position_update(u, v, dt_s)
        dt_old = dt_s
        u_out[k + 1] = u
        v_half_out[k] = v


@njit(cache=True)
def relax_linear_chunk(M, K, f, u, v, state, dt_s, n_steps, viscous_rate_per_s, force_index, moment_index):
    """Dynamic-relaxation chunk for a linear system (kinetic + viscous damping).

    Parameters
    ----------
    M, K : (n, n) float64; f : (n,) float64
    u, v : (n,) float64, in/out
    state : (2,) float64, in/out: previous kinetic energy, dt_old
    dt_s : float, s
    n_steps : int
    viscous_rate_per_s : float, 1/s, mass-proportional damping (0 for kinetic damping only)
    force_index, moment_index : (k,) int64, coordinates reported as forces / moments

    Returns
    -------
    kinetic_energy_j, residual_force_n, residual_moment_nm : float
    """
    Minv = np.linalg.inv(M)
    r = f - K @ u
    for _ in range(n_steps):
        r = f - K @ u
        a = Minv @ r - viscous_rate_per_s * v
        cd_velocity_update(v, a, state[1], dt_s)
        state[1] = dt_s
        ke = 0.5 * v @ (M @ v)
        if ke < state[0]:
            # past a kinetic-energy peak: stop, and restart with a half step
            v[:] = 0.0
            ke = 0.0
            state[1] = 0.0
        state[0] = ke
        cd_position_update(u, v, dt_s)
    r = f - K @ u
    rf = 0.0
    for i in force_index:
        rf = max(rf, abs(r[i]))
    rm = 0.0
    for i in moment_index:
        rm = max(rm, abs(r[i]))
    return 0.5 * v @ (M @ v), rf, rm
