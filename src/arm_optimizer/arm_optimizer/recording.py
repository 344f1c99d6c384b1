"""Record an optimizer result to an MCAP bag in rosbag2 layout (rosbags writer, no ROS needed).

Topics:
  /optimizer/trajectory  sensor_msgs/JointState         one per sample, stamped t_start + t
  /optimizer/controls    std_msgs/Float64MultiArray     one per sample, labelled controls
  /optimizer/feedback    std_msgs/Float64MultiArray     one per generation, labelled fields
  /optimizer/result      std_msgs/String                the summary as YAML, once

Written by arm_records.bagio.BagWriter (atomic, chunk CRCs; an existing target is
refused). Stamps and log times are integer ns from ``t_start_ns``: the summary at the
start, sample k at t_start + t_k, feedback at t_start + the solve's elapsed time at that
generation.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from arm_records import topics
from arm_records.bagio import BagWriter
from arm_records.layout import multiarray, named
from arm_records.stamps import seconds_to_ns
from arm_records.typestore import time_msg, typestore

FEEDBACK_FIELDS = ("generation", "best_cost", "best_final_time", "terminal_violation",
                   "dominance", "mutation_rate", "evaluations", "elapsed")


def write_result_bag(path, result, coordinates, controls, t_start_ns=None):
    """Write ``result`` (arm_optimizer.solver.SolveResult with an evaluation) to ``path``."""
    ts = typestore()
    T = ts.types
    ev = result.evaluation
    origin = int(t_start_ns) if t_start_ns is not None else 0   # integer ns throughout

    def at(t):
        return origin + seconds_to_ns(t)

    n = len(coordinates)
    with BagWriter(path, existing="refuse") as bag:
        for topic, typ in topics.OPTIMIZER_TOPICS.items():   # every topic, even if empty
            bag.connection(topic, typ)
        summary = yaml.safe_dump({**result.summary(), "coordinates": list(coordinates),
                                  "controls": list(controls)}, sort_keys=False)
        bag.write(topics.OPTIMIZER_RESULT, topics.STRING, at(0.0),
                  T[topics.STRING](data=summary))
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
                bag.write(topics.OPTIMIZER_TRAJECTORY, topics.JOINT_STATE, ns, msg)
                bag.write(topics.OPTIMIZER_CONTROLS, topics.FLOAT64_ARRAY, ns,
                          multiarray(T, ev.u[k][None, :], ["sample", named("control",
                                                                           controls)]))
        for info in result.history:
            row = [float(info.get(k, np.nan) if info.get(k) is not None else np.nan)
                   for k in FEEDBACK_FIELDS]
            ns = at(float(info.get("elapsed", 0.0)))
            bag.write(topics.OPTIMIZER_FEEDBACK, topics.FLOAT64_ARRAY, ns,
                      multiarray(T, np.array(row)[None, :],
                                 ["generation", named("field", FEEDBACK_FIELDS)]))
    return Path(path)
