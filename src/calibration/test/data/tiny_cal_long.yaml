# As tiny_cal.yaml with a budget large enough that only a cancel ends it early.
format: kneesim-calibration/1
specimen: ps_tka
protocol: tiny_ie.yaml
cost: {tests: [ie_torque], flexion_deg: [30], load_abs_min: 5, load_abs_max: 10, norm: sum_abs}
representation: {I: spring}
annealing:
  seed: 3
  phases:
    - {name: I, T0: 0.05, rt: 0.5, ns: 1, nt: 1, neps: 2, eps: 1.0e-3, max_evals: 60}
  variables:
    - {name: ligaments.sMCL.linear_stiffness_n_per_strain, initial: 2200.0, lower: 880.0, upper: 3520.0, phases: [I]}
    - {name: ligaments.LCL.reference_strain, initial: 0.06, lower: 0.02, upper: 0.1, phases: [I]}
