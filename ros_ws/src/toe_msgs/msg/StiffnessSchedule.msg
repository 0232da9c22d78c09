# Toe stiffness schedule produced by the toe_opt optimiser for one subject.
# One step (left toe-off to right toe-off) mapped onto the gait cycle.

std_msgs/Header header
Subject subject
string model                          # "7link" (rigid feet) or "9link" (toe joints)
string toe_model                      # "per-domain" (k_n >= 0 optimised per domain),
                                      # "passive" (one spring) or "actuated" (the paper's way)
string sequence                       # contact sequence of the solution (its domain
                                      # order: setpoints[].domain_name), e.g. "paper"
float64 speed_m_s                     # mean walking speed the solve held [m/s]; NaN when
                                      # the speed was free (the paper's formulation)
StiffnessSetpoint[] setpoints         # one per gait domain, in time order
float64 push_off_stiffness            # stiffness of the push-off domain (RTJO_RTO) [N*m/rad]
float64 passive_stiffness             # k*: optimal single passive spring [N*m/rad]; NaN if
                                      # not solved (7-link model) or not verified
bool passive_verified                 # the k* solution passed the physics check
DeviceSpring recommended_spring       # nearest buildable spring to passive_stiffness (to
                                      # push_off_stiffness when k* is not available)
float64[] profile_phase               # gait-cycle fraction of each profile sample
float64[] profile_stiffness           # time-varying stiffness [N*m/rad]; NaN where undefined
float64 cost                          # optimal cost (sum of squared torques / (m g)) [N*m^2*s/N]
string solver_status                  # IPOPT return status, e.g. "Solve_Succeeded"
bool converged                        # true if the solver reported success
bool verified                         # true if the solution passed the independent physics
                                      # check (toe_opt verify: momentum, energy, forward
                                      # simulation, contacts between the collocation points)
string verification                   # "verified", or which checks failed / "never checked"
string solution_id                    # cache key of the solution this schedule comes from
