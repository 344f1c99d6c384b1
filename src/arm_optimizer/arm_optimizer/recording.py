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

from arm_records import topics
from arm_records.layout import multiarray, named
from arm_records.stamps import seconds_to_ns
from arm_records.typestore import time_msg, typestore

FEEDBACK_FIELDS = ("generation", "best_cost", "best_final_time", "terminal_violation",
                   "dominance", "mutation_rate", "evaluations", "elapsed")


def write_result_bag(path, result, coordinates, controls, t_start_ns=None):
    """Write ``result`` (arm_optimizer.solver.SolveResult with an evaluation) to ``path``."""
    ts = typestore()
    T = ts.types
    path = Path(path)
    if path.exists():
        raise FileExistsError(f"bag {path} exists")
    # written as OUT/.partial-<pid>-<name>/<name> and renamed when complete: the MCAP file
    # inside is named after the bag, never after a temporary name
    tmp_parent = path.parent / f".partial-{os.getpid()}-{path.name}"
    if tmp_parent.exists():
        shutil.rmtree(tmp_parent)
    tmp_parent.mkdir(parents=True)
    tmp = tmp_parent / path.name
    ev = result.evaluation
    origin = int(t_start_ns) if t_start_ns is not None else 0   # integer ns throughout

    def at(t):
        return origin + seconds_to_ns(t)

    n = len(coordinates)
    try:
        _write(tmp, ts, T, result, ev, coordinates, controls, n, at)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(tmp_parent, ignore_errors=True)
    return path


def _write(tmp, ts, T, result, ev, coordinates, controls, n, at):
    with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = {topic: w.add_connection(topic, typ, typestore=ts)
                for topic, typ in topics.OPTIMIZER_TOPICS.items()}
        traj, ctl = conn[topics.OPTIMIZER_TRAJECTORY], conn[topics.OPTIMIZER_CONTROLS]
        fb, res = conn[topics.OPTIMIZER_FEEDBACK], conn[topics.OPTIMIZER_RESULT]
        summary = yaml.safe_dump({**result.summary(), "coordinates": list(coordinates),
                                  "controls": list(controls)}, sort_keys=False)
        w.write(res, at(0.0), ts.serialize_cdr(T[topics.STRING](data=summary),
                                                         topics.STRING))
        if ev is not None:
            t = ev.tau * ev.final_time
            for k in range(len(t)):
                ns = at(t[k])
                stamp = time_msg(ns)
                header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="datum")
                msg = T[topics.JOINT_STATE](
                    header=header, name=list(coordinates),
                    position=np.asarray(ev.x[k, :n], dtype=np.float64),
                    velocity=np.asarray(ev.x[k, n:], dtype=np.float64),
                    effort=np.zeros(0, dtype=np.float64))
                w.write(traj, ns, ts.serialize_cdr(msg, topics.JOINT_STATE))
                w.write(ctl, ns, ts.serialize_cdr(
                    multiarray(T, ev.u[k][None, :], ["sample", named("control", controls)]),
                    topics.FLOAT64_ARRAY))
        for info in result.history:
            row = [float(info.get(k, np.nan) if info.get(k) is not None else np.nan)
                   for k in FEEDBACK_FIELDS]
            ns = at(float(info.get("elapsed", 0.0)))
            w.write(fb, ns, ts.serialize_cdr(
                multiarray(T, np.array(row)[None, :],
                           ["generation", named("field", FEEDBACK_FIELDS)]),
                topics.FLOAT64_ARRAY))
