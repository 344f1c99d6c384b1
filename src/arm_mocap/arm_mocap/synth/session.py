"""A complete synthetic session in the thesis's protocol (section 5.2.5) and formats.

``generate_session(seed)``: one subject; a calibration trial (arm relaxed alongside, all
markers in view), a background EMG recording, the 9 tasks x 5 trials in a randomised order
(Table 5.1; ``order="thesis"`` uses the printed one), an end-calibration trial. Markers at
80 Hz with soft-tissue artefact (worst on the humerus), noise and occlusions; 8 EMG channels
at 2400 Hz. ``write_session(session, dir)`` writes the NDI files in the lab's naming scheme
(``c#001.cal``, ``o#001.cal``, ``o#001.0mg``, ``c#001.tsk`` ... ``c#045.tsk``, ``o#...``,
``c#001.end``, ``o#001.end``; with ``naming="thesis"`` as Table B.3 writes them, ``c#.cal``,
``c#rom.tsk`` (a range-of-motion trial), ``c#001.tsk`` ..., ``c#.end``, ``o#.0mg``),
``trial_list.yaml`` (trial number -> task, as Table 5.1) and
the ground truth beside them: ``truth.json`` (everything, with per-frame arrays) and
``truth.yaml`` (the same without the arrays).

Every random draw comes from ``numpy.random.SeedSequence(seed)``: the same seed gives the
same session, byte for byte.
"""
from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.naming import trial_filename
from ..io.ndi import write_ndi
from ..protocol import (EMG_CHANNELS, EMG_PER_FRAME, MARKER_RATE, TABLE_5_1, TASKS,
                        TRIALS_PER_TASK, task_of)
from ..reconstruction.planar import Plane, plane_axes, planar_angles
from . import emg as emg_mod
from .kinematics import forward, observe
from .motion import rom_motion, shoulder_rotation, static_motion, task_motion
from .subject import make_subject

SESSION_START = _dt.datetime(1998, 11, 7, 9, 30, 0)    # section 5.5
NAMINGS = ("numbered", "thesis")


@dataclass(frozen=True)
class TrueTiming:
    """When a generated task trial moves, from the generator's own motion (s from the trial's
    first frame): ``onset``/``offset`` of the minimum-jerk profile it generated, and the
    instants the true wrist centre's speed first rises above and last falls below
    ``fraction`` of its peak (linear interpolation between frames; the instants section
    5.6.2's rule aims at, without its smoothing or run lengths)."""
    onset: float
    offset: float
    threshold_start: float
    threshold_end: float
    peak_speed: float              # mm/s, of the true wrist centre
    fraction: float = 0.05

    @property
    def performance_time(self):
        """The 5 %-of-peak span (s): what the thesis's performance time measures."""
        return self.threshold_end - self.threshold_start

    def to_dict(self):
        return {"onset_s": self.onset, "offset_s": self.offset,
                "threshold_start_s": self.threshold_start,
                "threshold_end_s": self.threshold_end, "fraction": self.fraction,
                "peak_wrist_speed_mm_s": self.peak_speed}


def true_timing(motion, pose, rate, fraction=0.05, min_run=6):
    """:class:`TrueTiming` of a generated task trial (its truth, not the detector's): the
    instants the true wrist centre's speed crosses ``fraction`` of its peak, upward at the
    start of the first run of more than five frames above it (section 5.6.2's "for more than
    five continuous time frames": the counter movement's brief backward swing, whose speed
    falls to nought where it reverses, does not start the movement unless it lasts), and
    downward at the end of the last such run."""
    wrist = pose.joints["wrist"]
    v = np.linalg.norm(np.gradient(wrist, 1.0 / rate, axis=0), axis=1)
    thr = fraction * float(v.max())
    above = v > thr
    runs = [k for k in range(len(v) - min_run + 1) if above[k:k + min_run].all()]
    i = runs[0]
    while i > 0 and above[i - 1]:
        i -= 1
    j = runs[-1] + min_run - 1
    while j < len(v) - 1 and above[j + 1]:
        j += 1
    start = i - (v[i] - thr) / (v[i] - v[i - 1]) if i > 0 else 0.0
    end = j + (v[j] - thr) / (v[j] - v[j + 1]) if j < len(v) - 1 else float(len(v) - 1)
    return TrueTiming(onset=float(motion.onset), offset=float(motion.offset),
                      threshold_start=float(start) / rate, threshold_end=float(end) / rate,
                      peak_speed=float(v.max()), fraction=fraction)


