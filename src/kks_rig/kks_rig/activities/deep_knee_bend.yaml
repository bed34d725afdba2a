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
#   (peak flexion rate pi * 90 deg / 15 s = 19 deg/s). Stretch it freely.
# - flexion: haversine 10 -> 100 -> 10 deg (zero rate at both ends).
# - quadriceps: open-loop travel from the flexion target through a 34 mm
#   effective tendon moment arm (travel = -0.034 m/rad * (flexion - flexion at
#   zero travel)), re-referenced by the experiment node to the flexion and travel
#   at goal start. 34 mm is the mean travel per radian ps_tka takes under 200 N
#   between 10 and 100 deg (45 mm overshot the target by 25 deg at 70 deg); the
#   knee lags the target by about 3 to 6 deg early and leads it by about 4 deg at
#   the peak (about 105 deg reached). Beyond ~110 deg the solver diverged on ps_tka.
# - every other load channel 0 (hip flexion and ankle V-V are free on the
#   standard KKS; load control at zero is the same).
# Values SI (N, N m, m, rad, s), channel signs for a right knee.
format: kneesim-activity/1
name: deep_knee_bend
description: Knee flexion 10-100-10 deg under a constant 200 N compressive hip load, ankle I-E torque and M-L load zero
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
  flexion_rad: {type: haversine, start: 0.17453293, peak: 1.74532925}  # 10 deg -> 100 deg
channels:
  quadriceps:
    mode: position
    waveform: {type: flexion_feedforward, moment_arm_m: 0.034, flexion_at_zero_travel_rad: 0.0}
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
