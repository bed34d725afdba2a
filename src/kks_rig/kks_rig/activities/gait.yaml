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
# - load scale 0.3 on every load (axial peak 780 N), a cadaver-safe level;
#   the seed gives no KKS gait loads.
# - axial force -> hip_is, compressive, so scale -0.3 (+ is up on the channel).
#   The knee's compressive force is larger: the quadriceps adds to it.
# - A-P force on the tibia (+ anterior) -> ankle_flexion torque about the
#   ankle pivot, 0.42 m below the knee (0.20 m tibial fixture offset + 0.22 m
#   fixture length, knee_solver/config/kks_rig.yaml): scale 0.3 * 0.42 =
#   0.126 N m per N (a + torque about +y pushes the knee end forward).
# - I-E torque (+ internal) -> ankle_ie, scale 0.3 (+ about the tibial long
#   axis is internal for a right knee; mirrored for a left knee).
# - flexion -> targets.flexion_rad, produced by the quadriceps (position
#   control) through the open-loop feedforward below alone: the flexion loop
#   of the deep knee bend (flexion_loop: true) is not closed here, its 0.05 m/s
#   travel rate limit is far below the ~0.4 m/s a 1 s swing needs.
# - Status: no bundled specimen completes this profile yet. ps_tka (as
#   tested) at heel strike, as the axial load rises to 780 N, flexes from 2 to
#   23 deg in 0.15 s, then whips into hyperextension and the run faults on the
#   ankle I-E load limit (5.5 s); stretched to a 10 s cycle with the flexion
#   loop closed it buckles from 15 to 29 deg under the 770 N axial load and
#   the patella flips at 1.7 kN of quadriceps load (issue 5).
# - ankle M-L load, ankle V-V torque and hip flexion torque 0.
# Values SI, channel signs for a right knee.
format: kneesim-activity/1
name: gait
description: ISO 14243-1-style load-control gait (approximate, unverified), loads scaled 0.3 to the KKS channels
units: {length: m, force: N, angle: rad, time: s}
cycle_s: 1.0
cycles: 3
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
  ankle_flexion:           # ISO A-P force on the tibia [N], + anterior
    mode: load
    waveform:
      type: table
      time_fraction: [0.0, 0.05, 0.1, 0.15, 0.25, 0.35, 0.45, 0.52, 0.58, 0.62, 0.7, 0.8, 1.0]
      values: [0.0, 110.0, 60.0, -50.0, -130.0, -200.0, -265.0, -200.0, -60.0, 0.0, 30.0, 20.0, 0.0]
      scale: 0.126
  ankle_ie:                # ISO I-E torque [N m], + internal
    mode: load
    waveform:
      type: table
      time_fraction: [0.0, 0.04, 0.1, 0.2, 0.3, 0.4, 0.48, 0.55, 0.6, 1.0]
      values: [0.0, -1.0, 1.0, 3.0, 5.0, 6.0, 4.0, 1.0, 0.0, 0.0]
      scale: 0.3
  quadriceps:
    mode: position
    waveform: {type: flexion_feedforward, moment_arm_m: 0.045, flexion_at_zero_travel_rad: 0.0}
  ankle_ml:
    mode: load
    waveform: {type: constant, value: 0.0}
  ankle_vv:
    mode: load
    waveform: {type: constant, value: 0.0}
  hip_flexion:
    mode: load
    waveform: {type: constant, value: 0.0}
