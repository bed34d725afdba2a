# One ligament or tendon bundle (Blankevoort 1991 fibres in parallel).

string name                       # e.g. sMCL_anterior, LCL, PT
string representation             # "spring" | "fibre_reinforced"
float64 length_m                  # [m] mean fibre path length (including wrapping)
float64 strain                    # [1] mean fibre strain (l - l0) / l0
float64 force_n                   # [N] total tensile force of the bundle
float64[] fibre_length_m          # [m] per fibre
float64[] fibre_strain            # [1] per fibre
float64[] fibre_force_n           # [N] per fibre
