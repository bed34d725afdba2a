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
    kw.setdefault("specimen", "" if proto.get("type") in ("analytic", "nope") else "natural")
    req = parse_request(protocol=json.dumps(proto), overrides=json.dumps(overrides), **kw)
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
    (analytic(), {"muscles": {}}, "overrides_yaml: unsupported key(s) ['muscles']"),
    ({"type": "laxity", "laxity": "no_such_protocol"}, {}, "protocol.laxity: no bundled protocol 'no_such_protocol'"),
    ({"type": "laxity", "laxity": {"format": "kneesim-laxity/1", "name": "x", "flexion_deg": [0], "tests": []}}, {},
     "protocol.laxity (inline): tests"),
    ({"type": "laxity"}, {}, "protocol.laxity: required"),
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
    from knee_solver.core import kinematics as kin

    ov = {"ligaments": {"PCAP": {"reference_strain_delta": 0.01, "stiffness_scale": 2.0},
                        "LCL": {"femur_shift_anatomical_m": {"anterior": 0.001, "superior": -0.002}},
                        "PT": {"slack_length_delta_m": 0.01}}}
    s2 = apply_overrides(natural, ov)
    for name in ("PCAP_medial", "PCAP_lateral"):  # a bundle name applies to every member
        a, b = natural.ligament(name), s2.ligament(name)
        assert b.reference_strain == pytest.approx(a.reference_strain + 0.01, abs=1e-15)
        assert b.linear_stiffness_n_per_strain == 2.0 * a.linear_stiffness_n_per_strain
    moved = s2.ligament("LCL").origin_m - natural.ligament("LCL").origin_m
    T = kin.anatomical_frames_from_specimen(natural).T_femur_anat
    np.testing.assert_allclose(moved, np.tile(0.001 * T[:3, 0] - 0.002 * T[:3, 2], (moved.shape[0], 1)), atol=1e-15)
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
    with pytest.raises(TrialError, match=r"overrides_yaml.ligaments.XYZ: unknown ligament or bundle"):
        apply_overrides(natural, {"ligaments": {"XYZ": {"stiffness_scale": 1.0}}})
    with pytest.raises(TrialError, match=r"overrides_yaml.ligaments.LCL.stiffness_scale: expected a finite number"):
        apply_overrides(natural, {"ligaments": {"LCL": {"stiffness_scale": "big"}}})
    with pytest.raises(TrialError, match=r"linear stiffness must stay > 0"):
        apply_overrides(natural, {"ligaments": {"LCL": {"stiffness_scale": -1.0}}})
    with pytest.raises(TrialError, match=r"overrides_yaml.components.patellar_component: specimen 'natural' has no"):
        apply_overrides(natural, {"components": {"patellar_component": {"shift_m": [0.0, 0.0, 0.001]}}})


def test_laxity_trial_runs_the_resolved_protocol_through_run_laxity_and_names_its_outputs(monkeypatch):
    """The trial's laxity protocol is protocols.run_laxity's: the resolved protocol (bundled name here) is
    what it receives, each curve becomes ``<test>_<deg>deg_<unit>``, a non-converged step is ``diverged``."""
    from knee_solver.core import trials as T
    from knee_solver.core.protocols import LaxityCurveResult, resolve_protocol

    seen = {}

    def fake_run(model, protocol, progress):
        seen["protocol"], seen["model"] = protocol, model
        out = []
        for a in protocol.flexion_rad:
            for t in protocol.tests:
                n = t.loads.size
                conv = np.ones(n, dtype=bool) if not seen.get("fail") else np.zeros(n, dtype=bool)
                out.append(LaxityCurveResult(t.name, t.load_kind, a, a, t.loads.copy(), 1e-3 * t.loads, conv,
                                             np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int64)))
        return out

    monkeypatch.setattr(T._Context, "run_laxity", staticmethod(fake_run))
    monkeypatch.setattr(T.TrialRunner, "_model", lambda self, req, options, gravity=True: ("model", gravity))
    o = run({"type": "laxity", "laxity": "natural_ap_ie"}, {})
    assert o.status == "ok", o.message
    ref = resolve_protocol("natural_ap_ie")
    assert seen["protocol"].to_dict() == ref.to_dict() and seen["model"] == ("model", ref.gravity)
    names = {f"{t.name}_{d:g}deg_{'m' if t.load_kind == 'ap_force' else 'rad'}"
             for t in ref.tests for d in np.degrees(ref.flexion_rad).round(6)}
    assert set(o.output_names) == names
    for t in ref.tests:
        np.testing.assert_array_equal(o.as_dict()[f"{t.name}_0deg_{'m' if t.load_kind == 'ap_force' else 'rad'}"],
                                      1e-3 * t.loads)
    seen["fail"] = True
    o = run({"type": "laxity", "laxity": "natural_ap_ie"}, {})
    assert o.status == "diverged" and "did not converge" in o.message


