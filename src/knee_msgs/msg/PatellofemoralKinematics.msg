# Patellofemoral joint coordinates (Grood-Suntay style, dissertation ch. 5):
# the patella relative to the femur. e1 is the femoral flexion axis, e3 the
# patellar inferior-superior axis, e2 the floating anterior-posterior axis.
# Signs are anatomical, identical for right and left knees.

float64 flexion_rad               # [rad] patellar flexion about e1 relative to the femur; + flexion
float64 spin_rad                  # [rad] rotation about the floating axis e2; + medial spin (superior pole moves medially)
float64 tilt_rad                  # [rad] rotation about the patellar I-S axis e3; + lateral tilt (lateral border moves posteriorly)
float64 shift_m                   # [m] patellar origin relative to femoral origin along e1; + lateral shift
float64 anterior_translation_m    # [m] ... along e2; + anterior
float64 superior_translation_m    # [m] ... along e3; + superior
float64 flexion_to_tibia_rad      # [rad] patellar flexion relative to the tibial long axis; + flexion
