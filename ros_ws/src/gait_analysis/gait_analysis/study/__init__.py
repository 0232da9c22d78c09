"""The study side: strides and spatiotemporal parameters, preference records, statistics. ROS-free; independent of ``io`` and ``events``."""