@dataclass
class SynthTrial:
    number: int
    kind: str                      # task / calibration / end_calibration
    task: int = None
    repetition: int = None
    motion: object = None
    pose: object = None
    observed: np.ndarray = None    # (F, 18, 3) mm, NaN hidden
    activation: np.ndarray = None  # (F, 8)
    emg: np.ndarray = None         # (F * 30, 8) V
    timing: object = None          # TrueTiming of a task trial (the generator's own)
    plane_normal: np.ndarray = None
    planar: np.ndarray = None      # (F, 2) true q1, q2 (planar tasks)
    start_time: _dt.datetime = None
    stem: str = None               # the file stem when not the number (c#.cal, c#rom.tsk)

    @property
    def ext(self):
        return {"task": "tsk", "functional": "tsk", "calibration": "cal",
                "end_calibration": "end"}[self.kind]

    @property
    def file_stem(self):
        """Table B.3's ``*`` of its files: the number (``001``) unless ``stem`` is set."""
        return self.stem if self.stem is not None else f"{self.number:03d}"

    @property
    def marker_file(self):
        return trial_filename("c", self.file_stem, self.ext)

    @property
    def emg_file(self):
        return trial_filename("o", self.file_stem, self.ext)

    @property
    def name(self):
        """The trial's id, as arm_mocap names what it converts (``trial_004``,
        ``functional_rom``, ``calibration``)."""
        from ..io.naming import parse_name
        return parse_name(self.marker_file).trial_id

    @property
    def n_frames(self):
        return int(self.observed.shape[0])


@dataclass
class SynthSession:
    seed: int
    subject: object
    amplifier: object
    trials: list
    background: np.ndarray          # (N, 8) V
    order: list                     # task of each task trial 1..45
    rate: float = MARKER_RATE
    options: dict = field(default_factory=dict)

    def trial(self, name):
        for t in self.trials:
            if t.name == name:
                return t
        raise KeyError(name)

    @property
    def task_trials(self):
        return [t for t in self.trials if t.kind == "task"]


def _planar_truth(trial, subject):
    """True plane normal and q1, q2 of a planar task trial, from the generator's parameters:
    the shoulder turns about one axis (fixed in the clavicle, which is held), the plane
    normal, and the elbow's flexion axis is parallel to it."""
    m = trial.motion
    p0, p1 = m.params["start"], m.params["end"]
    R0 = shoulder_rotation(p0["phi"], p0["alpha"], p0["psi"], p0["yaw"])
    R1 = shoulder_rotation(p1["phi"], p1["alpha"], p1["psi"], p1["yaw"])
    v = (R0.inv() * R1).as_rotvec()
    axis_clav = R0.apply(v / np.linalg.norm(v))
    Gc = trial.pose.G["clavicle"]
    normal = Gc[0] @ axis_clav
    n, x, y = plane_axes(normal)
    plane = Plane(n, x, y, residual=0.0)
    J = trial.pose.joints
    return n, planar_angles(J["shoulder"], J["elbow"], J["wrist"], plane)


