"""ROS time stamps (``builtin_interfaces/Time``, or anything with ``sec`` and ``nanosec``,
as rosbags deserialises it) to and from seconds. ROS-free."""
from __future__ import annotations


def stamp_to_s(stamp) -> float:
    """A stamp's time [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def set_stamp(header, t_s: float) -> None:
    """Set ``header.stamp`` to the time ``t_s`` [s] (nanoseconds rounded, kept below 1 s)."""
    sec = int(t_s // 1)
    header.stamp.sec = sec
    header.stamp.nanosec = min(999_999_999, int(round((t_s - sec) * 1e9)))
