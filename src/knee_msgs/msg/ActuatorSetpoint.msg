# Live setpoint change for one channel (e.g. from `ros2 topic pub`).

std_msgs/Header header
string name                       # actuator channel
float64 value                     # [N | N m | m | rad] new setpoint, in the channel's current mode quantity
float64 ramp_time_s               # [s] simulation time over which to ramp from the current setpoint; 0 = step
