"""Record an optimizer result to an MCAP bag in rosbag2 layout (rosbags writer, no ROS needed).

Topics:
  /optimizer/trajectory  sensor_msgs/JointState         one per sample, stamped t_start + t
  /optimizer/controls    std_msgs/Float64MultiArray     one per sample, labelled controls
  /optimizer/feedback    std_msgs/Float64MultiArray     one per generation, labelled fields
  /optimizer/result      std_msgs/String                the summary as YAML, once

Written by arm_records.bagio.BagWriter (atomic, chunk CRCs; an existing target is
refused). Stamps and log times are integer ns on the suite's time base (the motion from
1 s, as the trial bags; see :func:`result_records`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from arm_records import topics
from arm_records.bagio import BagWriter
from arm_records.prediction import PredictionSummary
from arm_records.layout import multiarray, named
from arm_records.stamps import MOTION_ORIGIN_NS, seconds_to_ns
from arm_records.typestore import time_msg, typestore

FEEDBACK_FIELDS = ("generation", "best_cost", "best_final_time", "terminal_violation",
                   "dominance", "mutation_rate", "evaluations", "elapsed")


def feedback_row(info):
    """One /optimizer/feedback row (FEEDBACK_FIELDS order, NaN where a value is missing) of a
    solver callback's ``info``."""
    return np.array([float(info[k]) if info.get(k) is not None else np.nan
                     for k in FEEDBACK_FIELDS], dtype=np.float64)


FEEDBACK_LABELS = ("generation", named("field", FEEDBACK_FIELDS))


def is_generation_row(info):
    """Whether a solver callback's ``info`` is a GA generation: the rows the result's history
    holds and the bag records, so the only ones /optimizer/feedback carries. The other
    phases (the finish's SQP iterations, grid refinements, multistart starts) are progress
    for the action's feedback, not generations."""
    return info.get("phase", "ga") == "ga"


def result_records(result, coordinates, controls, t_start_ns=None):
    """The records of a result, in time order, as plain data (the one layout of the bag and
    of the optimizer_server's topics): ``(topic, t_ns, payload)``.

    Time base (arm_records.stamps.MOTION_ORIGIN_NS, as the trial bags): the motion starts
    at ``t_start_ns`` (default 1 s); what precedes it takes 1 ms a record, so the bag is
    the motion's length plus (generations + 1) ms:

    - OPTIMIZER_RESULT ``{"data": YAML summary}`` (with coordinates and controls), first;
    - OPTIMIZER_FEEDBACK ``{"data": (1, 8), "labels"}``, one row per generation in order,
      1 ms apart, the last 1 ms before the motion (the row's ``elapsed`` field holds the
      solve's own clock);
    - OPTIMIZER_TRAJECTORY ``{"frame_id", "name", "position", "velocity"}`` per sample at
      ``t_start_ns`` + t (the header stamp too), OPTIMIZER_CONTROLS ``{"data": (1, m),
      "labels"}`` at the same instants.
    """
    origin = MOTION_ORIGIN_NS if t_start_ns is None else int(t_start_ns)
    history = list(result.history)
    step = min(LEAD_NS, origin // (len(history) + 2)) if origin > 0 else 0

    summary = PredictionSummary.from_dict({**result.summary(), "coordinates": list(coordinates),
                                           "controls": list(controls)}).to_yaml()
    out = [(topics.OPTIMIZER_RESULT, origin - step * (len(history) + 1), {"data": summary})]
    for k, info in enumerate(history):
        out.append((topics.OPTIMIZER_FEEDBACK, origin - step * (len(history) - k),
                    {"data": feedback_row(info)[None, :], "labels": FEEDBACK_LABELS}))
    ev = result.evaluation
    n = len(coordinates)
    if ev is not None:
        if len(ev.x) != len(ev.tau) or len(ev.u) != len(ev.tau):
            raise IndexError(f"the evaluation has {len(ev.tau)} samples but "
                             f"{len(ev.x)} states and {len(ev.u)} controls")
        labels = ("sample", named("control", controls))
        for tk, x, u in zip(ev.tau * ev.final_time, ev.x, ev.u):
            ns = origin + seconds_to_ns(tk)
            out.append((topics.OPTIMIZER_TRAJECTORY, ns, {
                "frame_id": "datum", "name": list(coordinates),
                "position": np.asarray(x[:n], dtype=np.float64),
                "velocity": np.asarray(x[n:2 * n], dtype=np.float64)}))
            out.append((topics.OPTIMIZER_CONTROLS, ns,
                        {"data": np.asarray(u, dtype=np.float64)[None, :], "labels": labels}))
    return sorted(out, key=lambda r: r[1])


LEAD_NS = 1_000_000     # the spacing of the records before the motion (1 ms)


def write_result_bag(path, result, coordinates, controls, t_start_ns=None,
                     identification=None):
    """Write ``result`` (a :class:`arm_optimizer.solution.Solution`, or anything with
    ``summary()``, ``evaluation`` and ``history``) to ``path``: :func:`result_records`;
    ``identification`` (an arm_records IdentificationSummary): the prediction is an
    identified criterion's, its summary goes on /identify/result beside the result's."""
    T = typestore().types
    records = result_records(result, coordinates, controls, t_start_ns)
    kinds = dict(topics.OPTIMIZER_TOPICS)
    if identification is not None:
        kinds.update(topics.IDENTIFY_TOPICS)
        records.insert(0, (topics.IDENTIFY_RESULT, records[0][1],
                           {"data": identification.to_yaml()}))
    with BagWriter(path, existing="refuse") as bag:
        for topic, typ in kinds.items():   # every topic, even if empty
            bag.connection(topic, typ)
        for topic, ns, payload in records:
            typ = kinds[topic]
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
