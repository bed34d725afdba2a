# The load points of the bundled cadaver drawer corridors (calibration/literature/
# laxity_corridors.csv, intact, cadaver): anterior force 90 N on the tibia at 0 to 100 deg
# flexion, each after settling under 50 N compression with flexion held and the other five
# degrees of freedom free (the chapter 4 study's settle; `ros2 run calibration corridors`
# builds the same protocol from the CSV). Used by config/natural_corridors.yaml.
format: kneesim-laxity/1
name: natural_corridors
description: anterior drawer 90 N at 0-100 deg after 50 N compression (the corridor points)
flexion_deg: [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0]
compression_n: 50.0
gravity: false
settle: {method: newton, approach_step_deg: 30.0, stall_increments: 10000}
tests:
  - name: ap_force
    load_kind: ap_force
    loads: [0.0, 90.0]
