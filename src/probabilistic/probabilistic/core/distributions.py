"""Input distributions of a probabilistic study and their map to standard normal space.

Each distribution is a frozen dataclass with ``cdf``, ``ppf``, ``pdf`` and
the transform to and from standard normal space for independent inputs,
``u = Phi^-1(F(x))`` and ``x = F^-1(Phi(u))`` (the Rosenblatt transform, which
for independent inputs equals Nataf's). Values are in each input's own unit;
arrays of any shape, float64.

Spec form (dict or YAML)::

    inputs:
      - {name: acl_strain, distribution: normal, mean: 0.02, sd: 0.02}
      - {name: acl_stiffness_n_per_strain, distribution: lognormal, mean: 5000, sd: 1500}
      - {name: vmo_share, distribution: truncated_normal, mu: 0.10, sigma: 0.033, lower: 0, upper: 1}
      - {name: offset_m, distribution: uniform, lower: -0.001, upper: 0.001}

``mu``/``sigma`` of the truncated normal are those of the parent normal; its
own mean and SD are properties.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union

import numpy as np
from scipy.special import ndtr, ndtri

__all__ = [
    "InputSet",
    "LogNormal",
    "Normal",
    "StudyInput",
    "TruncatedNormal",
    "Uniform",
    "load_inputs",
    "parse_inputs",
]

#: Probabilities are clipped to [P_TINY, 1 - P_TINY] before Phi^-1 so that
#: transforms of points at or beyond a bounded support stay finite (|u| <= 8.2).
P_TINY = 1e-16


def _clip_p(p: np.ndarray) -> np.ndarray:
    return np.clip(p, P_TINY, 1.0 - P_TINY)


def _phi(u: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * u * u) / math.sqrt(2.0 * math.pi)


@dataclass(frozen=True)
class Normal:
    """Normal distribution, ``mean`` and ``sd`` in the input's unit."""

    mean: float
    sd: float

    def __post_init__(self):
        _check_finite(self, "mean", "sd")
        if not self.sd > 0:
            raise ValueError(f"normal: sd must be > 0, got {self.sd}")

    def cdf(self, x):
        return ndtr((np.asarray(x, dtype=np.float64) - self.mean) / self.sd)

    def ppf(self, p):
        return self.mean + self.sd * ndtri(np.asarray(p, dtype=np.float64))

    def pdf(self, x):
        return _phi((np.asarray(x, dtype=np.float64) - self.mean) / self.sd) / self.sd

    def to_standard(self, x):
        return (np.asarray(x, dtype=np.float64) - self.mean) / self.sd

    def from_standard(self, u):
        return self.mean + self.sd * np.asarray(u, dtype=np.float64)


