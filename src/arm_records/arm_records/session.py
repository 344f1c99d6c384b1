"""The session summary: ``session.yaml`` of a conversion and the ``/mocap/session`` message
of every trial bag (thesis chapter 5: the trials of a collection session, section 5.2.4,
their movement start and end, section 5.6.2, and the kinematic model fitted over them,
sections 5.4-5.5). arm_mocap writes it, arm_compare and ``arm-mocap info`` read it, all
through these records.

Lengths in metres, angles in radians, times in seconds; stamps are bag times (the trial's
first frame at ``stamp_offset``).
"""
from __future__ import annotations

from dataclasses import dataclass

from .checked import Checked, YamlRecord, opt, req

SESSION_FORMAT = "arm_mocap.session/1"
TRIAL_KINDS = ("task", "functional", "calibration", "end_calibration", "recording")


@dataclass
class Movement(Checked):
    """A trial's movement (section 5.6.2): first and last frame of the hand's speed above
    ``threshold`` (m/s), as frames, times from the first frame and bag stamps."""
    start_frame: int = req("int")
    end_frame: int = req("int")
    start_time: float = req("float")
    end_time: float = req("float")
    start_stamp: float = req("float")
    end_stamp: float = req("float")
    performance_time: float = req("float")
    threshold: float = req("float")
    complete: bool = req("bool")

    def validate(self, source=None):
        if self.end_frame < self.start_frame:
            self.fail("end_frame", f"{self.end_frame} precedes start_frame "
                      f"{self.start_frame}", source)
        if self.end_stamp < self.start_stamp:
            self.fail("end_stamp", f"{self.end_stamp} precedes start_stamp "
                      f"{self.start_stamp}", source)

    def interval(self):
        """(start, end) bag time (s) of a complete movement, else None (a trial whose
        movement runs to the end of the recording has no measured end)."""
        if not self.complete or self.end_stamp <= self.start_stamp:
            return None
        return self.start_stamp, self.end_stamp


@dataclass
class TrialEntry(Checked):
    """One trial of a session (section 5.2.4): its bag, task, frames and stamps, movement
    and, when reconstructed, its best plane and marker residuals."""
    name: str = req("str")
    kind: str = req("str")
    frames: int = req("int")
    rate: float = req("float")
    first_stamp: float = req("float")
    last_stamp: float = req("float")
    bag: str = opt("str")
    number: int = opt("int", keep_none=True)
    task: int = opt("int", keep_none=True)
    task_name: str = opt("str", keep_none=True)
    marker_file: str = opt("str")
    emg_file: str = opt("str", keep_none=True)
    recorded: str = opt("str", keep_none=True)
    duration: float = opt("float")
    movement: Movement = opt(Movement)
    plane: dict = opt("mapping")
    segments_defined: dict = opt("mapping")
    marker_residual_rms: dict = opt("mapping")
    emg_rate: float = opt("float")           # Hz of its /mocap/emg/* samples
    emg_per_frame: int = opt("int")          # samples per frame in those layouts
    emg_resampled: dict = opt("mapping")     # from_rate, method: when not as recorded
    warnings: list = opt("list[str]", factory=list)

    def validate(self, source=None):
        if self.kind not in TRIAL_KINDS:
            self.fail("kind", f"{self.kind!r} is not one of {', '.join(TRIAL_KINDS)}", source)
        if self.frames < 1:
            self.fail("frames", f"must be at least 1, got {self.frames}", source)
        if self.rate <= 0:
            self.fail("rate", f"must be positive, got {self.rate}", source)
        if self.task is not None and self.task < 1:
            self.fail("task", f"a task number is 1 or more, got {self.task}", source)
        if self.kind in ("calibration", "functional") and self.task is not None:
            self.fail("task", f"a {self.kind} trial has no task", source)

    def to_dict(self):
        d = super().to_dict()
        if self.kind == "task" and self.movement is None:
            d["movement"] = None          # a task trial states that it has no movement
        return _ordered(d, _TRIAL_ORDER)


