# Controller configuration of the virtual Kansas Knee Simulator (SI units).
# One entry per actuator channel. Load channels output a force/torque demand
# to a force-demand actuator (setpoint feedforward 1, PID trims friction and
# lag); the quadriceps channel outputs a position demand to a position servo.
# Gains were tuned on the bundled rig model (knee_solver/config/kks_rig.yaml)
# for a 200 Hz control tick; change them together with the rig. The load cells
# sit between each carriage and the specimen fixture (they see the carriage's
# friction, damping and inertia), so the load loops' integral action cancels
# the rig's own damping: hip_is and ankle_ml at kp 0.3 / ki 8-10 took so much of
# it that the knee rang at about 1 Hz, +-3 deg, under the flexion loop in deep
# flexion (ps_tka, 80-110 deg); kp 0.1 / ki 2 does not.
channels:
  hip_is:            # hip sled inferior-superior load [N], + superior (negative = compressive hip load)
    mode: load
    kp: 0.1
    ki: 2.0
    feedforward: 1.0
    command_min: -3000.0
    command_max: 3000.0
    rate_limit_per_s: 20000.0
    integral_limit: 500.0
    setpoint_min: -2500.0
    setpoint_max: 500.0
  hip_flexion:       # hip flexion torque [N m]; the rig's fifth load axis when configured
    mode: load
    kp: 0.2
    ki: 5.0
    command_min: -100.0
    command_max: 100.0
    integral_limit: 20.0
    setpoint_min: -50.0
    setpoint_max: 50.0
  ankle_flexion:     # ankle flexion torque [N m]
    mode: load
    kp: 0.2
    ki: 5.0
    command_min: -100.0
    command_max: 100.0
    integral_limit: 20.0
    setpoint_min: -50.0
    setpoint_max: 50.0
  ankle_ie:          # ankle internal-external torque [N m], held at zero in a deep knee bend
    mode: load
    kp: 0.3
    ki: 10.0
    command_min: -30.0
    command_max: 30.0
    integral_limit: 10.0
    setpoint_min: -20.0
    setpoint_max: 20.0
  ankle_ml:          # ankle medial-lateral load [N], held at zero in a deep knee bend
    mode: load
    kp: 0.1
    ki: 2.0
    command_min: -500.0
    command_max: 500.0
    integral_limit: 100.0
    setpoint_min: -400.0
    setpoint_max: 400.0
  ankle_vv:          # ankle varus-valgus torque [N m] (free on the standard KKS)
    mode: load
    kp: 0.2
    ki: 5.0
    command_min: -50.0
    command_max: 50.0
    integral_limit: 10.0
    setpoint_min: -30.0
    setpoint_max: 30.0
  quadriceps:        # quadriceps actuator travel [m] along the femoral shaft; + toward the hip: pulls the tendon, extends the knee
    mode: position
    kp: 0.5
    ki: 2.0
    feedforward: 1.0
    command_min: -0.10
    command_max: 0.10
    rate_limit_per_s: 0.05
    integral_limit: 0.01
    setpoint_min: -0.10
    setpoint_max: 0.10
# Outer knee flexion loop of the quadriceps channel (kks_rig/core/flexion_loop.py):
# the quadriceps stays in position control; while an activity sends a flexion
# target (ActuatorSetpoint 'knee_flexion', rad) the quadriceps travel setpoint is
#   travel = feedforward - (kp e + I),  e = target - (ankle_flexion - hip_flexion + flexion_at_mounting)
# from the hip and ankle flexion encoders, the activity's quadriceps waveform as
# the feedforward, conditional integration, then travel and rate limits.
# The plant is about -1/0.034 rad of flexion per m of travel: kp 0.02 m/rad is a
# loop gain near 0.6, ki/kp = 5 1/s an integral corner near 0.8 Hz, well below the
# 8 Hz quadriceps servo.
flexion_loop:
  kp_m_per_rad: 0.02
  ki_m_per_rad_s: 0.1
  integral_limit_m: 0.03        # [m] about 50 deg of flexion through the moment arm
  rate_limit_m_per_s: 0.05      # [m/s] the quadriceps controller's own rate limit
  travel_min_m: -0.11           # [m] inside the actuator's end stops (-0.12, 0.06)
  travel_max_m: 0.05
  flexion_at_mounting_rad: 0.0  # [rad] specimen mounting.flexion_at_mounting_rad (0 for every bundled specimen)
