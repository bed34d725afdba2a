"""Tests of knee_solver.core.trials: requests, overrides, statuses, the analytic and laxity protocols."""

import json
import math
import threading

import numpy as np
import pytest

from knee_solver.core.specimen import bundled_specimen_path, load_specimen
from knee_solver.core.trials import (TrialError, TrialRunner, analytic_function, apply_overrides, model_revision,
                                     parse_request)


def analytic(**proto):
    return {"type": "analytic", "function": "smooth", "n_points": 4, **proto}


def run(proto, overrides, runner=None, **kw):
    req = parse_request(specimen="", protocol=json.dumps(proto), overrides=json.dumps(overrides), **kw)
    return (runner or TrialRunner()).run(req)


def test_analytic_linear_function_is_the_stated_closed_form():
    x = np.array([2.0, -3.0, 0.5])
    y = analytic_function("linear", x, 3)
    lin = 2.0 - 3.0 / 2 + 0.5 / 3
    np.testing.assert_allclose(y, lin * np.array([1.0, 1.5, 2.0]), rtol=0, atol=1e-15)


def test_analytic_trial_returns_named_outputs_and_the_revision_of_this_module():
    o = run(analytic(), {"inputs": {"a": 1.0, "b": 2.0}})
    assert o.status == "ok" and o.output_names == ("y",) and o.output_lengths == (4,)
    np.testing.assert_array_equal(o.output_values, analytic_function("smooth", np.array([1.0, 2.0]), 4))
    assert o.model_revision == model_revision("analytic") != model_revision("laxity")


@pytest.mark.parametrize("proto, overrides, field", [
    ({"type": "nope"}, {}, "protocol.type"),
    (analytic(n_points=0), {"inputs": {"a": 1.0}}, "protocol.n_points"),
    (analytic(), {}, "overrides_yaml.inputs"),
    (analytic(), {"inputs": {"a": "x"}}, "overrides_yaml.inputs.a"),
    (analytic(colour=1), {"inputs": {"a": 1.0}}, "unknown key(s) ['colour']"),
    (analytic(), {"components": {}}, "overrides_yaml: unsupported key(s) ['components']"),
])
def test_bad_input_is_a_status_naming_the_field_never_an_exception(proto, overrides, field):
    runner = TrialRunner()
    try:
        o = run(proto, overrides, runner)
    except TrialError as exc:  # rejected already when the goal is parsed
        assert exc.status == "bad_input" and field in str(exc)
        return
    assert o.status == "bad_input" and field in o.message, o.message


def test_bad_yaml_and_unknown_output_are_bad_input():
    with pytest.raises(TrialError, match="overrides_yaml: not valid YAML"):
        parse_request(specimen="", protocol=json.dumps(analytic()), overrides="{a: [")
    o = run(analytic(), {"inputs": {"a": 1.0}}, outputs=["z"])
    assert o.status == "bad_input" and "outputs: unknown output(s) ['z']" in o.message


def test_timeout_cancel_and_configured_divergence_statuses():
    assert run(analytic(cost_s=5.0), {"inputs": {"a": 1.0}}, timeout_s=0.05).status == "timeout"
    stop = threading.Event()
    threading.Timer(0.05, stop.set).start()
    req = parse_request(specimen="", protocol=analytic(cost_s=5.0), overrides={"inputs": {"a": 1.0}})
    o = TrialRunner().run(req, should_stop=stop.is_set)
    assert o.status == "canceled" and o.wall_time_s < 1.0
    o = run(analytic(diverge_if={"input": "a", "above": 0.5}), {"inputs": {"a": 1.0}})
    assert o.status == "diverged" and "a = 1.0 > 0.5" in o.message


@pytest.fixture(scope="module")
def natural():
    return load_specimen(bundled_specimen_path("natural"))


def test_overrides_change_exactly_the_named_ligament_fields(natural):
    from knee_solver.core.trials import _anatomical_axes_world

    ov = {"ligaments": {"PCAP": {"reference_strain_delta": 0.01, "stiffness_scale": 2.0},
                        "LCL": {"origin_shift_anatomical_m": {"anterior": 0.001, "superior": -0.002}},
                        "PT": {"slack_length_delta_m": 0.01}}}
    s2 = apply_overrides(natural, ov)
    for name in ("PCAP_medial", "PCAP_lateral"):  # a bundle name applies to every member
        a, b = natural.ligament(name), s2.ligament(name)
        assert b.reference_strain == pytest.approx(a.reference_strain + 0.01, abs=1e-15)
        assert b.linear_stiffness_n_per_strain == 2.0 * a.linear_stiffness_n_per_strain
    moved = s2.ligament("LCL").origin_m - natural.ligament("LCL").origin_m
    axes = _anatomical_axes_world(natural)["femur"]
    np.testing.assert_allclose(moved, np.tile(0.001 * axes[0] - 0.002 * axes[1], (moved.shape[0], 1)), atol=1e-15)
    assert np.linalg.norm(moved[0]) == pytest.approx(math.sqrt(0.001 ** 2 + 0.002 ** 2), rel=1e-12)
    np.testing.assert_array_equal(s2.ligament("LCL").insertion_m, natural.ligament("LCL").insertion_m)
    pt0, pt1 = natural.ligament("PT"), s2.ligament("PT")
    length = float(np.mean(pt0.reference_length_m))
    assert length / (1 + pt1.reference_strain) - length / (1 + pt0.reference_strain) == pytest.approx(0.01, rel=1e-12)
    untouched = [lig.name for lig in natural.ligaments if lig.name not in ("PCAP_medial", "PCAP_lateral", "LCL", "PT")]
    for name in untouched:
        a, b = natural.ligament(name), s2.ligament(name)
        assert (a.reference_strain, a.linear_stiffness_n_per_strain) == (b.reference_strain,
                                                                         b.linear_stiffness_n_per_strain)
        np.testing.assert_array_equal(a.origin_m, b.origin_m)
        np.testing.assert_array_equal(a.insertion_m, b.insertion_m)


def test_override_errors_name_the_field(natural):
    with pytest.raises(TrialError, match=r"overrides_yaml.ligaments.XYZ: no ligament or bundle"):
        apply_overrides(natural, {"ligaments": {"XYZ": {"stiffness_scale": 1.0}}})
    with pytest.raises(TrialError, match=r"ligaments.LCL.stiffness_scale: must be a finite number"):
        apply_overrides(natural, {"ligaments": {"LCL": {"stiffness_scale": "big"}}})
    with pytest.raises(TrialError, match=r"linear stiffness must stay > 0"):
        apply_overrides(natural, {"ligaments": {"LCL": {"stiffness_scale": -1.0}}})


@pytest.mark.slow
def test_laxity_trial_reuses_the_built_model_and_a_stiffer_acl_reduces_anterior_laxity():
    """Invariant: stiffening the ACL (which resists anterior tibial translation at extension) cannot
    increase the anterior translation under an anterior load; the contact model is built once."""
    runner = TrialRunner()
    proto = {"type": "laxity", "flexion_deg": [0.0], "loads": {"ap_n": [134.0]}, "compression_n": 50.0}

    def ap(overrides):
        o = runner.run(parse_request(specimen="natural", protocol=proto, overrides=overrides))
        assert o.status == "ok", o.message
        return float(o.output_values[0])

    base = ap({})
    stiff = ap({"ligaments": {"ACL": {"stiffness_scale": 3.0}}})
    assert runner.n_builds == 1
    assert base > 0.0 and stiff < base
