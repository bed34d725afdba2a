# Natural-knee laxity (seed ch. 4, METHODS 8): anterior-posterior drawer up to
# +/-134 N and internal-external torque up to +/-10 N m at 0 and 90 deg flexion,
# each after settling under a 50 N compressive load with flexion held.
#
# Boundary conditions: the rig equivalent of the seed's "all tibial DOF fixed,
# femur free". hip_is carries the 50 N compression (load mode); every other
# KKS channel is free, so the femur-tibia pose keeps all six degrees of
# freedom and only ligaments, contact, the flexion hold (settle's
# hold_flexion_rad) and the applied loads hold it. Gravity is off so the rig
# links' weight does not add to the 50 N. The seed settled at about 15 deg and
# then flexed to 0 or 90 deg; here each angle is settled directly from the
# mounting pose (quasi-static, so the path does not matter for an elastic knee).
# Loads: BodyLoad on the tibia (see knee_solver.core.protocols); SI units.
format: kneesim-laxity/1
name: natural_ap_ie
description: AP drawer +/-134 N and I-E torque +/-10 N m at 0 and 90 deg after 50 N compression (ch. 4)
flexion_deg: [0.0, 90.0]
compression_n: 50.0
gravity: false
tests:
  - name: ap_drawer
    load_kind: ap_force
    loads: [-134.0, -100.5, -67.0, -33.5, 0.0, 33.5, 67.0, 100.5, 134.0]
  - name: ie_torque
    load_kind: ie_torque
    loads: [-10.0, -7.5, -5.0, -2.5, 0.0, 2.5, 5.0, 7.5, 10.0]
