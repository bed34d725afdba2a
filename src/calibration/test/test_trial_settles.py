"""Phase I trial specimens settle mostly by Newton: the cost protocol at a lax point drawn in the bounds."""

import numpy as np

from calibration.core.cost import _base_parts
from calibration.core.study import load_study
from knee_solver.core.model import ModelOptions
from knee_solver.core.protocols import apply_overrides, build_laxity_model, run_laxity

#: A uniform draw within the phase I bounds (seed 11, fourth draw, rounded to 6 digits) with lax
#: collaterals: at 60 deg the knee rests about 7 deg in varus on one condyle. With the merit line
#: search and the ellipsoid wrap whose length jumped by micrometres, Newton failed on 8 of the 39
#: settles of the cost protocol and relaxation took over for 81 074 increments in all (35 of 36
#: load steps converged); now 5 fallbacks and 34 566 increments (35 of 36).
LAX_POINT = {
    "ligaments.ALC.reference_strain": 0.0367859,
    "ligaments.ALC.linear_stiffness_n_per_strain": 3989.31,
    "ligaments.PFL.reference_strain": -0.0132227,
    "ligaments.PFL.linear_stiffness_n_per_strain": 3687.74,
    "ligaments.LCL_anterior.reference_strain": 0.0243734,
    "ligaments.LCL_middle.reference_strain": 0.022724,
    "ligaments.LCL_posterior.reference_strain": 0.0876712,
    "ligaments.sMCL_anterior.reference_strain": 0.0370306,
    "ligaments.sMCL_middle.reference_strain": 0.0146968,
    "ligaments.sMCL_posterior.reference_strain": 0.0153901,
    "ligaments.LCL.linear_stiffness_n_per_strain": 912.752,
    "ligaments.sMCL.linear_stiffness_n_per_strain": 1335.85,
    "ligaments.LCL.femur_shift_anatomical_m.superior": -0.00285248,
    "ligaments.LCL.femur_shift_anatomical_m.anterior": 0.00203475,
    "ligaments.sMCL.femur_shift_anatomical_m.superior": -0.000202181,
    "ligaments.sMCL.femur_shift_anatomical_m.anterior": -0.00223678,
}


def test_a_lax_trial_point_needs_few_relaxation_fallbacks():
    study = load_study("tka_dual_phase")
    spec, contact = _base_parts(str(study.specimen_dir))
    model = build_laxity_model(apply_overrides(spec, LAX_POINT), study.protocol,
                               options=ModelOptions(ligament_representation="spring"), contact_model=contact)
    curves = run_laxity(model, study.protocol)
    assert sum(int(c.converged.sum()) for c in curves) >= 35
    fallbacks = [n for n in model.notes if "relaxation from its last state" in n]
    assert len(fallbacks) <= 6, fallbacks
    assert sum(int(c.iterations.sum()) for c in curves) < 50_000
    # lax, and monotone: the rotation grows in magnitude with the torque at every angle
    for c in curves:
        for side in (c.load > 0, c.load < 0):
            mag = np.abs(c.response[side])[np.argsort(np.abs(c.load[side]))]
            assert np.all(np.diff(mag) > 0)
