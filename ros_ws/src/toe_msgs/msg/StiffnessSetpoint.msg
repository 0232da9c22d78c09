# Toe (metatarsophalangeal) joint impedance for one gait domain.
# Angles follow the toe_opt convention: positive toe angle = dorsiflexion
# (toes bent up relative to the foot), torque positive in the same sense.

uint8 domain_index           # 0-based index into StiffnessSchedule.setpoints
string domain_name           # e.g. "LTO_RHO" (event that opens _ event that closes)
float64 phase_start          # domain start as gait-cycle fraction [0, 1)
float64 phase_end            # domain end as gait-cycle fraction (0, 1]
float64 stiffness            # [N*m/rad], always finite and >= 0 (see defined, held_flat)
float64 equilibrium_angle    # [rad]; torque = -stiffness * (angle - equilibrium_angle)
float64 damping              # [N*m*s/rad]
bool defined                 # false when the domain's stiffness could not be identified
                             # (actuated toe: angle ~ 0, or a negative -tau/theta); the
                             # stiffness sent is then the nearest defined domain's value
bool held_flat               # true when the stance foot's toe is held flat on the ground in
                             # this domain: the spring is not deflected by the stance toe, the
                             # value acts on the other (swinging) foot's toe only
