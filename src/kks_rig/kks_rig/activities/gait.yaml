# Gait on the virtual Kansas Knee Simulator: heel strike, stance and swing
# with out-of-plane loads at the ankle (METHODS section 6; the seed cites
# Halloran et al. 2009 for the KKS gait but gives no numbers for it).
#
# Waveforms: the load-control gait of ISO 14243-1 (axial force, A-P force,
# I-E torque, flexion angle over a 1 s cycle), UNVERIFIED. Only the ranges
# come from METHODS Appendix A7, itself marked unverified (axial peak about
# 2600 N, flexion 0-58 deg, A-P force about -265 to +110 N, I-E torque about
# -1 to +6 N m); the curve shapes between those extremes (timing of the two
# stance peaks, swing values) are approximate and must be replaced by the
# standard's tabulated values before any quantitative use. Tables hold the
# ISO quantities (N, N m, rad) at cycle fractions (0 = heel strike, ~0.6 =
# toe off); `scale` maps them to the KKS channels.
#
# Mapping to the KKS channels (our choices, not from the seed):
# - pace: a 10 s cycle, ten times slower than walking, a quasi-static pace
#   like the deep knee bend's (the seed gives no KKS gait timing). Swing
#   flexes the knee 44 deg in 0.13 of a cycle: at 1 s that is 0.35 m/s of
#   quadriceps travel, seven times the actuator's 0.05 m/s rate limit.
# - flexion -> targets.flexion_rad, tracked by the quadriceps (position
#   control) in closed loop on the flexion the hip and ankle encoders measure
#   (flexion_loop: true, as in the deep knee bend; feedforward through the same
#   34 mm moment arm).
# - axial force -> hip_is, compressive: 150 N + 0.3 x ISO (peak 930 N, swing
#   200 N). The 0.3 is a cadaver-safe level; the 150 N floor is what lets
#   the knee flex in swing: the KKS quadriceps can only pull, so the knee
#   flexes only under the hip load, and at 0.3 x 168 N = 50 N it did not
#   (ps_tka stopped at 24 deg while the quadriceps went slack and pulled the
#   patella into a 2.8 kN jam).
# - I-E torque (+ internal) -> ankle_ie, scale 0.3 (+ about the tibial long
#   axis is internal for a right knee; mirrored for a left knee).
# - A-P force: not applied (ankle_flexion torque 0). Mapped onto the ankle
#   flexion torque (0.3 x ISO x 0.42 m, the ankle pivot's distance below the
#   knee), the stance-phase posterior force on the tibia is a hyperextending
#   moment of up to 33 N m that only the quadriceps could resist, and it only
#   pulls: ps_tka went from 10 deg into -32 deg of hyperextension at 35 % of
#   the cycle. A rig that holds flexion in position control (ISO 14243-1
#   simulators) can apply it; the table is kept below as `iso_ap_force_n`
#   (ISO A-P force on the tibia [N], + anterior) for such use.
# - ankle M-L load, ankle V-V torque and hip flexion torque 0.
# Status: ps_tka completes it (0.5 to 58.8 deg, 1.4 deg RMS from the target), and
# so do ps_tka, cr_tka and natural "as tested" (bags/reference/<specimen>_gait).
# Values SI, channel signs for a right knee.
format: kneesim-activity/1
name: gait
description: ISO 14243-1-style load-control gait (approximate, unverified) at a 10 s cycle, axial load 150 N + 0.3 x ISO, I-E torque 0.3 x ISO, no A-P force
units: {length: m, force: N, angle: rad, time: s}
cycle_s: 10.0
cycles: 1
sample_period_s: 0.01
phases:
  home_s: 2.0
  preload_s: 2.0
  settle_s: 1.0
  return_s: 2.0
targets:
  flexion_rad:             # deg: 0 6 13 17 16 10 5 5 8 16 30 44 55 58 55 40 18 4 0
    type: table
    time_fraction: [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.73, 0.78, 0.85, 0.92, 0.97, 1.0]
    values: [0.0, 0.1047198, 0.2268928, 0.296706, 0.2792527, 0.1745329, 0.0872665, 0.0872665, 0.1396263, 0.2792527, 0.5235988, 0.7679449, 0.9599311, 1.012291, 0.9599311, 0.6981317, 0.3141593, 0.0698132, 0.0]
channels:
  hip_is:                  # ISO axial force [N], two stance peaks, swing 168 N
    mode: load
    waveform:
      type: table
      time_fraction: [0.0, 0.03, 0.08, 0.13, 0.18, 0.25, 0.32, 0.4, 0.45, 0.5, 0.55, 0.6, 0.62, 1.0]
      values: [168.0, 400.0, 1800.0, 2600.0, 2100.0, 1300.0, 1100.0, 1600.0, 2000.0, 1600.0, 900.0, 300.0, 168.0, 168.0]
      scale: -0.3
      offset: -150.0
  ankle_flexion:           # A-P force not applied (see the header)
    mode: load
    waveform: {type: constant, value: 0.0}
  ankle_ie:                # ISO I-E torque [N m], + internal
    mode: load
    waveform:
      type: table
      time_fraction: [0.0, 0.04, 0.1, 0.2, 0.3, 0.4, 0.48, 0.55, 0.6, 1.0]
      values: [0.0, -1.0, 1.0, 3.0, 5.0, 6.0, 4.0, 1.0, 0.0, 0.0]
      scale: 0.3
  quadriceps:
    mode: position
    waveform: {type: flexion_feedforward, moment_arm_m: 0.034, flexion_at_zero_travel_rad: 0.0}
    flexion_loop: true
  ankle_ml:
    mode: load
    waveform: {type: constant, value: 0.0}
  ankle_vv:
    mode: load
    waveform: {type: constant, value: 0.0}
  hip_flexion:
    mode: load
    waveform: {type: constant, value: 0.0}
# ISO A-P force on the tibia [N], + anterior (approximate, unverified), for a rig
# that can apply it; not read by kneesim (see the header).
# iso_ap_force_n:
#   time_fraction: [0.0, 0.05, 0.1, 0.15, 0.25, 0.35, 0.45, 0.52, 0.58, 0.62, 0.7, 0.8, 1.0]
#   values: [0.0, 110.0, 60.0, -50.0, -130.0, -200.0, -265.0, -200.0, -60.0, 0.0, 30.0, 20.0, 0.0]
