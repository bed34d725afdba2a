# Patellofemoral joint coordinates (Grood-Suntay style, dissertation ch. 5):
# the patella relative to the femur. e1 is the femoral flexion axis, e3 the
# patellar inferior-superior axis, e2 the floating anterior-posterior axis.
# Signs are anatomical, identical for right and left knees. Field names are
# those of knee_solver.core.kinematics.PatellofemoralKinematics.

float64 flexion_rad               # [rad] patellar flexion about e1 relative to the femur; + flexion
float64 tilt_lateral_rad          # [rad] about the patellar I-S axis e3; + anterior face turning lateral
float64 spin_lateral_rad          # [rad] about the floating A-P axis e2; + distal pole moving lateral
float64 shift_lateral_m           # [m] patellar origin relative to femoral origin along e1; + lateral
float64 anterior_m                # [m] ... along e2; + anterior
float64 superior_m                # [m] ... along e3; + superior
float64 flexion_to_tibia_rad      # [rad] patellar flexion relative to the tibial long axis; + flexion