_TRIAL_ORDER = ("name", "bag", "kind", "number", "task", "task_name", "marker_file",
                "emg_file", "recorded", "frames", "rate", "duration", "first_stamp",
                "last_stamp", "movement", "plane", "segments_defined", "marker_residual_rms",
                "emg_rate", "emg_per_frame", "emg_resampled", "warnings")


def _ordered(d, order):
    out = {k: d[k] for k in order if k in d}
    out.update({k: v for k, v in d.items() if k not in out})
    return out


@dataclass
class SessionSummary(YamlRecord):
    """A collection session: how its bags are stamped, its trials and, when the session was
    reconstructed, its kinematic model (segments, joint centres, lengths; sections
    5.4-5.5), EMG channels (section 5.4.3) and per-task statistics (section 5.6.3)."""
    WHAT = "session summary"
    FORMAT = SESSION_FORMAT

    created_by: str = req("str")
    stamp_offset: float = req("float")
    source: str = opt("str", keep_none=True)
    units: dict = opt("mapping")
    stamp_rule: str = opt("str")
    marker_rate: float = opt("float", keep_none=True)
    topics: dict = opt("mapping")
    emg_rate: float = opt("float")
    emg_per_frame: int = opt("int")
    emg_channels: list = opt("list[str]")
    emg_offset: dict = opt("mapping")
    markers: list = opt("list[str]")
    protocol: dict = opt("mapping")          # the marker protocol: name, file
    angle_sequences: str = opt("str")
    joint_angle_names: list = opt("list[str]")
    planar_names: list = opt("list[str]")
    segments: dict = opt("mapping")
    joint_centres: dict = opt("mapping")
    joint_order: list = opt("list[str]")
    segment_lengths: dict = opt("mapping")
    calibration: dict = opt("mapping")
    tasks: dict = opt("mapping")
    # the subject's body, as the lab measured it (arm-mocap convert --subject-mass/-height/
    # -sex): mass (kg), height (m), sex; what scaling a model to the subject needs
    subject: dict = opt("mapping")
    trials: list = opt("list", factory=list)
    warnings: list = opt("list[str]", factory=list)

    def validate(self, source=None):
        trials = []
        for i, tr in enumerate(self.trials):
            if isinstance(tr, TrialEntry):
                trials.append(tr)
            elif isinstance(tr, dict):
                trials.append(TrialEntry.from_dict(tr, source=f"{source or 'session'} "
                                                             f"trials[{i}]"))
            else:
                self.fail(f"trials[{i}]", f"expected a trial mapping, got "
                          f"{type(tr).__name__}", source)
        self.trials = trials
        names = [t.name for t in trials]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            self.fail("trials", f"trial name(s) {', '.join(dup)} appear more than once", source)
        if self.subject is not None:
            for k, v in self.subject.items():
                if k not in ("mass", "height", "sex"):
                    self.fail("subject", f"unknown field {k!r} (mass, height, sex)", source)
                if k == "sex" and v not in ("male", "female"):
                    self.fail("subject", f"sex must be male or female, got {v!r}", source)
                if k in ("mass", "height") and (isinstance(v, bool) or
                                                not isinstance(v, (int, float)) or not v > 0):
                    self.fail("subject", f"{k} must be a positive number, got {v!r}", source)
        if self.segment_lengths is not None:
            for k, v in self.segment_lengths.items():
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                    self.fail("segment_lengths", f"{k} must be a positive length, got {v!r}",
                              source)

    def trial(self, bag_name=None, trial_name=None, frames=None):
        """This bag's trial: by ``trial_name`` (the bag's ``arm_mocap.trial``) or the bag
        folder's name (an entry's name or bag), else the only task trial, else the only task
        trial of ``frames`` frames (a replay on topics, where the bag is not named); None when
        none or several match."""
        for want in (trial_name, bag_name):
            if want:
                for tr in self.trials:
                    if want in (tr.name, tr.bag):
                        return tr
        tasks = [tr for tr in self.trials if tr.kind == "task"]
        if len(tasks) == 1:
            return tasks[0]
        if frames:
            same = [tr for tr in tasks if tr.frames == frames]
            if len(same) == 1:
                return same[0]
        return None

