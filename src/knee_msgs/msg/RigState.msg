# Sensor state of the whole rig at one control tick. In lockstep mode every
# registered controller must answer this tick with an ActuatorCommand before
# the solver integrates to the next tick.

std_msgs/Header header            # stamp: simulation time of this tick; frame_id: "rig"
uint64 tick                       # control tick number, from 0 at reset
float64 control_period_s          # [s] simulation time between ticks

uint8 RUN_IDLE=0
uint8 RUN_RUNNING=1
uint8 RUN_HOLD=2
uint8 RUN_FAULT=3
uint8 RUN_ESTOP=4
uint8 run_state
string fault_reason               # empty unless run_state is FAULT or ESTOP

ActuatorState[] actuators
