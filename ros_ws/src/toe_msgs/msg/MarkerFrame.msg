# All motion-capture markers of one frame. Positions in header.frame_id (Z up) [m].
# A marker that was not seen in this frame has NaN coordinates.

std_msgs/Header header
uint64 frame_number
string[] marker_names
geometry_msgs/Point[] positions       # same order and length as marker_names
