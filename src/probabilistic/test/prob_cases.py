"""Analytic models shared by the probabilistic tests (module level so process pools can pickle them)."""

import os
from pathlib import Path

import numpy as np

from probabilistic.core.distributions import InputSet, Normal, StudyInput

LINEAR_A = np.array([[1.0, -2.0, 0.5],
                     [0.3, 0.0, 4.0],
                     [-1.5, 1.0, 1.0]])  # (n_inputs, n_points)
LINEAR_B = np.array([10.0, -3.0, 0.0])


def normal_inputs():
    return InputSet((StudyInput("a_strain", Normal(0.02, 0.02)),
                     StudyInput("b_m", Normal(0.001, 0.001)),
                     StudyInput("k_n_per_strain", Normal(3000.0, 900.0))))


def linear_model(x):
    """Curve output: (n, 3) inputs -> (n, 3) points, y = B + x_scaled @ A."""
    z = (x - np.array([0.02, 0.001, 3000.0])) / np.array([0.02, 0.001, 900.0])
    return LINEAR_B + z @ LINEAR_A


def mild_model(x):
    """Mildly nonlinear scalar response in standard units (1 point)."""
    z = (x - np.array([0.02, 0.001, 3000.0])) / np.array([0.02, 0.001, 900.0])
    return (2.0 * z[:, 0] + z[:, 1] - 0.5 * z[:, 2] + 0.15 * z[:, 0] ** 2 + 0.1 * z[:, 0] * z[:, 1])[:, None]


def failing_model(x):
    """Fails for every trial whose first input exceeds its mean + 1 SD."""
    if np.any(x[:, 0] > 0.04):
        raise RuntimeError("solver diverged")
    return linear_model(x)


class CountingModel:
    """Wraps a model; counts calls per trial in marker files (works across processes).

    With ``fail_first=True`` the first attempt at every trial raises.
    """

    def __init__(self, directory, model=linear_model, fail_first=False):
        self.directory = str(directory)
        self.model = model
        self.fail_first = fail_first

    def _marker(self, x):
        return Path(self.directory) / (np.ascontiguousarray(x, dtype="<f8").tobytes().hex()[:64])

    def __call__(self, x):
        marker = self._marker(x)
        first = not marker.exists()
        with open(marker, "a") as handle:
            handle.write(f"{os.getpid()}\n")
        if self.fail_first and first:
            raise RuntimeError("transient failure")
        return self.model(x)

    def calls(self, x):
        marker = self._marker(x)
        return len(marker.read_text().splitlines()) if marker.exists() else 0