def generate_session(seed, order="random", trials_per_task=TRIALS_PER_TASK, tasks=None,
                     noise_mm=0.4, occlusion=True, sta_scale=1.0, variability=1.0,
                     rate=MARKER_RATE, naming="numbered", profiles=None, criterion=None):
    """A :class:`SynthSession` (see the module docstring). ``naming="thesis"``: the files
    as Table B.3 writes them (``c#.cal``, ``c#.end``, ``o#.0mg``) and a range-of-motion trial
    ``c#rom.tsk`` after the calibration (a functional trial, no task); the other trials are
    those of the numbered session of the same seed. ``profiles``: {task: profile} for
    planar tasks whose motion a criterion gives (motion.spec_motion); ``criterion``: what
    generated them (a mapping), recorded in the truth."""
    if naming not in NAMINGS:
        raise ValueError(f"naming must be one of {', '.join(NAMINGS)}, got {naming!r}")
    seed = int(seed)
    ss = np.random.SeedSequence(seed)
    s_subject, s_amp, s_order, s_trials = ss.spawn(4)
    subject = make_subject(np.random.default_rng(s_subject))
    amp = emg_mod.make_amplifier(np.random.default_rng(s_amp))
    tasks = list(tasks) if tasks is not None else sorted(TASKS)
    for t in tasks:
        task_of(t)
    if order == "thesis":
        if sorted(tasks) != sorted(TASKS) or trials_per_task != TRIALS_PER_TASK:
            raise ValueError("order='thesis' (Table 5.1) needs all 9 tasks x 5 trials")
        seq = list(TABLE_5_1)
    elif order == "random":
        # section 5.2.5: a list of tasks x trials, drawn at random without replacement
        seq = [t for t in tasks for _ in range(trials_per_task)]
        seq = [seq[i] for i in np.random.default_rng(s_order).permutation(len(seq))]
    else:
        raise ValueError(f"order must be 'random' or 'thesis', got {order!r}")
    n_trials = len(seq) + 3
    trial_seeds = s_trials.spawn(n_trials)
    rom_seed = s_trials.spawn(1)[0]      # after the others: they stay those of "numbered"
    thesis = naming == "thesis"
    trials = []
    clock = SESSION_START
    reps = {}

    def finish(trial, rng, load):
        pose = forward(subject, trial.motion)
        trial.pose = pose
        trial.observed = observe(pose, rng, noise_mm=noise_mm,
                                 occlusion=occlusion and trial.kind == "task",
                                 sta_scale=sta_scale)
        trial.activation = emg_mod.activations(pose, subject, rate, load_kg=load)
        trial.emg = emg_mod.raw_emg(trial.activation, amp, rng, rate)
        trial.timing = (true_timing(trial.motion, pose, rate) if trial.kind == "task"
                        else None)
        trial.start_time = clock
        trials.append(trial)

    rng = np.random.default_rng(trial_seeds[0])
    finish(SynthTrial(1, "calibration", motion=static_motion(rng, rate),
                      stem="" if thesis else None), rng, 0.0)
    rng_bg = np.random.default_rng(trial_seeds[1])
    background = emg_mod.background_emg(amp, rng_bg, rate, int(2.0 * rate))
    if thesis:
        rom_clock, clock = clock, clock + _dt.timedelta(minutes=2)
        rng = np.random.default_rng(rom_seed)
        finish(SynthTrial(None, "functional", motion=rom_motion(rng, rate, variability),
                          stem="rom"), rng, 0.0)
        clock = rom_clock
    for i, task in enumerate(seq):
        clock = clock + _dt.timedelta(minutes=5)
        rng = np.random.default_rng(trial_seeds[2 + i])
        reps[task] = reps.get(task, 0) + 1
        tr = SynthTrial(i + 1, "task", task=int(task), repetition=reps[task],
                        motion=task_motion(task, rng, rate, variability,
                                           (profiles or {}).get(int(task))))
        finish(tr, rng, TASKS[task].load_kg)
        if tr.motion.planar:
            tr.plane_normal, tr.planar = _planar_truth(tr, subject)
    clock = clock + _dt.timedelta(minutes=5)
    rng = np.random.default_rng(trial_seeds[-1])
    finish(SynthTrial(1, "end_calibration", motion=static_motion(rng, rate),
                      stem="" if thesis else None), rng, 0.0)
    return SynthSession(seed=seed, subject=subject, amplifier=amp, trials=trials,
                        background=background, order=seq, rate=float(rate),
                        options={"order": order, "trials_per_task": trials_per_task,
                                 "tasks": tasks, "noise_mm": noise_mm, "occlusion": occlusion,
                                 "sta_scale": sta_scale, "variability": variability,
                                 "naming": naming, "criterion": criterion})


