# Tibiofemoral and patellofemoral kinematics of one knee at one instant.
# Published by the solver (ground truth), the motion-capture node (measured)
# and bag importers (experiment), on separate topics so they can be compared.

std_msgs/Header header            # stamp: simulation time; frame_id: "femur_anatomical"

uint8 SIDE_RIGHT=0
uint8 SIDE_LEFT=1
uint8 side                        # leg side of the specimen

string source                     # "solver" | "optotrak" | "experiment"
bool valid                        # false when a body was not tracked (occlusion); fields then hold the last valid values

TibiofemoralKinematics tibiofemoral
PatellofemoralKinematics patellofemoral
