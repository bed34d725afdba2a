# Units SI (m, rad, N, m^2, Pa, 1). Angles: 3.3 deg = 0.0576 rad, 5 deg = 0.0873 rad, 1.6 deg = 0.0279 rad.
name: ch5_pf_squat
description: 'Implanted patellofemoral squat 0-120 deg (METHODS 9, ch. 5): 7 normal alignment and load inputs, domed (ps_tka)
  vs anatomic (ps_tka_anatomic) patellar component, 100 Monte Carlo trials each with the same draws (common random numbers:
  one seed for both cases); outputs over flexion every 10 deg; Welch t-tests between designs.'
trial:
  protocol:
    type: pf_squat
    flexion_deg:
    - 0.0
    - 10.0
    - 20.0
    - 30.0
    - 40.0
    - 50.0
    - 60.0
    - 70.0
    - 80.0
    - 90.0
    - 100.0
    - 110.0
    - 120.0
    quadriceps_n: 2000.0
    compression_n: 720.0
  outputs:
  - pf_flexion_rad
  - pf_flexion_to_tibia_rad
  - pf_tilt_lateral_rad
  - pf_spin_lateral_rad
  - pf_shift_lateral_m
  - pf_lateral_force_n
  - pf_normal_force_n
  - pf_contact_area_m2
  - pf_peak_pressure_pa
  timeout_s: 900.0
cases:
- name: domed
  specimen: ps_tka
- name: anatomic
  specimen: ps_tka_anatomic
inputs:
- name: patella_ml_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: components.patellar_component.shift_anatomical_m.medial
- name: patella_is_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: components.patellar_component.shift_anatomical_m.superior
- name: patella_fe_rad
  distribution: normal
  mean: 0.0
  sd: 0.0575958653
  target: components.patellar_component.rotate_anatomical_rad.flexion
- name: patella_tilt_rad
  distribution: normal
  mean: 0.0
  sd: 0.0575958653
  target: components.patellar_component.rotate_anatomical_rad.tilt
- name: patella_rotation_rad
  distribution: normal
  mean: 0.0
  sd: 0.0872664626
  target: components.patellar_component.rotate_anatomical_rad.spin
- name: femoral_ie_rad
  distribution: normal
  mean: 0.0
  sd: 0.027925268
  target: components.femoral_component.rotate_anatomical_rad.internal
- name: vmo_share
  distribution: normal
  mean: 0.1
  sd: 0.033
  target: loads.quadriceps_share.VMO
analyses:
- name: mc
  method: mc
  n_trials: 100
  seed: 5
report:
  compare:
  - domed
  - anatomic
