# Kansas Knee Simulator (KKS) rig model, format kneesim-rig/1. All values SI.
#
# The real KKS link masses, centres of mass and inertias are not published
# (METHODS Appendix A5); the values below are plausible engineering guesses
# for a servo-hydraulic rig with aluminium fixtures (sized from the lengths
# and a few kg per carriage), chosen so that the rig dynamics are slow compared
# with the knee. Damping and friction are assumed values too (the seed notes
# they affect predictions, ch. 7.4): treat them as parameters to study.
#
# Signs: q = 0 is the mounting pose. hip_is is + up (a compressive hip load is
# a negative hip_is force), quadriceps is + toward the hip (pulls the tendon,
# extends the knee), ankle_ml is + toward the subject's left, rotations are
# right handed about the axes listed in knee_solver/core/rig.py.
format: kneesim-rig/1
gravity_m_per_s2: [0.0, 0.0, -9.81]

geometry:
  femur_fixture_length_m: 0.22   # femoral potting cut to hip pivot, along the femoral axis
  tibia_fixture_length_m: 0.22   # tibial potting cut to ankle pivot, along the tibial axis

links:
  # fixture hardware only; bone and implant masses come from the specimen
  hip_sled:            {mass_kg: 12.0, com_along_axis_m: 0.0,  inertia_transverse_kg_m2: 0.10, inertia_axial_kg_m2: 0.10}
  femur_link:          {mass_kg: 6.0,  com_along_axis_m: 0.12, inertia_transverse_kg_m2: 0.060, inertia_axial_kg_m2: 0.010}  # hip bearing block, femoral pot, quadriceps housing; COM 0.12 m from hip pivot toward the knee
  quadriceps_carriage: {mass_kg: 1.5,  com_along_axis_m: 0.0,  inertia_transverse_kg_m2: 0.002, inertia_axial_kg_m2: 0.002}  # rod end and two-piece tendon clamp, COM at the femoral cut
  ankle_ml_carriage:   {mass_kg: 10.0, com_along_axis_m: 0.0,  inertia_transverse_kg_m2: 0.10, inertia_axial_kg_m2: 0.10}
  ankle_flexion_link:  {mass_kg: 4.0,  com_along_axis_m: 0.02, inertia_transverse_kg_m2: 0.020, inertia_axial_kg_m2: 0.010}
  ankle_vv_link:       {mass_kg: 2.0,  com_along_axis_m: 0.04, inertia_transverse_kg_m2: 0.006, inertia_axial_kg_m2: 0.004}
  tibia_link:          {mass_kg: 4.0,  com_along_axis_m: 0.12, inertia_transverse_kg_m2: 0.030, inertia_axial_kg_m2: 0.004}   # I-E rotary stage and tibial pot; COM 0.12 m above the ankle pivot

actuators:
  # mode: free | load | position | fixed. bandwidth_hz: -3 dB point of the
  # first-order lag from the command to the actuator output (force for load
  # channels, position demand for position channels). servo_*: gains used when
  # a channel runs in position mode. stop_*: penalty end stops at the travel limits.
  hip_is:
    mode: load
    bandwidth_hz: 15.0
    load_limit_n: 4500.0
    travel_m: [-0.50, 0.10]          # the sled drops ~0.4 m from 10 to 120 deg knee flexion
    damping_n_s_per_m: 150.0
    friction_n: 8.0
    friction_velocity_m_per_s: 0.002
    servo_stiffness_n_per_m: 2.0e+5
    servo_damping_ratio: 0.7
    stop_stiffness_n_per_m: 1.0e+6
    stop_damping_n_s_per_m: 2.0e+3
  hip_flexion:                        # free by default; 'load' makes it the fifth load channel
    mode: free
    bandwidth_hz: 15.0
    load_limit_n_m: 300.0
    travel_rad: [-1.6, 1.6]
    damping_n_m_s_per_rad: 1.0
    friction_n_m: 0.2
    friction_velocity_rad_per_s: 0.01
    servo_stiffness_n_m_per_rad: 2.0e+4
    servo_damping_ratio: 0.7
    stop_stiffness_n_m_per_rad: 1.0e+5
    stop_damping_n_m_s_per_rad: 200.0
  quadriceps:                         # position-controlled linear actuator on the femoral fixture
    mode: position
    bandwidth_hz: 8.0
    load_limit_n: 3000.0
    travel_m: [-0.12, 0.06]
    damping_n_s_per_m: 100.0
    friction_n: 5.0
    friction_velocity_m_per_s: 0.002
    servo_stiffness_n_per_m: 4.0e+5
    servo_damping_ratio: 0.8
    stop_stiffness_n_per_m: 1.0e+6
    stop_damping_n_s_per_m: 2.0e+3
  ankle_ml:
    mode: load
    bandwidth_hz: 15.0
    load_limit_n: 600.0
    travel_m: [-0.10, 0.10]
    damping_n_s_per_m: 150.0
    friction_n: 5.0
    friction_velocity_m_per_s: 0.002
    servo_stiffness_n_per_m: 1.0e+5
    servo_damping_ratio: 0.7
    stop_stiffness_n_per_m: 1.0e+6
    stop_damping_n_s_per_m: 2.0e+3
  ankle_flexion:
    mode: load
    bandwidth_hz: 15.0
    load_limit_n_m: 200.0
    travel_rad: [-1.6, 1.6]
    damping_n_m_s_per_rad: 1.0
    friction_n_m: 0.2
    friction_velocity_rad_per_s: 0.01
    servo_stiffness_n_m_per_rad: 2.0e+4
    servo_damping_ratio: 0.7
    stop_stiffness_n_m_per_rad: 1.0e+5
    stop_damping_n_m_s_per_rad: 200.0
  ankle_vv:                           # free: the ankle follows the knee's varus-valgus
    mode: free
    bandwidth_hz: 15.0
    load_limit_n_m: 100.0
    travel_rad: [-0.35, 0.35]
    damping_n_m_s_per_rad: 0.5
    friction_n_m: 0.1
    friction_velocity_rad_per_s: 0.01
    servo_stiffness_n_m_per_rad: 5.0e+3
    servo_damping_ratio: 0.7
    stop_stiffness_n_m_per_rad: 2.0e+4
    stop_damping_n_m_s_per_rad: 50.0
  ankle_ie:
    mode: load
    bandwidth_hz: 15.0
    load_limit_n_m: 40.0
    travel_rad: [-0.8, 0.8]
    damping_n_m_s_per_rad: 0.3
    friction_n_m: 0.05
    friction_velocity_rad_per_s: 0.01
    servo_stiffness_n_m_per_rad: 2.0e+3
    servo_damping_ratio: 0.7
    stop_stiffness_n_m_per_rad: 2.0e+4
    stop_damping_n_m_s_per_rad: 50.0
