# Toe (metatarsophalangeal) joint impedance for one gait domain.
# Angles follow the toe_opt convention: positive toe angle = dorsiflexion
# (toes bent up relative to the foot), torque positive in the same sense.

uint8 domain_index           # 0-based index into StiffnessSchedule.setpoints
string domain_name           # e.g. "LTO_RHO" (event that opens _ event that closes)
float64 phase_start          # domain start as gait-cycle fraction [0, 1)
float64 phase_end            # domain end as gait-cycle fraction (0, 1]
float64 stiffness            # [N*m/rad]; NaN if undefined (toe angle ~ 0 throughout)
float64 equilibrium_angle    # [rad]; torque = -stiffness * (angle - equilibrium_angle)
float64 damping              # [N*m*s/rad]
bool defined                 # false when the domain's stiffness could not be identified
