"""ROS message builders shared by the suite's nodes (arrays and trajectories to messages)."""
from __future__ import annotations

import numpy as np
from arm_records.layout import dimensions, named  # noqa: F401 (named: the labels)
from arm_records.stamps import split_seconds
from builtin_interfaces.msg import Duration
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


def multiarray(data, labels):
    """std_msgs/Float64MultiArray of an n-D array with labelled dimensions."""
    data = np.asarray(data, dtype=float)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=lab, size=size, stride=stride)
                      for lab, size, stride in dimensions(data.shape, labels)]
    msg.data = data.ravel().tolist()
    return msg


def duration(t):
    """builtin_interfaces/Duration of ``t`` seconds."""
    sec, nanosec = split_seconds(t)
    return Duration(sec=sec, nanosec=nanosec)


def joint_trajectory(names, t, x, qdd=None, stamp=None, frame_id="datum"):
    """trajectory_msgs/JointTrajectory from times t (S,), states x (S, 2n) = [q, q'] and
    optional accelerations qdd (S, n)."""
    jt = JointTrajectory()
    if stamp is not None:
        jt.header.stamp = stamp
    jt.header.frame_id = frame_id
    jt.joint_names = list(names)
    n = len(names)
    for k, tk in enumerate(t):
        pt = JointTrajectoryPoint()
        pt.positions = x[k, :n].tolist()
        pt.velocities = x[k, n:].tolist()
        if qdd is not None:
            pt.accelerations = qdd[k].tolist()
        pt.time_from_start = duration(float(tk))
        jt.points.append(pt)
    return jt
