# The stiffness schedule mapped onto a four-state impedance controller
# (early stance, late stance, early swing, late swing), as finite-state prosthesis
# controllers consume it. Stiffness N*m/rad, angles rad, damping N*m*s/rad.
std_msgs/Header header
string solution_id
ImpedanceState[] states
