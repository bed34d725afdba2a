# Health and energy balance of the explicit solver.

std_msgs/Header header            # stamp: simulation time
uint8 MODE_LOCKSTEP=0
uint8 MODE_FREE_RUNNING=1
uint8 MODE_QUASI_STATIC=2
uint8 mode
uint64 step                       # explicit increments since reset
float64 dt_s                      # [s] current stable increment
float64 real_time_factor          # [1] simulated seconds per wall second over the last report period
float64 kinetic_energy_j          # [J]
float64 ligament_energy_j         # [J] strain energy stored in ligaments
float64 contact_energy_j          # [J] energy stored in the elastic foundations
float64 external_work_j           # [J] work done by actuators and gravity since reset
float64 added_mass_kg             # [kg] mass added by mass scaling
string specimen                   # name of the loaded specimen
