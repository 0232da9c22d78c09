# Toe stiffness schedule produced by the toe_opt optimiser for one subject.
# One step (left toe-off to right toe-off) mapped onto the gait cycle.

std_msgs/Header header
Subject subject
string model                          # "7link" (rigid feet) or "9link" (toe joints)
StiffnessSetpoint[] setpoints         # one per gait domain, in time order
float64 push_off_stiffness            # representative push-off stiffness [N*m/rad]
DeviceSpring recommended_spring       # nearest buildable spring to push_off_stiffness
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
