# Dual-phase calibration of the implanted knee's ligaments (seed ch. 7, METHODS 8).
#
# Variables (the 16 of METHODS 8), named '<ligament or bundle>.<parameter>' as
# knee_solver.core.protocols.apply_overrides reads them; values SI (strain,
# N per unit strain, m). Initial values are the bundled ps_tka specimen's
# literature values (Appendix A3, Smith 2016 TKA set). Bounds: reference
# strain +/-0.04 and stiffness +/-60 % around them (the published
# calibration's ranges, A3); femoral attachments +/-3 mm along the femoral
# I-S and A-P axes (our choice: about the footprint radius of LCL and sMCL
# origins, i.e. the digitizing uncertainty of an attachment centre).
# A bundle's linear_stiffness_n_per_strain is the bundle total, split over its
# anterior/middle/posterior ligaments in proportion.
#
# Cost: sum of |model - experiment| I-E rotation (rad) over internal and
# external torques 5..10 N m in 1 N m steps at 30, 60 and 90 deg (36 points),
# the seed's summed differences. Phase I: spring ligaments, all 16 variables.
# Phase II: the collaterals as 2D fibre-reinforced sheets (LCL and sMCL, each
# a sheet over its anterior, middle and posterior fibres, wrapping by contact;
# seed figure 7.2c), the rest springs; the 8 strains, from phase I's optimum.
format: kneesim-calibration/1
specimen: ps_tka
protocol: tka_calibration_ie
cost:
  tests: [ie_torque]
  flexion_deg: [30.0, 60.0, 90.0]
  load_abs_min: 5.0
  load_abs_max: 10.0
  norm: sum_abs
  nonconverged_penalty: 0.0
representation: {I: spring, II: {LCL: fibre_reinforced, sMCL: fibre_reinforced}}
report:
  envelope_protocol: tka_calibration_ie
  dkb_flexion_deg: [0, 15, 30, 45, 60, 75, 90, 105, 120]
  dkb_ligaments: [sMCL_anterior, sMCL_middle, sMCL_posterior, LCL_anterior, LCL_middle, LCL_posterior]
annealing:
  seed: 7
  phases:
    - {name: I, T0: 0.5, rt: 0.5, ns: 2, nt: 2, neps: 2, eps: 1.0e-3, max_evals: 400}
    - {name: II, T0: 0.1, rt: 0.5, ns: 2, nt: 1, neps: 2, eps: 1.0e-3, max_evals: 100}
  variables:
    - {name: ligaments.ALC.reference_strain, initial: 0.064, lower: 0.024, upper: 0.104, phases: [I, II]}
    - {name: ligaments.ALC.linear_stiffness_n_per_strain, initial: 2500.0, lower: 1000.0, upper: 4000.0, phases: [I]}
    - {name: ligaments.PFL.reference_strain, initial: -0.01, lower: -0.05, upper: 0.03, phases: [I, II]}
    - {name: ligaments.PFL.linear_stiffness_n_per_strain, initial: 3000.0, lower: 1200.0, upper: 4800.0, phases: [I]}
    - {name: ligaments.LCL_anterior.reference_strain, initial: 0.06, lower: 0.02, upper: 0.1, phases: [I, II]}
    - {name: ligaments.LCL_middle.reference_strain, initial: 0.06, lower: 0.02, upper: 0.1, phases: [I, II]}
    - {name: ligaments.LCL_posterior.reference_strain, initial: 0.06, lower: 0.02, upper: 0.1, phases: [I, II]}
    - {name: ligaments.sMCL_anterior.reference_strain, initial: 0.03, lower: -0.01, upper: 0.07, phases: [I, II]}
    - {name: ligaments.sMCL_middle.reference_strain, initial: 0.03, lower: -0.01, upper: 0.07, phases: [I, II]}
    - {name: ligaments.sMCL_posterior.reference_strain, initial: 0.03, lower: -0.01, upper: 0.07, phases: [I, II]}
    - {name: ligaments.LCL.linear_stiffness_n_per_strain, initial: 1800.0, lower: 720.0, upper: 2880.0, phases: [I]}
    - {name: ligaments.sMCL.linear_stiffness_n_per_strain, initial: 2200.0, lower: 880.0, upper: 3520.0, phases: [I]}
    - {name: ligaments.LCL.femur_shift_anatomical_m.superior, initial: 0.0, lower: -0.003, upper: 0.003, phases: [I]}
    - {name: ligaments.LCL.femur_shift_anatomical_m.anterior, initial: 0.0, lower: -0.003, upper: 0.003, phases: [I]}
    - {name: ligaments.sMCL.femur_shift_anatomical_m.superior, initial: 0.0, lower: -0.003, upper: 0.003, phases: [I]}
    - {name: ligaments.sMCL.femur_shift_anatomical_m.anterior, initial: 0.0, lower: -0.003, upper: 0.003, phases: [I]}
