"""Gait-event detection: offline (zero-phase), live (causal) and synthetic recordings with known events. ROS-free; reads recordings through ``io``."""