@pytest.mark.slow
def test_laxity_trial_reuses_the_built_model_and_a_stiffer_acl_reduces_anterior_laxity():
    """Invariant: stiffening the ACL (which resists anterior tibial translation at extension) cannot
    increase the anterior translation under an anterior load; the contact model is built once."""
    runner = TrialRunner()
    proto = {"type": "laxity", "laxity": {"format": "kneesim-laxity/1", "name": "ap", "flexion_deg": [0.0],
                                          "compression_n": 50.0,
                                          "tests": [{"name": "ap", "load_kind": "ap_force", "loads": [134.0]}]}}

    def ap(overrides):
        o = runner.run(parse_request(specimen="natural", protocol=proto, overrides=overrides))
        assert o.status == "ok", o.message
        return float(o.output_values[0])

    base = ap({})
    stiff = ap({"ligaments": {"ACL": {"stiffness_scale": 3.0}}})
    assert runner.n_builds == 1
    assert base > 0.0 and stiff < base


def test_sweep_measure_gives_each_angle_half_the_gap_to_its_neighbours():
    from knee_solver.core.trials import _sweep_measure

    a = np.radians([0.0, 10.0, 20.0, 40.0])
    assert _sweep_measure(a, np.array([False, True, True, False])) == pytest.approx(np.radians(10 + 15), rel=1e-12)
    assert _sweep_measure(a, np.ones(4, dtype=bool)) == pytest.approx(np.radians(40.0), rel=1e-12)
    assert _sweep_measure(a, np.zeros(4, dtype=bool)) == 0.0


