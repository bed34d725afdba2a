# Deep knee bend on the virtual Kansas Knee Simulator (METHODS section 6).
#
# The seed's knee bend: knee flexion from about 10 to 110-120 deg and back,
# hip load compressive, ankle actuators holding zero internal-external torque
# and zero medial-lateral load, the quadriceps actuator in position control
# producing the flexion (ch. 6.4.1, 7.2.1). The seed gives no hip load value
# and no cycle time; the choices below are ours:
# - hip_is: constant 200 N compressive (-200 N on the channel; + is up). 200 N
#   is the default hip load of AnyBody's KKS-like model (METHODS Appendix A6).
# - cycle_s: 15 s, a quasi-static pace for a servo-hydraulic rig with a cadaver
#   (peak flexion rate pi * 100 deg / 15 s = 21 deg/s). Stretch it freely.
# - flexion: haversine 10 -> 110 -> 10 deg (zero rate at both ends).
# - quadriceps: position control in closed loop on knee flexion, as a KKS
#   operator runs it (flexion_loop: true; kks_rig/core/flexion_loop.py, gains in
#   config/controllers.yaml). The experiment node sends the flexion target
#   (ActuatorSetpoint 'knee_flexion') from the settle phase on; the quadriceps
#   controller sets its travel setpoint to the feedforward below minus a PI
#   correction on the flexion the hip and ankle flexion encoders measure
#   (ankle - hip rotation, not the solver's ground truth), with anti-windup and
#   the travel and rate limits. The feedforward is the open-loop travel through
#   a 34 mm effective tendon moment arm (travel = -0.034 m/rad * (flexion -
#   flexion at zero travel)), re-referenced by the experiment node to the
#   measured flexion and the travel at goal start; 34 mm is the mean travel per
#   radian ps_tka takes under 200 N between 10 and 100 deg. Before the settle
#   phase and from the return phase on the loop is open and the quadriceps
#   follows the feedforward alone: while the hip load comes on or off the knee
#   cannot flex under it, the loop would only slacken the quadriceps, and the
#   patella then left the trochlea (ps_tka diverged at 6.5 deg at the end of
#   the return phase with the loop closed).
# - peak 110 deg, the low end of the seed's 110-120: the deepest target that
#   completes on ps_tka and ps_tka "as tested" (112 deg reached, 1.2 deg RMS
#   from the target). A 120 deg target completes on ps_tka as tested (121.4 deg
#   reached) but not on ps_tka: its tibia drifts laterally past the ankle M-L
#   carriage's +-0.10 m travel at 117.6 deg (travel-limit fault). Before the
#   solver's patella fix (selective mass for the patella's load stiffness)
#   every 110-120 deg target diverged near the flexion reversal, the patella
#   chattering from tick to tick under ~3 kN of contact, then flipping.
#   cr_tka as tested completes it (9.7 to 111.6 deg) since its PCL was moved
#   (knee_solver/core/generate_specimens.py); natural as tested still fails at
#   90-96 deg: its patellofemoral contact (2.4 kN) sinks 2.2-2.5 mm, then
#   collapses to a small deep patch as the patella tilts off.
# - every other load channel 0 (hip flexion and ankle V-V are free on the
#   standard KKS; load control at zero is the same).
# Values SI (N, N m, m, rad, s), channel signs for a right knee.
format: kneesim-activity/1
name: deep_knee_bend
description: Knee flexion 10-110-10 deg under a constant 200 N compressive hip load, ankle I-E torque and M-L load zero
units: {length: m, force: N, angle: rad, time: s}
cycle_s: 15.0
cycles: 1
sample_period_s: 0.05      # setpoint ramps between waveform samples (< 3e-5 rad from the haversine)
phases:
  home_s: 2.0              # quadriceps to its start travel, loads to zero
  preload_s: 2.0           # hip load ramps on
  settle_s: 1.0
  return_s: 3.0            # back to the start travel, hip load off
targets:
  flexion_rad: {type: haversine, start: 0.17453293, peak: 1.9198622}  # 10 deg -> 110 deg
channels:
  quadriceps:
    mode: position
    waveform: {type: flexion_feedforward, moment_arm_m: 0.034, flexion_at_zero_travel_rad: 0.0}
    flexion_loop: true
  hip_is:
    mode: load
    waveform: {type: constant, value: -200.0}
  hip_flexion:
    mode: load
    waveform: {type: constant, value: 0.0}
  ankle_flexion:
    mode: load
    waveform: {type: constant, value: 0.0}
  ankle_ie:
    mode: load
    waveform: {type: constant, value: 0.0}
  ankle_ml:
    mode: load
    waveform: {type: constant, value: 0.0}
  ankle_vv:
    mode: load
    waveform: {type: constant, value: 0.0}
