# Ground-truth poses and twists of the solver's bodies in the world (rig) frame.

std_msgs/Header header            # stamp: simulation time; frame_id: "world"
string[] names                    # femur, tibia, patella, quadriceps (and rig links)
geometry_msgs/Pose[] poses        # T_world_body [m]
geometry_msgs/Twist[] twists      # linear [m/s] of the body origin, angular [rad/s], world frame
