"""Laxity protocols: file validation, ligament overrides, and a short run on ps_tka."""

import math
from pathlib import Path

import numpy as np
import pytest

from knee_solver.core import kinematics as kin
from knee_solver.core import protocols as P
from knee_solver.core.specimen import bundled_specimen_path, load_specimen

PROTOCOLS = Path(__file__).resolve().parents[2] / "calibration" / "calibration" / "protocols"


@pytest.fixture(scope="module")
def ps_tka():
    return load_specimen(bundled_specimen_path("ps_tka"))


def _raw(**changes):
    raw = {"format": P.FORMAT, "name": "t", "flexion_deg": [30.0], "compression_n": 50.0,
           "tests": [{"name": "ie_torque", "load_kind": "ie_torque", "loads": [-5, 5]}]}
    raw.update(changes)
    return raw


def test_bundled_protocols_load_with_the_stated_loads_and_angles():
    nat = P.load_protocol(PROTOCOLS / "natural_ap_ie.yaml")
    assert np.allclose(np.degrees(nat.flexion_rad), [0, 90]) and nat.compression_n == 50.0
    ap = next(t for t in nat.tests if t.load_kind == "ap_force")
    assert ap.loads.min() == -134.0 and ap.loads.max() == 134.0
    env = P.load_protocol(PROTOCOLS / "tka_envelope.yaml")
    assert np.allclose(np.degrees(env.flexion_rad), [0, 30, 60, 90])
    for t in env.tests:
        assert np.array_equal(t.loads, np.arange(-10.0, 11.0))
    assert {t.load_kind for t in env.tests} == {"ie_torque", "vv_torque"}
    assert env.modes["hip_is"] == "load" and all(m == "free" for c, m in env.modes.items() if c != "hip_is")


@pytest.mark.parametrize("changes, field", [
    ({"format": "x"}, "format"),
    ({"flexion_deg": "thirty"}, "flexion_deg"),
    ({"compression_n": -1.0}, "compression_n"),
    ({"modes": {"ankle_foo": "free"}}, "modes.ankle_foo"),
    ({"modes": {"hip_is": "free"}}, "modes.hip_is"),
    ({"tests": [{"load_kind": "twist", "loads": [1]}]}, "tests[0].load_kind"),
    ({"tests": [{"load_kind": "ie_torque", "loads": [1, 1]}]}, "tests[0].loads"),
    ({"tests": [{"load_kind": "ie_torque", "loads": ["5"]}]}, "tests[0].loads[0]"),
    ({"settle": {"max_iterations": 1.5}}, "settle.max_iterations"),
    ({"settle": {"method": "implicit"}}, "settle.method"),
    ({"settle": {"approach_step_deg": 0.0}}, "settle.approach_step_deg"),
    ({"settle": {"stall_increments": 0}}, "settle.stall_increments"),
    ({"settle": {"stall_increments": 100.5}}, "settle.stall_increments"),
    ({"settle": {"newton_approach_force_n": -5.0}}, "settle.newton_approach_force_n: must be positive"),
    ({"settle": {"tolerance": 1.0}}, "settle: unknown key(s) ['tolerance']"),
    ({"bogus": 1}, "bogus"),
])
def test_protocol_errors_name_the_file_and_field(changes, field):
    with pytest.raises(P.LaxityProtocolError) as err:
        P.parse_protocol(_raw(**changes), source="my.yaml")
    assert "my.yaml" in str(err.value) and field in str(err.value)


def test_protocol_round_trips_through_its_dict_form():
    p = P.parse_protocol(_raw(), source="a")
    q = P.parse_protocol(p.to_dict(), source="b")
    assert q.flexion_rad == p.flexion_rad and np.array_equal(q.tests[0].loads, p.tests[0].loads)
    assert "stall_increments" not in p.to_dict()["settle"] and q.settle == p.settle
    s = P.parse_protocol(_raw(settle={"stall_increments": 10000}), source="c")
    assert s.settle.stall_increments == 10000
    assert P.parse_protocol(s.to_dict(), source="d").settle == s.settle
    n = P.parse_protocol(_raw(settle={"method": "newton", "newton_approach_force_n": 50,
                                      "newton_approach_moment_nm": 5.0}), source="e")
    assert (n.settle.newton_approach_force_n, n.settle.newton_approach_moment_nm) == (50.0, 5.0)
    assert P.parse_protocol(n.to_dict(), source="f").settle == n.settle


