"""The one rosbags type store of the suite: ROS 2 Jazzy's messages and
arm_interfaces/msg/MotionComparison (every bag the suite writes or reads is typed by it)."""
from __future__ import annotations

_STORE = None


def typestore():
    """The type store (built once per process)."""
    global _STORE
    if _STORE is None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        from .interfaces import MOTION_COMPARISON_MSG, MOTION_COMPARISON_TYPE
        store = get_typestore(Stores.ROS2_JAZZY)
        store.register(get_types_from_msg(MOTION_COMPARISON_MSG, MOTION_COMPARISON_TYPE))
        _STORE = store
    return _STORE


def types():
    """The message classes by type name (``types()["std_msgs/msg/String"]``)."""
    return typestore().types


def time_msg(ns):
    """builtin_interfaces/msg/Time of ``ns`` integer nanoseconds (exact)."""
    from .stamps import split_ns
    sec, nanosec = split_ns(ns)
    return types()["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
