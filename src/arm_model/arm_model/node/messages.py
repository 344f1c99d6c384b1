"""ROS message builders shared by the suite's nodes (arrays and trajectories to messages)."""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


def multiarray(data, labels):
    """std_msgs/Float64MultiArray of an n-D array with labelled dimensions."""
    data = np.asarray(data, dtype=float)
    msg = Float64MultiArray()
    stride = int(np.prod(data.shape)) if data.size else 0
    for size, label in zip(data.shape, labels):
        msg.layout.dim.append(MultiArrayDimension(label=label, size=int(size), stride=stride))
        stride = stride // size if size else 0
    msg.data = data.ravel().tolist()
    return msg


def duration(t):
    """builtin_interfaces/Duration of ``t`` seconds."""
    sec = int(np.floor(t))
    return Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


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
