"""Record an optimizer result to an MCAP bag in rosbag2 layout (rosbags writer, no ROS needed).

Topics:
  /optimizer/trajectory  sensor_msgs/JointState         one per sample, stamped t_start + t
  /optimizer/controls    std_msgs/Float64MultiArray     one per sample, labelled controls
  /optimizer/feedback    std_msgs/Float64MultiArray     one per generation, labelled fields
  /optimizer/result      std_msgs/String                the summary as YAML, once

The bag is written under a temporary name and renamed when complete, so an interrupted run
never leaves a half bag under the final name.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

FEEDBACK_FIELDS = ("generation", "best_cost", "best_final_time", "terminal_violation",
                   "dominance", "mutation_rate", "evaluations", "elapsed")

_TYPES = None


def typestore():
    global _TYPES
    if _TYPES is None:
        _TYPES = get_typestore(Stores.ROS2_JAZZY)
    return _TYPES


def _stamp(ts, t):
    sec = int(np.floor(t))
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9))
                                                   % 1_000_000_000)


def _multiarray(ts, values, labels):
    T = ts.types
    values = np.asarray(values, dtype=np.float64)
    dims, stride = [], int(values.size)
    for size, label in zip(values.shape, labels):
        dims.append(T["std_msgs/msg/MultiArrayDimension"](label=label, size=int(size),
                                                          stride=stride))
        stride = stride // size if size else 0
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0)
    return T["std_msgs/msg/Float64MultiArray"](layout=layout, data=values.ravel())


def write_result_bag(path, result, coordinates, controls, t_start_ns=None):
    """Write ``result`` (arm_optimizer.solver.SolveResult with an evaluation) to ``path``."""
    ts = typestore()
    T = ts.types
    path = Path(path)
    if path.exists():
        raise FileExistsError(f"bag {path} exists")
    tmp = path.with_name(path.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    ev = result.evaluation
    t0 = (t_start_ns if t_start_ns is not None else 0) / 1e9
    n = len(coordinates)
    with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        traj = w.add_connection("/optimizer/trajectory", "sensor_msgs/msg/JointState",
                                typestore=ts)
        ctl = w.add_connection("/optimizer/controls", "std_msgs/msg/Float64MultiArray",
                               typestore=ts)
        fb = w.add_connection("/optimizer/feedback", "std_msgs/msg/Float64MultiArray",
                              typestore=ts)
        res = w.add_connection("/optimizer/result", "std_msgs/msg/String", typestore=ts)
        summary = yaml.safe_dump({**result.summary(), "coordinates": list(coordinates),
                                  "controls": list(controls)}, sort_keys=False)
        w.write(res, int(t0 * 1e9), ts.serialize_cdr(T["std_msgs/msg/String"](data=summary),
                                                     "std_msgs/msg/String"))
        if ev is not None:
            t = ev.tau * ev.final_time
            for k in range(len(t)):
                stamp = _stamp(ts, t0 + t[k])
                header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="datum")
                msg = T["sensor_msgs/msg/JointState"](
                    header=header, name=list(coordinates),
                    position=np.asarray(ev.x[k, :n], dtype=np.float64),
                    velocity=np.asarray(ev.x[k, n:], dtype=np.float64),
                    effort=np.zeros(0, dtype=np.float64))
                ns = int(round((t0 + t[k]) * 1e9))
                w.write(traj, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
                w.write(ctl, ns, ts.serialize_cdr(
                    _multiarray(ts, ev.u[k][None, :], ["sample", "control:" + ",".join(
                        controls)]), "std_msgs/msg/Float64MultiArray"))
        for info in result.history:
            row = [float(info.get(k, np.nan) if info.get(k) is not None else np.nan)
                   for k in FEEDBACK_FIELDS]
            ns = int(round((t0 + float(info.get("elapsed", 0.0))) * 1e9))
            w.write(fb, ns, ts.serialize_cdr(
                _multiarray(ts, np.array(row)[None, :],
                            ["generation", "field:" + ",".join(FEEDBACK_FIELDS)]),
                "std_msgs/msg/Float64MultiArray"))
    os.replace(tmp, path)
    return path
