# One state of a finite-state impedance controller (e.g. early/late stance, early/late swing).
string name
float64 stiffness           # [N*m/rad]
float64 equilibrium_angle   # [rad]
float64 damping             # [N*m*s/rad]
float64 phase_start         # gait-cycle fraction [0, 1)
float64 phase_end           # gait-cycle fraction (0, 1]
