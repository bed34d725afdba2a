# Calibration of the natural knee's ACL against published cadaver drawer corridors: the
# experiment is literature data (the corridor means, written by `ros2 run calibration
# corridors --specimen natural --experiment-curves FILE`), so the corridors that judge the
# result afterwards are the data it was fitted to; docs/validation/natural_rederivation.md
# says so beside the figures. The cruciate fibres have their reference strain at their
# longest on the passive path (recruitment_lengths_m, knee_solver/core/recruitment.py).
# Variables SI: the anteromedial ACL bundle's reference strain and stiffness (the bundle
# that restrains the drawer in flexion; the posterolateral one is recruited near extension
# and, with the PCL, does not identify here), and reference-strain shifts of the posterior
# capsule, oblique popliteal ligament, posteromedial capsule and collaterals, the secondary
# restraints of the drawer in extension. Start: the bundled values (deltas 0). The bundled
# knee came from this calibration and hand steps after it that kept the gait stable
# (docs/validation/natural_rederivation.md); calibrating from it refits the means, which
# leaves the narrow 0 deg band, and may loosen the oblique popliteal ligament until the gait
# hyperextends: check a result on the activities before using it.
# Cost: squared residuals in units of 0.5 mm.
format: kneesim-calibration/1
specimen: natural
protocol: natural_corridors
cost:
  tests: [ap_force]
  flexion_deg: [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0]
  load_abs_min: 5.0
  load_abs_max: 90.0
  norm: sum_sq
  resolution: {ap_force: 0.0005}
  nonconverged_penalty: 0.0
representation: {I: spring}
annealing:
  seed: 20
  phases:
    - {name: I, T0: 10.0, rt: 0.5, ns: 2, nt: 2, neps: 2, eps: 1.0e-2, max_evals: 160}
  variables:
    - {name: ligaments.amACL.reference_strain, initial: -0.028, lower: -0.06, upper: 0.04, phases: [I]}
    - {name: ligaments.amACL.linear_stiffness_n_per_strain, initial: 9810.0, lower: 1968.0, upper: 12000.0, phases: [I]}
    - {name: ligaments.LCL.reference_strain_delta, initial: 0.0, lower: -0.04, upper: 0.04, phases: [I]}
    - {name: ligaments.sMCL.reference_strain_delta, initial: 0.0, lower: -0.04, upper: 0.04, phases: [I]}
