std_msgs/Header header            # stamp: simulation time; frame_id: "femur_anatomical"
ContactCompartment[] compartments
