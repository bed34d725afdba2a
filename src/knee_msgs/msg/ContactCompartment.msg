# Articular contact in one compartment (elastic-foundation result).

string name                                # "medial" | "lateral" | "patellofemoral" | "post_cam" | other
bool in_contact
geometry_msgs/Vector3 force_n              # [N] contact force on the slave body (insert/tibia or patella), femur anatomical frame
geometry_msgs/Point center_of_pressure_m   # [m] in the femur anatomical frame
float64 area_m2                            # [m^2] area of slave surface in contact
float64 peak_pressure_pa                   # [Pa]
float64 max_penetration_m                  # [m] deepest overclosure