@dataclass(frozen=True)
class LogNormal:
    """Lognormal distribution given by its own ``mean`` and ``sd`` (both > 0).

    ``log x`` is normal with ``mu_log`` and ``sigma_log``:
    ``sigma_log^2 = log(1 + (sd/mean)^2)``, ``mu_log = log(mean) - sigma_log^2 / 2``.
    """

    mean: float
    sd: float

    def __post_init__(self):
        _check_finite(self, "mean", "sd")
        if not (self.mean > 0 and self.sd > 0):
            raise ValueError(f"lognormal: mean and sd must be > 0, got mean={self.mean}, sd={self.sd}")

    @classmethod
    def from_log_params(cls, mu_log: float, sigma_log: float) -> "LogNormal":
        """From the mean and SD of ``log x``."""
        mean = math.exp(mu_log + 0.5 * sigma_log ** 2)
        return cls(mean=mean, sd=mean * math.sqrt(math.expm1(sigma_log ** 2)))

    @property
    def sigma_log(self) -> float:
        return math.sqrt(math.log1p((self.sd / self.mean) ** 2))

    @property
    def mu_log(self) -> float:
        return math.log(self.mean) - 0.5 * self.sigma_log ** 2

    def cdf(self, x):
        x = np.asarray(x, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(x > 0, ndtr((np.log(np.where(x > 0, x, 1.0)) - self.mu_log) / self.sigma_log), 0.0)

    def ppf(self, p):
        return np.exp(self.mu_log + self.sigma_log * ndtri(np.asarray(p, dtype=np.float64)))

    def pdf(self, x):
        x = np.asarray(x, dtype=np.float64)
        safe = np.where(x > 0, x, 1.0)
        z = (np.log(safe) - self.mu_log) / self.sigma_log
        return np.where(x > 0, _phi(z) / (safe * self.sigma_log), 0.0)

    def to_standard(self, x):
        x = np.asarray(x, dtype=np.float64)
        if np.any(x <= 0):
            raise ValueError("lognormal: values must be > 0 to map to standard normal space")
        return (np.log(x) - self.mu_log) / self.sigma_log

    def from_standard(self, u):
        return np.exp(self.mu_log + self.sigma_log * np.asarray(u, dtype=np.float64))


@dataclass(frozen=True)
class Uniform:
    """Uniform distribution on ``[lower, upper]``."""

    lower: float
    upper: float

    def __post_init__(self):
        _check_finite(self, "lower", "upper")
        if not self.upper > self.lower:
            raise ValueError(f"uniform: upper must be > lower, got [{self.lower}, {self.upper}]")

    @property
    def mean(self) -> float:
        return 0.5 * (self.lower + self.upper)

    @property
    def sd(self) -> float:
        return (self.upper - self.lower) / math.sqrt(12.0)

    def cdf(self, x):
        return np.clip((np.asarray(x, dtype=np.float64) - self.lower) / (self.upper - self.lower), 0.0, 1.0)

    def ppf(self, p):
        return self.lower + (self.upper - self.lower) * np.asarray(p, dtype=np.float64)

    def pdf(self, x):
        x = np.asarray(x, dtype=np.float64)
        return np.where((x >= self.lower) & (x <= self.upper), 1.0 / (self.upper - self.lower), 0.0)

    def to_standard(self, x):
        return ndtri(_clip_p(self.cdf(x)))

    def from_standard(self, u):
        return self.ppf(ndtr(np.asarray(u, dtype=np.float64)))


@dataclass(frozen=True)
class TruncatedNormal:
    """Normal(``mu``, ``sigma``) truncated to ``[lower, upper]`` (either may be +/-inf)."""

    mu: float
    sigma: float
    lower: float = -math.inf
    upper: float = math.inf

    def __post_init__(self):
        _check_finite(self, "mu", "sigma")
        if not self.sigma > 0:
            raise ValueError(f"truncated_normal: sigma must be > 0, got {self.sigma}")
        if not self.upper > self.lower:
            raise ValueError(f"truncated_normal: upper must be > lower, got [{self.lower}, {self.upper}]")
        if not self._mass > 1e-12:
            raise ValueError("truncated_normal: [lower, upper] holds no probability mass of the parent normal")

    @property
    def _a(self) -> float:
        return (self.lower - self.mu) / self.sigma

    @property
    def _b(self) -> float:
        return (self.upper - self.mu) / self.sigma

    @property
    def _mass(self) -> float:
        return float(ndtr(self._b) - ndtr(self._a))

    @property
    def mean(self) -> float:
        a, b = self._a, self._b
        pa = 0.0 if math.isinf(a) else float(_phi(np.float64(a)))
        pb = 0.0 if math.isinf(b) else float(_phi(np.float64(b)))
        return self.mu + self.sigma * (pa - pb) / self._mass

    @property
    def sd(self) -> float:
        a, b = self._a, self._b
        pa = 0.0 if math.isinf(a) else float(_phi(np.float64(a)))
        pb = 0.0 if math.isinf(b) else float(_phi(np.float64(b)))
        apa = 0.0 if math.isinf(a) else a * pa
        bpb = 0.0 if math.isinf(b) else b * pb
        z = self._mass
        var = 1.0 + (apa - bpb) / z - ((pa - pb) / z) ** 2
        return self.sigma * math.sqrt(var)

    def cdf(self, x):
        x = np.asarray(x, dtype=np.float64)
        p = (ndtr((x - self.mu) / self.sigma) - ndtr(self._a)) / self._mass
        return np.clip(p, 0.0, 1.0)

    def ppf(self, p):
        p = np.asarray(p, dtype=np.float64)
        q = ndtr(self._a) + p * self._mass
        return np.clip(self.mu + self.sigma * ndtri(q), self.lower, self.upper)

    def pdf(self, x):
        x = np.asarray(x, dtype=np.float64)
        inside = (x >= self.lower) & (x <= self.upper)
        return np.where(inside, _phi((x - self.mu) / self.sigma) / (self.sigma * self._mass), 0.0)

    def to_standard(self, x):
        return ndtri(_clip_p(self.cdf(x)))

    def from_standard(self, u):
        return self.ppf(ndtr(np.asarray(u, dtype=np.float64)))


Distribution = Union[Normal, LogNormal, Uniform, TruncatedNormal]


def _check_finite(obj: Any, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise TypeError(f"{type(obj).__name__}: {name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{type(obj).__name__}: {name} must be finite, got {value}")


@dataclass(frozen=True)
class StudyInput:
    """A named random input."""

    name: str
    distribution: Distribution


@dataclass(frozen=True)
class InputSet:
    """Ordered independent random inputs; column k of every sample array is ``inputs[k]``.

    Attributes
    ----------
    inputs : tuple of StudyInput
    """

    inputs: tuple[StudyInput, ...]

    def __post_init__(self):
        names = [i.name for i in self.inputs]
        if not names:
            raise ValueError("an input set needs at least one input")
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate input name(s) {sorted({n for n in names if names.count(n) > 1})}")

    def __len__(self) -> int:
        return len(self.inputs)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(i.name for i in self.inputs)

    @property
    def means(self) -> np.ndarray:
        """(n_inputs,) float64, mean of every input."""
        return np.array([i.distribution.mean for i in self.inputs], dtype=np.float64)

    @property
    def sds(self) -> np.ndarray:
        """(n_inputs,) float64, standard deviation of every input."""
        return np.array([i.distribution.sd for i in self.inputs], dtype=np.float64)

    def _check(self, a: Any, what: str) -> np.ndarray:
        arr = np.ascontiguousarray(a, dtype=np.float64)
        if arr.ndim not in (1, 2) or arr.shape[-1] != len(self.inputs):
            raise ValueError(f"{what} must have shape (n_inputs,) or (n_trials, n_inputs) with "
                             f"n_inputs = {len(self.inputs)}, got {arr.shape}")
        return arr

    def from_standard(self, u: Any) -> np.ndarray:
        """Physical-space inputs from standard normal ones.

        Parameters
        ----------
        u : (n_trials, n_inputs) or (n_inputs,) array_like of float

        Returns
        -------
        x : ndarray of the same shape, float64, each column in its input's unit
        """
        u = self._check(u, "u")
        out = np.empty_like(u)
        for k, inp in enumerate(self.inputs):
            out[..., k] = inp.distribution.from_standard(u[..., k])
        return out

    def to_standard(self, x: Any) -> np.ndarray:
        """Standard normal inputs from physical ones (inverse of ``from_standard``)."""
        x = self._check(x, "x")
        out = np.empty_like(x)
        for k, inp in enumerate(self.inputs):
            out[..., k] = inp.distribution.to_standard(x[..., k])
        return out


_FIELDS = {
    "normal": (Normal, ("mean", "sd")),
    "lognormal": (LogNormal, ("mean", "sd")),
    "uniform": (Uniform, ("lower", "upper")),
    "truncated_normal": (TruncatedNormal, ("mu", "sigma", "lower", "upper")),
}
_OPTIONAL = {"truncated_normal": {"lower", "upper"}}


def parse_inputs(spec: Mapping | Sequence, *, source: str = "inputs") -> InputSet:
    """Build an ``InputSet`` from a spec (a list of input dicts, or ``{"inputs": [...]}``).

    Raises
    ------
    ValueError
        Naming the entry and field, e.g. ``inputs[3] ('lcl_strain'): field 'sd' must be > 0``.
    """
    if isinstance(spec, Mapping):
        if set(spec) != {"inputs"}:
            raise ValueError(f"{source}: expected a mapping with the single key 'inputs', got keys {sorted(spec)}")
        spec = spec["inputs"]
    if not isinstance(spec, Sequence) or isinstance(spec, str) or not spec:
        raise ValueError(f"{source}: inputs must be a non-empty list")
    out = []
    for k, entry in enumerate(spec):
        where = f"{source}[{k}]"
        if not isinstance(entry, Mapping):
            raise ValueError(f"{where}: must be a mapping")
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}: 'name' must be a non-empty string")
        where = f"{source}[{k}] ('{name}')"
        kind = entry.get("distribution")
        if kind not in _FIELDS:
            raise ValueError(f"{where}: 'distribution' must be one of {sorted(_FIELDS)}, got {kind!r}")
        cls, fields = _FIELDS[kind]
        optional = _OPTIONAL.get(kind, set())
        unknown = set(entry) - {"name", "distribution", *fields}
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)} for a {kind} input; "
                             f"expected {list(fields)}")
        kwargs = {}
        for f in fields:
            if f not in entry:
                if f in optional:
                    continue
                raise ValueError(f"{where}: missing field '{f}' of a {kind} input")
            value = entry[f]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{where}: field '{f}' must be a number, got {value!r}")
            kwargs[f] = float(value)
        try:
            dist = cls(**kwargs)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{where}: {exc}") from exc
        out.append(StudyInput(name, dist))
    try:
        return InputSet(tuple(out))
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from exc


def load_inputs(path: str | os.PathLike) -> InputSet:
    """Read an input spec from a YAML file."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from exc
    return parse_inputs(data, source=str(path))
