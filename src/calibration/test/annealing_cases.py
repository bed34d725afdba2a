"""Analytic cost functions shared by the calibration tests."""

import numpy as np

# Judge, Hill, Griffiths, Luetkepohl & Lee (1985), pp. 956-7, the test problem of
# Goffe, Ferrier & Rogers (1994): y = b1 + b2 x2 + b2^2 x3 + e, 20 observations.
JUDGE_Y = np.array([4.284, 4.149, 3.877, 0.533, 2.211, 2.389, 2.145, 3.231, 1.998, 1.379,
                    2.106, 1.428, 1.011, 2.179, 2.858, 1.388, 1.651, 1.593, 1.046, 2.152])
JUDGE_X2 = np.array([.286, .973, .384, .276, .973, .543, .957, .948, .543, .797,
                     .936, .889, .006, .828, .399, .617, .939, .784, .072, .889])
JUDGE_X3 = np.array([.645, .585, .310, .058, .455, .779, .259, .202, .028, .099,
                     .142, .296, .175, .180, .842, .039, .103, .620, .158, .704])


def judge(b):
    """Sum of squared residuals of Judge's model; global minimum 16.0817 at (0.865, 1.236)."""
    r = b[0] + b[1] * JUDGE_X2 + b[1] ** 2 * JUDGE_X3 - JUDGE_Y
    return float(r @ r)


CORANA_D = np.array([1.0, 1000.0, 10.0, 100.0])


def corana(x):
    """Corana et al. (1987) 4-D step function: about 1e20 local minima on plateaus, f = 0 near 0.

    Cubes of half-width 0.05 around the grid points z (spacing 0.2) are flat
    at 0.15 d (z - 0.05 sgn z)^2, below the paraboloid d x^2 elsewhere.
    """
    z = np.floor(np.abs(x / 0.2) + 0.49999) * np.sign(x) * 0.2
    near = np.abs(x - z) < 0.05
    return float(np.sum(np.where(near, 0.15 * CORANA_D * (z - 0.05 * np.sign(z)) ** 2, CORANA_D * x * x)))


def quadratic(x):
    """Ill-scaled convex quadratic, minimum 0 at x = 1."""
    w = np.arange(1.0, x.shape[0] + 1.0)
    return float(np.sum(w * (x - 1.0) ** 2))
