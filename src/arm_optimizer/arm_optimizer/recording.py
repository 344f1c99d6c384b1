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


def feedback_row(info):
    """One /optimizer/feedback row (FEEDBACK_FIELDS order, NaN where a value is missing) of a
    solver callback's ``info``."""
    return np.array([float(info[k]) if info.get(k) is not None else np.nan
                     for k in FEEDBACK_FIELDS], dtype=np.float64)


FEEDBACK_LABELS = ("generation", named("field", FEEDBACK_FIELDS))


def result_records(result, coordinates, controls, t_start_ns=0):
    """The records of a result, in time order, as plain data (the one layout of the bag and
    of the optimizer_server's topics): ``(topic, t_ns, payload)`` with payload

    - OPTIMIZER_RESULT: ``{"data": YAML summary}`` (with coordinates and controls), at the start;
    - OPTIMIZER_TRAJECTORY: ``{"frame_id", "name", "position", "velocity"}`` per sample, its
      header stamp being ``t_ns``;
    - OPTIMIZER_CONTROLS: ``{"data": (1, m), "labels"}`` per sample, at the sample's ``t_ns``;
    - OPTIMIZER_FEEDBACK: ``{"data": (1, 8), "labels"}`` per generation, at ``t_start_ns`` +
      the solve's elapsed time then.
    """
    origin = int(t_start_ns or 0)                 # integer ns throughout

    def at(t):
        return origin + seconds_to_ns(t)

    summary = yaml.safe_dump({**result.summary(), "coordinates": list(coordinates),
                              "controls": list(controls)}, sort_keys=False)
    out = [(topics.OPTIMIZER_RESULT, at(0.0), {"data": summary})]
    ev = result.evaluation
    n = len(coordinates)
    if ev is not None:
        labels = ("sample", named("control", controls))
        for tk, x, u in zip(ev.tau * ev.final_time, ev.x, ev.u):
            ns = at(tk)
            out.append((topics.OPTIMIZER_TRAJECTORY, ns, {
                "frame_id": "datum", "name": list(coordinates),
                "position": np.asarray(x[:n], dtype=np.float64),
                "velocity": np.asarray(x[n:], dtype=np.float64)}))
            out.append((topics.OPTIMIZER_CONTROLS, ns,
                        {"data": np.asarray(u, dtype=np.float64)[None, :], "labels": labels}))
        if len(ev.x) != len(ev.tau) or len(ev.u) != len(ev.tau):
            raise IndexError(f"the evaluation has {len(ev.tau)} samples but "
                             f"{len(ev.x)} states and {len(ev.u)} controls")
    for info in result.history:
        out.append((topics.OPTIMIZER_FEEDBACK, at(float(info.get("elapsed", 0.0))),
                    {"data": feedback_row(info)[None, :], "labels": FEEDBACK_LABELS}))
    return sorted(out, key=lambda r: r[1])


def write_result_bag(path, result, coordinates, controls, t_start_ns=None):
    """Write ``result`` (a :class:`arm_optimizer.solution.Solution`, or anything with
    ``summary()``, ``evaluation`` and ``history``) to ``path``: :func:`result_records`."""
    T = typestore().types
    records = result_records(result, coordinates, controls, t_start_ns)
    with BagWriter(path, existing="refuse") as bag:
        for topic, typ in topics.OPTIMIZER_TOPICS.items():   # every topic, even if empty
            bag.connection(topic, typ)
        for topic, ns, payload in records:
            typ = topics.OPTIMIZER_TOPICS[topic]
            if typ == topics.STRING:
                msg = T[typ](data=payload["data"])
            elif typ == topics.JOINT_STATE:
                msg = T[typ](header=T["std_msgs/msg/Header"](stamp=time_msg(ns),
                                                              frame_id=payload["frame_id"]),
                             name=payload["name"], position=payload["position"],
                             velocity=payload["velocity"], effort=np.zeros(0))
            else:
                msg = multiarray(T, payload["data"], payload["labels"])
            bag.write(topic, typ, ns, msg)
    return Path(path)
