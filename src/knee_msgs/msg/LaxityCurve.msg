# One load-displacement or torque-rotation curve of a laxity test.

std_msgs/Header header
string test                       # e.g. "ie_torque", "vv_torque", "ap_drawer"
string source                     # "model" | "experiment"
float64 flexion_rad               # [rad] flexion at which the test was run
uint8 LOAD_FORCE=0                # load in N, response in m
uint8 LOAD_TORQUE=1               # load in N m, response in rad
uint8 load_kind
float64[] load                    # [N | N m] applied load per step
float64[] response                # [m | rad] resulting displacement or rotation per step
bool[] converged                  # quasi-static equilibrium reached at each step
