# Controller configuration of the virtual Kansas Knee Simulator (SI units).
# One entry per actuator channel. Load channels output a force/torque demand
# to a force-demand actuator (setpoint feedforward 1, PID trims friction and
# lag); the quadriceps channel outputs a position demand to a position servo.
# Gains were tuned on the bundled rig model (knee_solver/config/kks_rig.yaml)
# for a 200 Hz control tick; change them together with the rig.
channels:
  hip_is:            # hip sled inferior-superior load [N], + superior (negative = compressive hip load)
    mode: load
    kp: 0.3
    ki: 8.0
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
    kp: 0.3
    ki: 10.0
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
