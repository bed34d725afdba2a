# A controller's command to its actuator for one control tick.

std_msgs/Header header            # stamp: simulation time of the tick answered
string name                       # actuator channel (see ActuatorState.name)
uint64 tick                       # the RigState.tick this command answers
uint8 mode                        # ActuatorState.MODE_*
float64 command                   # [N | N m] force demand (load mode) or [m | rad] position demand (position mode)
float64 setpoint                  # [N | N m | m | rad] the setpoint the controller tracks (recorded for tracking error)
