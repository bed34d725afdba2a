# Implanted-knee passive envelope (seed ch. 7, METHODS 8): internal-external and
# varus-valgus torques at 0, 30, 60 and 90 deg flexion in 1 N m steps up to
# +/-10 N m, after settling under a 50 N compressive load with flexion held.
# In the lab the torques were applied by hand to an instrumented foot; here they
# are a torque on the tibia about its anatomical long (I-E) or A-P (V-V) axis.
# Boundary conditions as in natural_ap_ie.yaml: hip_is loaded, every other KKS
# channel free, gravity off. SI units.
format: kneesim-laxity/1
name: tka_envelope
description: I-E and V-V torque envelopes at 0, 30, 60, 90 deg in 1 N m steps (ch. 7)
flexion_deg: [0.0, 30.0, 60.0, 90.0]
compression_n: 50.0
gravity: false
tests:
  - name: ie_torque
    load_kind: ie_torque
    loads: [-10, -9, -8, -7, -6, -5, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  - name: vv_torque
    load_kind: vv_torque
    loads: [-10, -9, -8, -7, -6, -5, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