def test_bundle_stiffness_is_split_in_proportion_and_strain_set_on_every_member(ps_tka):
    s = P.apply_overrides(ps_tka, {"ligaments.sMCL.linear_stiffness_n_per_strain": 3300.0,
                                   "ligaments.LCL.reference_strain": 0.07,
                                   "ligaments": {"ALC": {"linear_stiffness_n_per_strain": 2000.0}}})
    smcl = [lg for lg in s.ligaments if lg.bundle == "sMCL"]
    assert sum(lg.linear_stiffness_n_per_strain for lg in smcl) == pytest.approx(3300.0)
    assert all(lg.linear_stiffness_n_per_strain == pytest.approx(1100.0) for lg in smcl)
    assert all(lg.reference_strain == 0.07 for lg in s.ligaments if lg.bundle == "LCL")
    assert s.ligament("ALC").linear_stiffness_n_per_strain == 2000.0
    # untouched ligaments are the same objects' values
    assert s.ligament("PFL") == ps_tka.ligament("PFL")
    assert P.apply_overrides(ps_tka, {}) is ps_tka


def test_attachment_shift_moves_only_the_femoral_end_along_the_anatomical_axis(ps_tka):
    frames = kin.anatomical_frames_from_specimen(ps_tka)
    s = P.apply_overrides(ps_tka, {"ligaments.LCL.femur_shift_anatomical_m.superior": 0.002,
                                   "ligaments.sMCL_middle.femur_shift_anatomical_m.medial": 0.001})
    for name in ("LCL_anterior", "LCL_middle", "LCL_posterior"):
        a, b = ps_tka.ligament(name), s.ligament(name)
        assert np.allclose(b.origin_m - a.origin_m, 0.002 * frames.T_femur_anat[:3, 2])
        assert np.array_equal(b.insertion_m, a.insertion_m)
    d = s.ligament("sMCL_middle").origin_m - ps_tka.ligament("sMCL_middle").origin_m
    assert np.allclose(d, 0.001 * kin.side_sign(ps_tka.side) * frames.T_femur_anat[:3, 1])
    assert np.linalg.norm(d) == pytest.approx(0.001)


