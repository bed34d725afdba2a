# A rigid marker body's pose reconstructed from its markers.

string name                       # femur, tibia, patella
bool valid                        # false when fewer than 3 markers were visible
uint32 markers_used
float64 fit_rms_m                 # [m] RMS residual of the least-squares marker fit
geometry_msgs/Pose pose           # T_camera_body: the body's marker frame in the camera frame [m]
