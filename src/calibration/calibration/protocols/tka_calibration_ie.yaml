# The calibration target of seed ch. 7 (METHODS 8): I-E rotation at 30, 60 and
# 90 deg flexion under internal and external torques of 5 to 10 N m in 1 N m
# steps (the part of tka_envelope.yaml the cost compares). Each direction
# starts from the settled unloaded state and jumps to 5 N m, then ramps.
# Boundary conditions as in tka_envelope.yaml. SI units.
# settle: Newton from near equilibrium (KneeModel.settle(method='newton')): on
# ps_tka 0.7 s per evaluation of the three angles against 10.7 s by relaxation
# alone, the rotations within 0.151 deg of each other (bench_calibration.py
# --laxity-only at b005f62, one run, both side by side). stall_increments: a relaxation whose
# residual has not fallen by 10 % in 10 000 increments stops there instead of
# running its 40 000; it was set when the 9 and 10 N m external-torque steps at
# 60 deg limit-cycled with the medial condyle lifted off (ALC origin 12 mm
# anterior of the flexion axis); with the ALC on the axis every step settles.
format: kneesim-laxity/1
name: tka_calibration_ie
description: I-E torque 5-10 N m (both directions) at 30, 60, 90 deg; the dual-phase calibration cost
flexion_deg: [30.0, 60.0, 90.0]
compression_n: 50.0
gravity: false
settle: {method: newton, stall_increments: 10000}
tests:
  - name: ie_torque
    load_kind: ie_torque
    loads: [-10, -9, -8, -7, -6, -5, 5, 6, 7, 8, 9, 10]
