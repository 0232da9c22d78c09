"""Recordings in and out: lab files (TRC, MOT/STO, C3D), marker-set names, rosbag2 bags (bulk CDR reads). ROS-free; imports only the shared event type."""
