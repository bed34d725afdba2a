"""Tests of calibration.core.calibrate (the dual-phase driver)."""

import json

import numpy as np
import pytest
import yaml

from calibration.core.calibrate import calibrate, load_config, parse_config

TARGET = {"a_strain": 0.03, "b_strain": -0.01, "k_n_per_strain": 2500.0}


def config(**phase_overrides):
    return {
        "seed": 3,
        "variables": [
            {"name": "a_strain", "initial": 0.0, "lower": -0.05, "upper": 0.08, "phases": ["I", "II"]},
            {"name": "b_strain", "initial": 0.02, "lower": -0.05, "upper": 0.08, "phases": ["I", "II"]},
            {"name": "k_n_per_strain", "initial": 1500.0, "lower": 1000.0, "upper": 4000.0, "phases": ["I"]},
        ],
        "phases": [
            {"name": "I", "T0": 1.0, "rt": 0.5, "eps": 1e-8, "max_evals": 20000, **phase_overrides},
            {"name": "II", "T0": 0.01, "rt": 0.5, "eps": 1e-10, "max_evals": 20000},
        ],
    }


def cost_spring(v):
    """Phase I stand-in: squared relative errors against TARGET."""
    return ((v["a_strain"] - 0.03) / 0.01) ** 2 + ((v["b_strain"] + 0.01) / 0.01) ** 2 + (
        (v["k_n_per_strain"] - 2500.0) / 500.0) ** 2


def cost_fibre(v):
    """Phase II stand-in: a slightly shifted optimum in the strains, depends on the fixed stiffness."""
    shift = (v["k_n_per_strain"] - 2500.0) * 1e-6
    return ((v["a_strain"] - 0.032 - shift) / 0.01) ** 2 + ((v["b_strain"] + 0.009) / 0.01) ** 2


def test_dual_phase_phase_two_starts_from_phase_one(tmp_path):
    seen = []

    def progress(name, state):
        seen.append((name, state.fun_best))

    report = tmp_path / "out" / "report.json"
    res = calibrate(config(), {"I": cost_spring, "II": cost_fibre}, revision="abc123",
                    report_path=report, progress=progress)
    assert res.success, res.message
    p1, p2 = res.phases
    assert p1.variables == ("a_strain", "b_strain", "k_n_per_strain")
    assert p2.variables == ("a_strain", "b_strain")
    assert p2.start == p1.values
    # Phase II leaves phase-I-only variables untouched.
    assert p2.values["k_n_per_strain"] == p1.values["k_n_per_strain"]
    assert p1.values["k_n_per_strain"] == pytest.approx(2500.0, abs=5.0)
    shift = (p1.values["k_n_per_strain"] - 2500.0) * 1e-6
    assert res.x["a_strain"] == pytest.approx(0.032 + shift, abs=2e-5)
    assert res.x["b_strain"] == pytest.approx(-0.009, abs=2e-5)
    assert res.fun == pytest.approx(cost_fibre(res.x))
    # Progress reports the best cost per phase, never increasing within a phase.
    for name in ("I", "II"):
        best = [f for n, f in seen if n == name]
        assert best and all(b <= a for a, b in zip(best, best[1:]))
    data = json.loads(report.read_text())
    assert data["revision"] == "abc123" and data["seed"] == 3
    assert data["config"]["phases"][0]["ns"] == 20  # defaults resolved
    assert [p["name"] for p in data["phases"]] == ["I", "II"]
    assert data["phases"][1]["seed"] == {"entropy": 3, "spawn_key": [1]}
    assert data["x"] == res.x


class _Stop(Exception):
    pass


def test_interrupted_calibration_resumes_to_the_same_result(tmp_path):
    costs = {"I": cost_spring, "II": cost_fibre}
    reference = calibrate(config(), costs, revision="r")

    def kill_in_phase_two(name, state):
        if name == "II" and state.nit == 2:
            raise _Stop

    with pytest.raises(_Stop):
        calibrate(config(), costs, revision="r", checkpoint_dir=tmp_path, progress=kill_in_phase_two)
    resumed = calibrate(config(), costs, revision="r", checkpoint_dir=tmp_path)
    assert resumed.x == reference.x
    assert resumed.fun == reference.fun
    assert resumed.nfev == reference.nfev
    for a, b in zip(resumed.phases, reference.phases):
        assert a.result.history == b.result.history


def test_progress_can_stop_the_calibration():
    res = calibrate(config(), cost_spring, revision="r", progress=lambda name, s: True)
    assert res.status == 2 and not res.success and len(res.phases) == 1


def test_yaml_config_round_trip(tmp_path):
    path = tmp_path / "cal.yaml"
    path.write_text(yaml.safe_dump(config()))
    cfg = load_config(path)
    assert cfg == parse_config(config())
    assert parse_config(cfg.to_dict()) == cfg


@pytest.mark.parametrize("mutate, match", [
    (lambda c: c["variables"][1].update(initial=0.5), r"variables\[1\] \('b_strain'\): initial 0.5 outside"),
    (lambda c: c["variables"][0].update(lower=0.1), r"variables\[0\] \('a_strain'\): lower 0.1 must be < upper"),
    (lambda c: c["variables"][2].update(phases=["III"]), r"unknown phase 'III'"),
    (lambda c: c["variables"][0].update(unit="mm"), r"variables\[0\]: unknown key"),
    (lambda c: c["phases"][0].update(T0=-1.0), r"phases\[0\] \('I'\): T0 must be > 0"),
    (lambda c: c["phases"][1].update(ns=2.5), r"phases\[1\] \('II'\): field 'ns' must be an integer"),
    (lambda c: c["phases"][0].pop("T0"), r"missing field 'T0'"),
    (lambda c: c.update(seed="x"), r"field 'seed' must be a number"),
    (lambda c: c["variables"].append(dict(c["variables"][0])), r"duplicate variable name"),
    (lambda c: c["phases"].append({"name": "III", "T0": 1.0}), r"phase 'III' optimises no variable"),
])
def test_bad_config_names_the_field(mutate, match):
    c = config()
    mutate(c)
    with pytest.raises(ValueError, match=match):
        parse_config(c)


def test_missing_phase_cost_is_an_error():
    with pytest.raises(ValueError, match=r"no cost callable for phase\(s\) \['II'\]"):
        calibrate(config(), {"I": cost_spring}, revision="r")


def test_parallel_calibration_matches_serial():
    a = calibrate(config(max_evals=3000), cost_spring, revision="r")
    b = calibrate(config(max_evals=3000), cost_spring, revision="r", workers=3)
    assert a.x == b.x and a.nfev == b.nfev
    assert np.isfinite(a.fun)
