# One motion-capture marker (IRED) in the camera frame.

string rigid_body                 # the marker body it belongs to: femur, tibia, patella
uint32 id                         # marker number within its rigid body
bool visible                      # false when occluded (position then NaN)
geometry_msgs/Point position_m    # [m] camera frame
