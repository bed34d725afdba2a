# Grood & Suntay (1983) tibiofemoral joint coordinates: the tibia relative to
# the femur. e1 is the femoral flexion (medial-lateral) axis, e3 the tibial long
# axis, e2 = e3 x e1 / |e3 x e1| the floating anterior-posterior axis.
# Signs are anatomical, so they read the same for right and left knees (the
# side is carried by the enclosing KneeKinematics message). Field names are
# those of knee_solver.core.kinematics.TibiofemoralKinematics.

float64 flexion_rad               # [rad] rotation about e1; + flexion, - hyperextension
float64 varus_rad                 # [rad] rotation about e2; + varus (adduction), - valgus
float64 internal_rad              # [rad] rotation about e3; + internal rotation of the tibia, - external
float64 medial_m                  # [m] tibial origin relative to femoral origin along e1; + medial
float64 anterior_m                # [m] ... along e2; + anterior
float64 superior_m                # [m] ... along e3; + superior (compression), - inferior (distraction)