def test_strain_delta_slack_change_scale_and_specimen_axis_shift_compose_in_the_stated_order(ps_tka):
    """Within one target: absolute strain, then delta, then slack change; stiffness absolute, then scale."""
    lcl = ps_tka.ligament("LCL_middle")
    L = float(np.mean(lcl.reference_length_m))
    s = P.apply_overrides(ps_tka, {"ligaments": {"LCL_middle": {
        "reference_strain": 0.05, "reference_strain_delta": 0.01, "slack_length_delta_m": -0.001,
        "linear_stiffness_n_per_strain": 500.0, "stiffness_scale": 1.5,
        "tibia_shift_m": [0.001, -0.002, 0.0005]}}})
    b = s.ligament("LCL_middle")
    assert L / (1 + b.reference_strain) == pytest.approx(L / 1.06 - 0.001, rel=1e-12)
    assert b.linear_stiffness_n_per_strain == pytest.approx(750.0, rel=1e-15)
    np.testing.assert_allclose(b.insertion_m - lcl.insertion_m, [[0.001, -0.002, 0.0005]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(b.origin_m, lcl.origin_m)


def test_component_rotation_is_rigid_about_its_centre_and_leaves_bones_and_ligaments(ps_tka):
    """Patellar component: a 5 deg tilt and 1 mm medial shift move every vertex rigidly (distances kept),
    the volume centre by exactly the shift, along the patella's side-aware medial axis."""
    ov = {"components.patellar_component.rotate_anatomical_rad.tilt": math.radians(5.0),
          "components.patellar_component.shift_anatomical_m.medial": 0.001}
    s = P.apply_overrides(ps_tka, ov)
    a = np.asarray(ps_tka.components["patellar_component"].mesh.vertices)
    b = np.asarray(s.components["patellar_component"].mesh.vertices)
    i, j = np.arange(0, len(a), 7), np.arange(3, len(a), 7)[: len(np.arange(0, len(a), 7))]
    i = i[: len(j)]
    np.testing.assert_allclose(np.linalg.norm(b[i] - b[j], axis=1), np.linalg.norm(a[i] - a[j], axis=1), atol=1e-12)
    frames = kin.anatomical_frames_from_specimen(ps_tka)
    medial = kin.side_sign(ps_tka.side) * frames.T_patella_anat[:3, 1]
    c0 = ps_tka.components["patellar_component"].mesh.center_mass
    c1 = s.components["patellar_component"].mesh.center_mass
    np.testing.assert_allclose(c1 - c0, 0.001 * medial, atol=1e-9)
    T = P.component_transforms(ps_tka, ov)["patellar_component"]
    angle = math.acos((np.trace(T[:3, :3]) - 1.0) / 2.0)
    assert angle == pytest.approx(math.radians(5.0), rel=1e-12)
    # rotation axis is the patellar I-S axis; lateral tilt of a right knee turns x toward -y: R about z by -5 deg
    axis = np.array([T[2, 1] - T[1, 2], T[0, 2] - T[2, 0], T[1, 0] - T[0, 1]]) / (2 * math.sin(angle))
    np.testing.assert_allclose(axis, -kin.side_sign(ps_tka.side) * frames.T_patella_anat[:3, 2], atol=1e-12)
    assert s.ligaments == ps_tka.ligaments and s.bodies is ps_tka.bodies
    assert s.components["femoral_component"] is ps_tka.components["femoral_component"]


@pytest.mark.parametrize("overrides, text", [
    ({"ligaments.XYZ.reference_strain": 0.1}, "overrides.ligaments.XYZ: unknown ligament or bundle 'XYZ'"),
    ({"ligaments.LCL.color": 1.0}, "overrides.ligaments.LCL.color: unknown parameter"),
    ({"ligaments.LCL.linear_stiffness_n_per_strain": -5.0}, "linear_stiffness_n_per_strain: must be > 0"),
    ({"ligaments.LCL.stiffness_scale": -1.0}, "ligaments.LCL.stiffness_scale: linear stiffness must stay > 0"),
    ({"ligaments.LCL.reference_strain": float("nan")}, "ligaments.LCL.reference_strain: expected a finite"),
    ({"ligaments.LCL.stiffness_scale": "big"}, "ligaments.LCL.stiffness_scale: expected a finite number"),
    ({"ligaments.PT.femur_shift_anatomical_m.anterior": 0.001}, "not attached to the femur"),
    ({"ligaments.LCL.tibia_shift_anatomical_m.lateral": 0.001}, "ligaments.LCL.tibia_shift_anatomical_m: expected"),
    ({"ligaments.LCL.tibia_shift_m": [0.0, 1.0]}, "ligaments.LCL.tibia_shift_m: expected a list of 3"),
    ({"nodot": 1.0}, "overrides: unknown section(s) ['nodot']"),
    ({"components.patellar_component.rotate_anatomical_rad.internal": 0.1},
     "components.patellar_component.rotate_anatomical_rad: expected a mapping of some of ['flexion', 'spin', 'tilt']"),
    ({"components.kneecap.shift_m": [0, 0, 0]}, "overrides.components.kneecap: specimen 'ps_tka' has no component"),
])
def test_override_errors_name_the_field(ps_tka, overrides, text):
    with pytest.raises(P.OverrideError) as err:
        P.apply_overrides(ps_tka, overrides)
    assert text in str(err.value)


@pytest.mark.parametrize("key, ok", [
    ("ligaments.LCL.reference_strain", True), ("ligaments.LCL.femur_shift_anatomical_m.superior", True),
    ("ligaments.LCL.linear_stiffness", False), ("LCL.reference_strain", False),
    ("components.patellar_component.rotate_anatomical_rad.tilt", True), ("components.x.colour", False),
])
def test_flat_override_keys_are_checked_without_a_specimen(key, ok):
    if ok:
        P.check_override_key(key)
    else:
        with pytest.raises(P.OverrideError, match=key.replace(".", r"\.")):
            P.check_override_key(key)


def test_protocols_resolve_inline_by_path_and_by_bundled_name():
    inline = P.resolve_protocol(_raw(), field_name="protocol.laxity")
    assert inline.source == "protocol.laxity (inline)"
    by_name = P.resolve_protocol("natural_ap_ie")
    by_path = P.resolve_protocol(PROTOCOLS / "natural_ap_ie.yaml")
    assert by_name.to_dict() == by_path.to_dict()
    with pytest.raises(P.LaxityProtocolError, match="protocol.laxity: no bundled protocol 'nope'"):
        P.resolve_protocol("nope", field_name="protocol.laxity")


@pytest.mark.slow
def test_short_ie_run_on_ps_tka_rotates_with_the_torque_and_restores_the_unloaded_state(ps_tka):
    """+/-5 N m at 30 deg: internal torque gives internal rotation, external external; the zero
    step is the unloaded state itself; the flexion hold keeps the angle within 1 deg."""
    from knee_solver.core.model import ModelOptions

    prot = P.parse_protocol(_raw(settle={"force_tol_n": 0.5, "moment_tol_nm": 0.05, "kinetic_energy_tol_j": 1e-5},
                                 tests=[{"name": "ie_torque", "load_kind": "ie_torque", "loads": [-5, 0, 5]}]))
    model = P.build_laxity_model(ps_tka, prot, options=ModelOptions(ligament_representation="spring"))
    steps = []
    (curve,) = P.run_laxity(model, prot, progress=steps.append)
    assert [s.load for s in steps] == [5.0, -5.0]
    assert curve.response[1] == 0.0
    assert curve.response[0] < -math.radians(1) and curve.response[2] > math.radians(1)
    assert curve.converged[[0, 2]].all()  # loaded steps; the unloaded settle's flag is reported as is
    assert abs(curve.settled_flexion_rad - math.radians(30)) < math.radians(1)
    # the model is left in the unloaded settled state
    tf = model.tibiofemoral()
    assert abs(tf.flexion_rad[0] - curve.settled_flexion_rad) < 1e-12
    with pytest.raises(P.LaxityCanceled):
        P.run_laxity(model, prot, progress=lambda s: True)


@pytest.mark.slow
def test_newton_settle_gives_the_relaxation_reference_curve_on_ps_tka_at_30_deg(ps_tka):
    """The fast path (settle.method newton: relaxation to near equilibrium, then a static Newton solve of
    the same out-of-balance forces) against the reference (dynamic relaxation throughout) on the
    calibration cost's I-E test at 30 deg, +/-5 and +/-8 N m, both at the protocol tolerances.

    Tolerance 0.1 deg: each path stops within 0.02 N m of moment balance, which on ps_tka's I-E
    stiffness at 5-10 N m (about 1 N m per deg) is 0.02 deg per curve point; the unloaded reference
    state, which every response is relative to, creeps by a few hundredths of a degree more
    between checks (measured difference of the two paths on the full 12-step curve: 0.022 deg).
    A wrong Newton equilibrium (sign, missing force group, stale contact set) is off by degrees.
    At least one load step must be a Newton solve alone (fewer than ``check_every`` increments, no
    relaxation fallback), so the comparison is not relaxation against relaxation."""
    from knee_solver.core.model import ModelOptions

    curves = {}
    for method in ("relaxation", "newton"):
        prot = P.parse_protocol(_raw(settle={"method": method},
                                     tests=[{"name": "ie_torque", "load_kind": "ie_torque", "loads": [-8, -5, 5, 8]}]))
        model = P.build_laxity_model(ps_tka, prot, options=ModelOptions(ligament_representation="spring"))
        (curves[method],) = P.run_laxity(model, prot)
    ref, fast = curves["relaxation"], curves["newton"]
    assert ref.converged.all() and fast.converged.all()
    assert np.degrees(np.abs(fast.response - ref.response)).max() < 0.1
    assert fast.response[0] < -math.radians(10) and fast.response[3] > math.radians(5)
    assert np.any(fast.iterations < prot.settle.check_every), fast.iterations


def test_staged_approach_keeps_the_natural_patella_on_the_femur_at_90_deg():
    """settle.approach_step_deg: the natural knee flexed to 90 deg in 30 deg steps settles with the
    patella on the femur for a ligament parameter (LCL reference strain +0.002, 0.1 SD: the AMV
    step of the chapter 4 study) at which the one settle from the reference pose left it off
    (measured: no patellofemoral contact, I-E response 1.16 deg larger at -10 N m than at the
    nominal strain, though +0.001 and +0.004 gave the nominal curve within 0.03 deg). With the
    staged approach the two curves agree within the settle tolerance (0.02 N m on about
    0.25 N m/deg: 0.08 deg)."""
    from knee_solver.core.trials import apply_overrides

    nat = load_specimen(bundled_specimen_path("natural"))
    raw = _raw(flexion_deg=[90.0], settle={"method": "newton", "approach_step_deg": 30.0},
               tests=[{"name": "ie", "load_kind": "ie_torque", "loads": [-10, -5, 5]}])
    prot = P.parse_protocol(raw)
    assert prot.settle.approach_step_rad == pytest.approx(math.radians(30.0))
    curves, pf_n = [], []
    for delta in (0.0, 0.002):
        spec = apply_overrides(nat, {"ligaments": {"LCL": {"reference_strain_delta": delta}}})
        model = P.build_laxity_model(spec, prot)
        (curve,) = P.run_laxity(model, prot)     # leaves the model in the unloaded settled state
        assert curve.converged.all()
        curves.append(curve.response)
        pf_n.append(model.outputs()["contact"]["patellofemoral"].normal_force_n)
    assert min(pf_n) > 20.0, pf_n
    assert np.degrees(np.abs(curves[1] - curves[0])).max() < 0.1, np.degrees(curves[1] - curves[0])


@pytest.mark.slow
def test_calibration_cost_protocol_converges_at_30_60_and_90_deg_on_ps_tka(ps_tka):
    """The calibration cost's I-E test (tka_calibration_ie.yaml: 5 to 10 N m both ways, Newton)
    settles at 30, 60 and 90 deg: the unloaded settle (the 0 entry) and all 12 load steps converge
    at each angle. With a fixed trilinear pre-screen of 0.04 spacings the contact kernel skipped
    samples in contact at the femoral component's rims until they crossed it, the force jumped by
    about 7 N, and the unloaded settle plus one step at 30 deg and two steps at 90 deg limit-cycled
    instead of converging (relaxation at 40 000 increments, residual tens of N). With the ALC
    origin 12 mm anterior of the flexion axis the 9 and 10 N m external steps at 60 deg did not
    settle either (medial condyle lifted off)."""
    from knee_solver.core.model import ModelOptions

    base = P.load_protocol(PROTOCOLS / "tka_calibration_ie.yaml").to_dict()
    loads = sorted(base["tests"][0]["loads"] + [0.0])
    assert base["settle"]["method"] == "newton"
    prot = P.parse_protocol({**base, "tests": [{**base["tests"][0], "loads": loads}]})
    model = P.build_laxity_model(ps_tka, prot, options=ModelOptions(ligament_representation="spring"))
    curves = P.run_laxity(model, prot)
    assert len(curves) == 3
    for c in curves:
        assert c.converged.all(), (math.degrees(c.flexion_rad), c.load[~c.converged])
        assert np.all(np.diff(c.response) > 0.0), np.degrees(c.response)   # rotation grows with the torque
        # no load step falls back from Newton to relaxation (10 000 increments, then from the start):
        # with Newton's step limit growing only on a new best iterate, 6, 5 and 3 steps did (up to
        # 21 830 increments); now the most is 1030 (relaxation before Newton of a 10 N m step at 90 deg)
        steps = c.load != 0.0
        assert np.all(c.iterations[steps] < 2000), (math.degrees(c.flexion_rad), c.iterations)
