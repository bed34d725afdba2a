# Units SI (m, rad). 10 deg = 0.1745 rad.
# Tendon outputs of pf_squat (knee_solver.core.trials): pt_ = patellar tendon (PT), qt_ = quadriceps
# tendon (RF + VI), the seed's suprapatellar tendon that meets the box in deep flexion. The patellar
# ligament length factor changes the PT slack length (in this force-driven squat a longer slack length
# lets the patella ride higher under the quadriceps load: alta); a geometric alternative is
# ligaments.PT.tibia_shift_anatomical_m.superior (tubercle moved distally = longer tendon).
name: ch8_doe
description: 'Design of experiments (METHODS 9, ch. 8): patellar ligament length -10/0/+10 mm (baja, neutral, alta), patellar
  component I-S -5/0/+5 mm and F-E -10/0/+10 deg, femoral component F-E -10/0/+10 deg, full factorial (81 runs) of a PS knee
  squat; outputs minimum tendon-to-intercondylar-box distance and cumulative tendon-femoral contact region over flexion, and
  patellar flexion.'
trial:
  specimen: ps_tka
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
  - pt_box_min_distance_m
  - pt_femoral_contact_region_rad
  - qt_box_min_distance_m
  - qt_femoral_contact_region_rad
  - pf_flexion_rad
  timeout_s: 900.0
factors:
- name: pt_length_m
  target: ligaments.PT.slack_length_delta_m
  levels:
  - -0.01
  - 0.0
  - 0.01
- name: patella_is_m
  target: components.patellar_component.shift_anatomical_m.superior
  levels:
  - -0.005
  - 0.0
  - 0.005
- name: patella_fe_rad
  target: components.patellar_component.rotate_anatomical_rad.flexion
  levels:
  - -0.174532925
  - 0.0
  - 0.174532925
- name: femoral_fe_rad
  target: components.femoral_component.rotate_anatomical_rad.flexion
  levels:
  - -0.174532925
  - 0.0
  - 0.174532925
analyses:
- name: doe
  method: full_factorial
report: {}