# ----------------------------------------------------------------------------- writing
def _header_fields(session, trial_time, description):
    return dict(user_comment=f"arm_mocap synthetic subject, seed {session.seed}"[:60],
                description=description[:30], time=trial_time.strftime("%H:%M:%S"),
                date=trial_time.strftime("%d/%m/%y"))


def _r(a, nd):
    a = np.round(np.asarray(a, float), nd)
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in a] \
        if a.ndim == 2 else [None if not np.isfinite(v) else float(v) for v in a]


def truth_dict(session, arrays=True):
    """The ground truth of a session as plain data (``arrays=False``: no per-frame arrays)."""
    trials = []
    for t in session.trials:
        d = {"name": t.name, "kind": t.kind, "number": t.number, "marker_file": t.marker_file,
             "emg_file": t.emg_file, "frames": t.n_frames,
             "start_time": t.start_time.isoformat()}
        if t.kind == "task":
            d.update(task=t.task, task_name=TASKS[t.task].name, repetition=t.repetition,
                     timing=t.timing.to_dict(),
                     profile=t.motion.params.get("profile", "minimum_jerk"))
        if t.planar is not None:
            d["plane_normal"] = [float(x) for x in t.plane_normal]
        if arrays:
            d["joint_centres_mm"] = {j: _r(p, 2) for j, p in t.pose.joints.items()}
            if t.planar is not None:
                d["planar_rad"] = {"q1": _r(t.planar[:, 0], 6), "q2": _r(t.planar[:, 1], 6)}
            d["activation"] = {"channels": list(EMG_CHANNELS), "values": _r(t.activation, 4)}
        trials.append(d)
    return {
        "format": "arm_mocap.synth.truth/2",
        "seed": session.seed,
        "options": session.options,
        "marker_rate": session.rate,
        "emg_rate": session.rate * EMG_PER_FRAME,
        "emg_channels": list(EMG_CHANNELS),
        "subject": session.subject.to_dict(),
        "amplifier": session.amplifier.to_dict(),
        "order": [int(x) for x in session.order],
        "trials": trials,
        "notes": ("Lengths in mm, angles in rad. Joint centres: laboratory frame (X anterior, "
                  "Y up, Z right). planar_rad: q1, q2 as in bio_arm, for the planar tasks "
                  "(1, 2, 7), in the plane of the true normal. timing (s from the trial's first "
                  "frame): onset/offset of the generated minimum-jerk movement, and the "
                  "instants the true wrist centre's speed crosses 5 % of its peak."),
    }


def write_session(session, directory):
    """Write the session's NDI files, trial_list.yaml, truth.json and truth.yaml."""
    import yaml

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    rate = session.rate
    emg_rate = rate * EMG_PER_FRAME
    written = []
    for t in session.trials:
        desc = (f"task {t.task} trial {t.repetition}" if t.kind == "task"
                else "range of motion" if t.kind == "functional" else t.kind.replace("_", " "))
        hf = _header_fields(session, t.start_time, desc)
        written.append(write_ndi(d / t.marker_file, t.observed, rate, kind="3d", **hf))
        written.append(write_ndi(d / t.emg_file, t.emg, emg_rate, kind="analog", **hf))
    cal = session.trials[0]
    bg_time = cal.start_time + _dt.timedelta(minutes=1)
    bg_stem = "" if session.options.get("naming") == "thesis" else 1
    written.append(write_ndi(d / trial_filename("o", bg_stem, "0mg"), session.background,
                             emg_rate,
                             kind="analog",
                             **_header_fields(session, bg_time, "background EMG")))
    trial_list = {
        "description": "trial number -> task (section 5.2.4), the collection order (Table 5.1)",
        "source": f"arm_mocap synthetic session, seed {session.seed}",
        "trials": {int(t.number): int(t.task) for t in session.task_trials},
    }
    (d / "trial_list.yaml").write_text(yaml.safe_dump(trial_list, sort_keys=False))
    (d / "truth.json").write_text(json.dumps(truth_dict(session, arrays=True)))
    (d / "truth.yaml").write_text(yaml.safe_dump(truth_dict(session, arrays=False),
                                                 sort_keys=False))
    return written
