"""Tests of probabilistic.core.distributions."""

import math

import numpy as np
import pytest
import yaml
from scipy import stats
from scipy.special import ndtri

from probabilistic.core.distributions import (InputSet, LogNormal, Normal, StudyInput, TruncatedNormal,
                                              Uniform, load_inputs, parse_inputs)

LN = LogNormal(mean=5000.0, sd=1500.0)
TN = TruncatedNormal(mu=0.10, sigma=0.033, lower=0.05, upper=1.0)
CASES = [
    (Normal(0.02, 0.02), stats.norm(0.02, 0.02)),
    (LN, stats.lognorm(s=LN.sigma_log, scale=math.exp(LN.mu_log))),
    (Uniform(-0.001, 0.003), stats.uniform(-0.001, 0.004)),
    (TN, stats.truncnorm((0.05 - 0.10) / 0.033, (1.0 - 0.10) / 0.033, loc=0.10, scale=0.033)),
]


@pytest.mark.parametrize("dist, ref", CASES, ids=lambda c: type(c).__name__)
def test_cdf_ppf_pdf_mean_sd_match_scipy(dist, ref):
    p = np.linspace(0.001, 0.999, 41)
    x = ref.ppf(p)
    np.testing.assert_allclose(dist.ppf(p), x, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(dist.cdf(x), p, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(dist.pdf(x), ref.pdf(x), rtol=1e-8)
    assert dist.mean == pytest.approx(ref.mean(), rel=1e-10)
    assert dist.sd == pytest.approx(ref.std(), rel=1e-8)


@pytest.mark.parametrize("dist, ref", CASES, ids=lambda c: type(c).__name__)
def test_standard_normal_transform_round_trip(dist, ref):
    u = np.linspace(-5.0, 5.0, 101)
    x = dist.from_standard(u)
    np.testing.assert_allclose(dist.to_standard(x), u, atol=1e-7)
    # u = Phi^-1(F(x)) exactly as defined.
    p = np.linspace(0.01, 0.99, 9)
    np.testing.assert_allclose(dist.to_standard(dist.ppf(p)), ndtri(p), atol=1e-9)


def test_lognormal_from_log_params():
    d = LogNormal.from_log_params(1.2, 0.4)
    assert d.mu_log == pytest.approx(1.2) and d.sigma_log == pytest.approx(0.4)


def test_input_set_maps_columns():
    s = InputSet((StudyInput("a", Normal(1.0, 2.0)), StudyInput("b", Uniform(0.0, 1.0))))
    u = np.array([[0.0, 0.0], [1.0, -1.0]])
    x = s.from_standard(u)
    np.testing.assert_allclose(x, [[1.0, 0.5], [3.0, stats.norm.cdf(-1.0)]])
    np.testing.assert_allclose(s.to_standard(x), u, atol=1e-12)
    np.testing.assert_allclose(s.means, [1.0, 0.5])
    with pytest.raises(ValueError, match="n_inputs = 2"):
        s.from_standard(np.zeros((3, 3)))


SPEC = {"inputs": [
    {"name": "acl_strain", "distribution": "normal", "mean": 0.02, "sd": 0.02},
    {"name": "acl_k_n_per_strain", "distribution": "lognormal", "mean": 5000, "sd": 1500},
    {"name": "vmo_share", "distribution": "truncated_normal", "mu": 0.1, "sigma": 0.033, "lower": 0.0},
    {"name": "offset_m", "distribution": "uniform", "lower": -0.001, "upper": 0.001},
]}


def test_parse_and_load_spec(tmp_path):
    s = parse_inputs(SPEC)
    assert s.names == ("acl_strain", "acl_k_n_per_strain", "vmo_share", "offset_m")
    assert s.inputs[2].distribution == TruncatedNormal(0.1, 0.033, 0.0, math.inf)
    path = tmp_path / "inputs.yaml"
    path.write_text(yaml.safe_dump(SPEC))
    assert load_inputs(path) == s


@pytest.mark.parametrize("index, change, match", [
    (0, {"sd": -1.0}, r"inputs\[0\] \('acl_strain'\): normal: sd must be > 0"),
    (1, {"sd": "big"}, r"inputs\[1\] \('acl_k_n_per_strain'\): field 'sd' must be a number"),
    (0, {"distribution": "gamma"}, r"inputs\[0\] \('acl_strain'\): 'distribution' must be one of"),
    (3, {"mean": 0.0}, r"inputs\[3\] \('offset_m'\): unknown key\(s\) \['mean'\]"),
    (3, {"upper": -0.002}, r"uniform: upper must be > lower"),
    (1, {"name": "acl_strain"}, r"duplicate input name"),
])
def test_bad_spec_names_entry_and_field(index, change, match):
    spec = {"inputs": [dict(e) for e in SPEC["inputs"]]}
    spec["inputs"][index].update(change)
    with pytest.raises(ValueError, match=match):
        parse_inputs(spec)


def test_missing_field():
    with pytest.raises(ValueError, match=r"inputs\[0\] \('a'\): missing field 'sd'"):
        parse_inputs([{"name": "a", "distribution": "normal", "mean": 1.0}])
