# State of one rig actuator channel as measured by the solver's simulated
# sensors (LVDT / encoder for position, load cell for load).
# Linear channels use m, m/s and N; rotary channels use rad, rad/s and N m.

string name                       # channel: hip_is, hip_flexion, ankle_flexion, ankle_ie, ankle_ml, ankle_vv, quadriceps

uint8 KIND_LINEAR=0
uint8 KIND_ROTARY=1
uint8 kind

uint8 MODE_FREE=0                 # unactuated joint (bearing only)
uint8 MODE_LOAD=1                 # load control: setpoint is a load
uint8 MODE_POSITION=2             # position control: setpoint is a position
uint8 MODE_SAFE=3                 # safe state: actuator holds its position, load limited
uint8 mode

float64 position                  # [m | rad] measured actuator position
float64 velocity                  # [m/s | rad/s] measured actuator velocity
float64 load                      # [N | N m] measured load (load cell), + in the channel's positive direction
float64 setpoint                  # [N | N m | m | rad] setpoint being tracked, in the mode's quantity
float64 command                   # [N | N m | m | rad] last command from the controller (force or position demand)
float64 output                    # [N | N m] force or torque the actuator actually delivers (after bandwidth and friction)

uint8 FAULT_NONE=0
uint8 FAULT_LOAD_LIMIT=1
uint8 FAULT_TRAVEL_LIMIT=2
uint8 FAULT_WATCHDOG=3            # its controller stopped answering
uint8 FAULT_ESTOP=4
uint8 FAULT_COMMAND=5             # command rejected (not finite, out of range)
uint8 fault
string fault_reason
