# Small laxity protocol for tests: I-E torque +/-5 N m at 30 deg, loose tolerances.
format: kneesim-laxity/1
name: tiny_ie
flexion_deg: [30.0]
compression_n: 50.0
settle: {force_tol_n: 0.5, moment_tol_nm: 0.05, kinetic_energy_tol_j: 1.0e-5}
tests:
  - {name: ie_torque, load_kind: ie_torque, loads: [-5, 5]}
