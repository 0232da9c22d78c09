# One force plate sample: the load the subject applies to the plate, in header.frame_id
# (lab frame, Z up). Force [N], moment about the plate origin [N*m], centre of pressure [m].
# The centre of pressure is NaN when the plate is unloaded.

std_msgs/Header header
string plate_name
geometry_msgs/Vector3 force
geometry_msgs/Vector3 moment
geometry_msgs/Point center_of_pressure
float64 free_moment                   # vertical free moment about the CoP [N*m]
