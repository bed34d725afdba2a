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


def test_bundle_stiffness_is_split_in_proportion_and_strain_set_on_every_member(ps_tka):
    s = P.apply_overrides(ps_tka, {"sMCL.linear_stiffness": 3300.0, "LCL.reference_strain": 0.07,
                                   "ALC": {"linear_stiffness": 2000.0}})
    smcl = [lg for lg in s.ligaments if lg.bundle == "sMCL"]
    assert sum(lg.linear_stiffness_n_per_strain for lg in smcl) == pytest.approx(3300.0)
    assert all(lg.linear_stiffness_n_per_strain == pytest.approx(1100.0) for lg in smcl)
    assert all(lg.reference_strain == 0.07 for lg in s.ligaments if lg.bundle == "LCL")
    assert s.ligament("ALC").linear_stiffness_n_per_strain == 2000.0
    # untouched ligaments are the same objects' values
    assert s.ligament("PFL") == ps_tka.ligament("PFL")


def test_attachment_offset_moves_only_the_femoral_end_along_the_anatomical_axis(ps_tka):
    frames = kin.anatomical_frames_from_specimen(ps_tka)
    s = P.apply_overrides(ps_tka, {"LCL.femoral_offset_superior_m": 0.002, "sMCL_middle.femoral_offset_medial_m": 0.001})
    for name in ("LCL_anterior", "LCL_middle", "LCL_posterior"):
        a, b = ps_tka.ligament(name), s.ligament(name)
        assert np.allclose(b.origin_m - a.origin_m, 0.002 * frames.T_femur_anat[:3, 2])
        assert np.array_equal(b.insertion_m, a.insertion_m)
    d = s.ligament("sMCL_middle").origin_m - ps_tka.ligament("sMCL_middle").origin_m
    assert np.allclose(d, 0.001 * kin.side_sign(ps_tka.side) * frames.T_femur_anat[:3, 1])
    assert np.linalg.norm(d) == pytest.approx(0.001)


@pytest.mark.parametrize("overrides, text", [
    ({"XYZ.reference_strain": 0.1}, "unknown ligament or bundle 'XYZ'"),
    ({"LCL.color": 1.0}, "LCL.color: unknown parameter"),
    ({"LCL.linear_stiffness": -5.0}, "must be > 0"),
    ({"LCL.reference_strain": float("nan")}, "finite"),
    ({"PT.femoral_offset_anterior_m": 0.001}, "not attached to the femur"),
    ({"nodot": 1.0}, "'<ligament or bundle>.<parameter>'"),
])
def test_override_errors_name_the_key(ps_tka, overrides, text):
    with pytest.raises(ValueError, match=text.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        P.apply_overrides(ps_tka, overrides)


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