def test_segment_distance_is_the_euclidean_distance_to_the_closest_segment_point():
    from knee_solver.core.trials import _segment_distance

    a, b = np.zeros(3), np.array([1.0, 0.0, 0.0])
    pts = np.array([[0.5, 2.0, 0.0], [-3.0, 4.0, 0.0], [2.0, 0.0, 0.0]])
    np.testing.assert_allclose(_segment_distance(pts, a, b), [2.0, 5.0, 1.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("overrides, field", [
    ({"loads": {"quadriceps_share": {"VMO": 1.2}}}, "overrides_yaml.loads.quadriceps_share.VMO: must be in [0, 1)"),
    ({"loads": {"quadriceps_share": {"VLO": 0.1}}}, "overrides_yaml.loads.quadriceps_share: only 'VMO'"),
    ({"loads": {"hip": 1.0}}, "overrides_yaml.loads: pf_squat supports only 'quadriceps_share'"),
])
def test_pf_squat_load_share_errors_name_the_field_before_any_model_is_built(overrides, field, monkeypatch):
    from knee_solver.core import trials as T

    def no_model(*a, **k):
        raise AssertionError("a model was built for a bad request")

    monkeypatch.setattr(T.TrialRunner, "_model", no_model)
    o = run({"type": "pf_squat", "flexion_deg": [0.0]}, overrides, specimen="ps_tka")
    assert o.status == "bad_input" and field in o.message, o.message


def test_moved_component_rebuilds_the_contact_model_once_per_placement_and_only_then():
    """Ligament-only overrides reuse the base contact model; a patellar component placement builds one
    contact model (cached for the next trial with the same placement) whose PF samples moved rigidly
    and whose femoral SDF is the base one (master unmoved)."""
    runner = TrialRunner()
    req = lambda ov: parse_request(specimen="ps_tka", protocol={"type": "pf_squat"}, overrides=ov)  # noqa: E731
    base = runner._model(req({}), {})
    lig = runner._model(req({"ligaments": {"PT": {"stiffness_scale": 1.1}}}), {})
    assert lig.contact is base.contact and runner.n_contact_builds == 0
    ov = {"components": {"patellar_component": {"shift_anatomical_m": {"superior": 0.002}}}}
    moved = runner._model(req(ov), {})
    again = runner._model(req(ov), {})
    assert runner.n_contact_builds == 1 and again.contact is moved.contact is not base.contact
    c0, c1 = base.contact, moved.contact
    k = c0.pair_names.index("patellofemoral")
    s0 = c0.sample_point_m[c0.pair_sample_start[k]:c0.pair_sample_start[k + 1]]
    s1 = c1.sample_point_m[c1.pair_sample_start[k]:c1.pair_sample_start[k + 1]]
    from knee_solver.core import kinematics as kin

    sup = kin.anatomical_frames_from_specimen(base.specimen).T_patella_anat[:3, 2]
    np.testing.assert_allclose(np.sort(s1 @ sup) - np.sort(s0 @ sup), 0.002, atol=1e-12)
    np.testing.assert_array_equal(c1.grid_values_m, c0.grid_values_m)
    t = c0.pair_names.index("tf_medial")
    np.testing.assert_array_equal(c1.sample_point_m[c1.pair_sample_start[t]:c1.pair_sample_start[t + 1]],
                                  c0.sample_point_m[c0.pair_sample_start[t]:c0.pair_sample_start[t + 1]])


def test_box_edge_is_the_front_of_the_ps_box_and_moves_with_the_femoral_component():
    """ps_tka is generated with the box opening's anterior end at x = box_front_x_m (KneeDimensions): the
    detected edge vertices lie on the component within 2.5 mm of that plane and 6 mm of mid-sagittal; a
    femoral flexion override carries them rigidly with the component (its mesh as moved by the override)."""
    from knee_solver.core import sdf
    from knee_solver.core.geometry.dimensions import KneeDimensions
    from knee_solver.core.protocols import component_transforms
    from knee_solver.core.trials import _femoral_surface

    runner = TrialRunner()
    ov = {"components": {"femoral_component": {"rotate_anatomical_rad": {"flexion": math.radians(10.0)}}}}
    req = parse_request(specimen="ps_tka", protocol={"type": "pf_squat"}, overrides={})
    model = runner._model(req, {})
    base = model.specimen
    grid, edge, name = _femoral_surface(model, base, base, {})
    assert name == "femoral_component" and edge.shape[0] >= 3
    assert np.all(np.abs(edge[:, 0] - KneeDimensions().box_front_x_m) < 2.5e-3)
    assert np.all(np.abs(edge[:, 1]) <= 6e-3) and np.all(edge[:, 2] < 0.0)
    phi, _ = sdf.sdf_evaluate(grid, edge, order="linear")
    assert np.all(np.abs(phi) < 0.5 * grid.spacing_m)  # master-mesh vertices (trilinear error at an edge)
    from knee_solver.core.trials import apply_overrides as ao

    moved = ao(base, ov)
    T = component_transforms(base, ov)["femoral_component"]
    _, edge2, _ = _femoral_surface(runner._model(parse_request(specimen="ps_tka", protocol={"type": "pf_squat"},
                                                               overrides=ov), {}), base, moved, ov)
    np.testing.assert_allclose(edge2, edge @ T[:3, :3].T + T[:3, 3], atol=1e-15)
    v = np.asarray(moved.components["femoral_component"].mesh.vertices)
    assert np.min(np.linalg.norm(v[:, None, :] - edge2[None, :, :], axis=2), axis=0).max() < 1e-12


def test_pf_squat_fails_a_step_the_flexion_hold_cannot_hold():
    """The chapter 5 loads (2000 N quadriceps, 720 N compression) against the laxity tests' gentle
    flexion hold (50 N m, the general default): at 30 deg the quadriceps' extension moment exceeds
    the hold, the knee folds into hyperextension (measured: -131 deg, where every step of the sweep
    then settled and the trial reported 'ok' with the patella fixed at 5 deg of flexion), and the
    trial fails naming the settled flexion and the hold limit."""
    o = TrialRunner().run(parse_request(specimen="ps_tka", protocol={
        "type": "pf_squat", "flexion_deg": [30.0], "quadriceps_n": 2000.0, "compression_n": 720.0,
        "internal_rotation": "free", "settle": {"method": "relaxation"},
        "model_options": {"hold_stiffness_n_m_per_rad": 2000.0, "hold_damping_n_m_s_per_rad": 2.0,
                          "hold_moment_limit_n_m": 50.0}}, outputs=["pf_flexion_rad"]))
    assert o.status == "diverged", (o.status, o.message)
    assert "pf_squat at 30 deg" in o.message and "hold_moment_limit_n_m" in o.message


def test_pf_squat_with_the_chapter5_loads_holds_the_prescribed_tibiofemoral_flexion_and_rotation():
    """ps_tka squatted to 120 deg under the chapter 5 loads with the protocol's defaults (stiff
    flexion hold, I-E rotation held, Newton settles): every step settles; tibiofemoral flexion is
    within 0.5 deg of the held angle; the patella flexes monotonically at a fraction of the knee's
    flexion (the seed's figure 5.3: about 0.6-0.7) and stays in the trochlea (tilt within 15 deg;
    with the I-E rotation free the tibia rotates externally and the patella dislocates, tilt
    about -57 deg, by 90 deg). The requested angles are 30 deg apart, crossed in 10 deg settles
    (SQUAT_MAX_STEP_DEG): settled from 60 straight to 90 deg the patella dislocated, tilt -95 deg."""
    flex = [0.0, 30.0, 60.0, 90.0, 120.0]
    o = TrialRunner().run(parse_request(specimen="ps_tka", protocol={
        "type": "pf_squat", "flexion_deg": flex, "quadriceps_n": 2000.0, "compression_n": 720.0},
        outputs=["tf_flexion_rad", "pf_flexion_rad", "pf_flexion_to_tibia_rad", "pf_tilt_lateral_rad",
                 "pf_normal_force_n", "pf_lateral_force_n", "pf_contact_area_m2", "pf_peak_pressure_pa"]))
    assert o.status == "ok", o.message
    out = o.as_dict()
    # the patellofemoral contact carries the extensor load (measured: 1.1-3.4 kN, growing with flexion),
    # mostly normal to the trochlea (lateral force -300 to -540 N: the femoral component pushes the
    # patella medially), on 29-44 mm^2 (the bundled 5 mm UHMWPE elastic foundation), peak pressure
    # at least the mean
    normal, lateral = out["pf_normal_force_n"], out["pf_lateral_force_n"]
    area, peak = out["pf_contact_area_m2"], out["pf_peak_pressure_pa"]
    assert np.all((normal > 500.0) & (normal < 5000.0)) and normal[-1] > normal[0], normal
    assert np.all(np.abs(lateral) < 0.5 * normal), lateral
    assert np.all((area > 1e-5) & (area < 1e-3)), area
    assert np.all((peak >= normal / area) & (peak < 1e9)), (peak, normal / area)
    tf, pf, tilt = (np.degrees(out[k]) for k in ("tf_flexion_rad", "pf_flexion_rad", "pf_tilt_lateral_rad"))
    np.testing.assert_allclose(tf, flex, atol=0.5)
    assert np.all(np.diff(pf) > 0.0), pf
    ratio = pf[1:] / tf[1:]
    assert np.all((ratio > 0.45) & (ratio < 0.9)), ratio
    assert np.all(np.abs(tilt) < 15.0), tilt
    # relative to the tibia the patella extends as the knee flexes: in the sagittal plane its
    # flexion to the tibia is its flexion to the femur less the knee's
    pf_tibia = np.degrees(out["pf_flexion_to_tibia_rad"])
    np.testing.assert_allclose(pf_tibia, pf - tf, atol=3.0)


@pytest.mark.parametrize("protocol, field", [
    ({"internal_rotation": "locked"}, "protocol.internal_rotation: 'locked' not one of ['held', 'free']"),
    ({"settle": {"method": "gauss"}}, "protocol.settle.method: 'gauss' not one of"),
    ({"settle": {"stall_increments": 2.5}}, "protocol.settle.stall_increments: must be an integer"),
    ({"settle": {"force_tol_n": -1.0}}, "protocol.settle.force_tol_n: must be positive"),
    ({"settle": {"tolerance": 1.0}}, "protocol.settle: unknown key(s) ['tolerance']"),
])
def test_pf_squat_protocol_errors_name_the_field(protocol, field):
    o = run({"type": "pf_squat", "flexion_deg": [0.0], **protocol}, {}, specimen="ps_tka")
    assert o.status == "bad_input" and field in o.message, o.message
