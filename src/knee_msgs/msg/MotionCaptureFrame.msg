# One frame of the Optotrak-style camera.

std_msgs/Header header            # stamp: simulation time the frame was exposed (latency already applied to publication); frame_id: "optotrak"
uint64 frame_number
Marker[] markers
RigidBodyPose[] bodies
