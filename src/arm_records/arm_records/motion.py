"""The two motions the suite compares (thesis section 5.8): a predicted motion (an optimizer
result as read from its bag or topics) and an observed trial (an arm_mocap trial as read from
its bag or a replay). arm_compare builds them from either source and compares them; both
round-trip through ``to_dict``/``from_dict`` (arrays as lists).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .checked import Checked, opt, req
from .prediction import PredictionSummary

PREDICTED_FORMAT = "arm_records.predicted_motion/1"
OBSERVED_FORMAT = "arm_records.observed_trial/1"
MOVEMENT_SOURCES = ("session", "detected", "model_hand")


def _check_series(rec, t_name, names_name, *series, source=None):
    """``t`` 1-D and increasing; each (name, array, column names or None) has a row per
    sample and, when names are given, a column per name."""
    t = getattr(rec, t_name)
    if t.ndim != 1:
        rec.fail(t_name, f"must be 1-D, got shape {t.shape}", source)
    if t.size > 1 and not np.all(np.diff(t) > 0):
        rec.fail(t_name, "must increase", source)
    for name, arr, cols in series:
        if arr is None:
            continue
        if arr.ndim != 2 or arr.shape[0] != t.size:
            rec.fail(name, f"has shape {arr.shape}; expected ({t.size}, columns) for the "
                     f"{t.size} samples of {t_name}", source)
        if cols is not None and len(cols) != arr.shape[1]:
            rec.fail(name, f"has {arr.shape[1]} columns for {len(cols)} names", source)


@dataclass
class PredictedMotion(Checked):
    """An optimizer result: ``t`` (s from the start of the motion), ``q`` (N, n) rad, ``qd``
    rad/s, ``controls`` (N, m), per-generation ``feedback`` (field -> array) and the result
    ``summary`` (its ``task`` is the thesis task the motion predicts)."""
    FORMAT = PREDICTED_FORMAT

    source: str = req("str")
    t: np.ndarray = req("array")
    q: np.ndarray = req("array")
    joint_names: list = req("list[str]")
    qd: np.ndarray = opt("array", finite=False)
    controls: np.ndarray = opt("array", finite=False)
    control_names: list = opt("list[str]", factory=list)
    feedback: dict = opt("mapping[array]", finite=False)
    summary: PredictionSummary = opt(PredictionSummary)
    problem: str = opt("str")
    task: int = opt("int")
    warnings: list = opt("list[str]", factory=list)
    # the prediction is an identified criterion's: its IdentificationSummary as a mapping
    # (arm_records.identification; the bag's /identify/result)
    identification: dict = opt("mapping")

    def validate(self, source=None):
        if self.t.size < 2:
            self.fail("t", f"has {self.t.size} sample(s); a motion needs 2 or more", source)
        _check_series(self, "t", "joint_names", ("q", self.q, self.joint_names),
                      ("qd", self.qd, self.joint_names),
                      ("controls", self.controls, self.control_names or None), source=source)

    @property
    def final_time(self):
        """The summary's final time, else the trajectory's span (s)."""
        ft = self.summary.final_time if self.summary is not None else None
        if ft is not None and math.isfinite(ft) and ft > 0:
            return float(ft)
        return float(self.t[-1] - self.t[0])


@dataclass
class ObservedTrial(Checked):
    """One observed trial: angles over the whole recording (``t`` bag time, s), the
    movement's ``start``/``end`` (bag time, s; from the session summary or ``"detected"``),
    EMG envelopes (K, C) at ``emg_t`` and the subject's segment lengths (m) when known."""
    FORMAT = OBSERVED_FORMAT

    source: str = req("str")
    name: str = req("str")
    t: np.ndarray = req("array")
    q: np.ndarray = req("array")
    joint_names: list = req("list[str]")
    start: float = req("float")
    end: float = req("float")
    task: int = opt("int")
    task_name: str = opt("str")
    emg_t: np.ndarray = opt("array")
    emg: np.ndarray = opt("array", finite=False)
    emg_channels: list = opt("list[str]", factory=list)
    segment_lengths: dict = opt("mapping")
    movement_source: str = opt("str", default="session")
    warnings: list = opt("list[str]", factory=list)

    def validate(self, source=None):
        _check_series(self, "t", "joint_names", ("q", self.q, self.joint_names), source=source)
        if not self.end > self.start:
            self.fail("end", f"{self.end} is not after start {self.start}", source)
        if self.movement_source not in MOVEMENT_SOURCES:
            self.fail("movement_source", f"{self.movement_source!r} is not one of "
                      f"{', '.join(MOVEMENT_SOURCES)}", source)
        if (self.emg is None) != (self.emg_t is None):
            self.fail("emg", "emg and emg_t go together", source)
        if self.emg is not None:
            if self.emg_t.ndim != 1 or self.emg.ndim != 2 or \
                    self.emg.shape[0] != self.emg_t.size:
                self.fail("emg", f"has shape {self.emg.shape} for {self.emg_t.size} times",
                          source)
            if self.emg_channels and len(self.emg_channels) != self.emg.shape[1]:
                self.fail("emg_channels", f"{len(self.emg_channels)} names for "
                          f"{self.emg.shape[1]} channels", source)
        if self.segment_lengths is not None:
            for k in ("humerus", "forearm"):
                v = self.segment_lengths.get(k)
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                    self.fail("segment_lengths", f"{k} must be a positive length, got {v!r}",
                              source)

    @property
    def performance_time(self):
        return float(self.end - self.start)
