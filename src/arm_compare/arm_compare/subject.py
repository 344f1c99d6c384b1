"""The subject's task: where the subject's movements of a task started and ended, and how long
they took, from the observed trials, as a problem file the optimizer solves.

The thesis took its task's start and end points from its subject's reconstructed rotations and
link lengths (eq. 4.27, section 5.3.4), not from a fixed posture. Here, per trial, the planar
joint angles (q1, q2; section 5.8.1) at the movement's start and end (the session summary's
movement, section 5.6.2), the joint rates at the start, and the performance time; over the
trials their means. :meth:`SubjectTask.problem` writes them into a problem file that
``extends`` a built-in problem: ``x0`` from the mean start (posture and rates), the terminal
target posture from the mean end (the hand at rest where the subject's mean end posture puts
it), and a ``subject`` section saying where they came from (every trial's values), so that
the prediction's bag records its task with it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import CompareError

#: frames either side of the movement's start over which its rates are fitted (a line)
RATE_HALF_WINDOW = 3


@dataclass
class TrialTask:
    """One trial's task: its name, the posture (rad) and rates (rad/s) at the movement's start,
    the posture at its end, and its performance time (s)."""
    name: str
    start: np.ndarray
    start_rate: np.ndarray
    end: np.ndarray
    duration: float


@dataclass
class SubjectTask:
    """The task of a set of trials (one thesis task, section 5.2.4): each trial's, and their
    means (:attr:`start`, :attr:`start_rate`, :attr:`end`, :attr:`duration`)."""
    task: int | None
    joint_names: list
    trials: list = field(default_factory=list)
    segment_lengths: dict | None = None

    @property
    def start(self):
        return np.mean([t.start for t in self.trials], axis=0)

    @property
    def start_rate(self):
        return np.mean([t.start_rate for t in self.trials], axis=0)

    @property
    def end(self):
        return np.mean([t.end for t in self.trials], axis=0)

    @property
    def duration(self):
        return float(np.mean([t.duration for t in self.trials]))

    def without(self, name):
        """The same task without trial ``name`` (leave-one-trial-out)."""
        rest = [t for t in self.trials if t.name != name]
        if len(rest) == len(self.trials):
            raise CompareError(f"no trial {name!r} among {[t.name for t in self.trials]}")
        if not rest:
            raise CompareError(f"without {name!r} no trial is left")
        return SubjectTask(self.task, list(self.joint_names), rest, self.segment_lengths)

    def summary(self):
        """The problem file's ``subject`` section: the trials and their values (deg, s)."""
        deg = np.degrees
        return {
            "task": self.task, "trials": [t.name for t in self.trials],
            "joints": list(self.joint_names),
            "start_posture": [float(v) for v in self.start],
            "start_rate": [float(v) for v in self.start_rate],
            "end_posture": [float(v) for v in self.end],
            "duration": self.duration,
            "durations": [float(t.duration) for t in self.trials],
            "start_postures_deg": [[round(float(v), 3) for v in deg(t.start)]
                                   for t in self.trials],
            "end_postures_deg": [[round(float(v), 3) for v in deg(t.end)]
                                 for t in self.trials],
        }

    def problem(self, base, name=None, duration_tolerance=None, body=None, strength=None):
        """A problem file (mapping) that ``extends`` the built-in problem ``base`` (or, for
        a mapping, is that problem file) with this task: ``x0`` the mean start posture and
        rates (the base's other states, activations say, kept), the terminal condition the
        hand at rest at the mean end posture (kind
        end_effector with that target_posture, the base's weight), the ``subject`` section.
        ``duration_tolerance`` (a fraction, e.g. 0.02): the final time held within that
        fraction of the mean duration (the observed duration as a constraint), else the
        base's final-time bounds. ``body`` (arm_model.scaling.Body): the model scaled to the
        subject (``params``: de Leva's masses and inertias, the subject's segment lengths,
        muscle points and rest lengths scaled; ``strength``: 'mass' scales the muscles'
        forces too), recorded in the ``subject`` section. CompareError if the base's model
        does not have the trials' joints as its coordinates."""
        from arm_optimizer.definitions import builtin_spec, expand_extends
        from arm_optimizer.errors import ProblemError

        try:
            spec = expand_extends(dict(base)) if isinstance(base, dict) else \
                builtin_spec(base)
        except ProblemError as exc:
            raise CompareError(str(exc)) from None
        base_name = str(spec.get("name", "problem")) if isinstance(base, dict) else base
        coords = _coordinates(spec["model"])
        if list(coords) != list(self.joint_names):
            raise CompareError(
                f"problem {base_name}'s model {spec['model']} has coordinates "
                f"{coords or 'of its own (an imported model)'}, not "
                f"the trials' {list(self.joint_names)}: the subject's task is given in the "
                "trials' planar angles, for a model whose coordinates they are (bio_arm's)")
        n = len(coords)
        x0 = [float(v) for v in spec.get("x0", [0.0] * (2 * n))]
        x0[:n] = [float(v) for v in self.start]
        x0[n:2 * n] = [float(v) for v in self.start_rate]
        term = dict(spec.get("terminal") or {})
        term.update({"kind": "end_effector", "target_posture": [float(v) for v in self.end]})
        term.pop("target", None)
        # extends a built-in by name; a problem given as a mapping is written out whole
        out = {"extends": base} if not isinstance(base, dict) else dict(spec)
        out.update({
            "name": name or f"{base_name}_subject",
            "description": (f"{spec.get('description', base_name)}; the subject's task: "
                            f"start, end and duration of {len(self.trials)} trial(s) "
                            f"({', '.join(t.name for t in self.trials)})"),
            "x0": x0, "terminal": term, "subject": self.summary()})
        if body is not None:
            from arm_model.errors import ModelError
            from arm_model.model import load_builtin
            from arm_model.scaling import body_parameters

            try:
                params = body_parameters(load_builtin(spec["model"]), body, strength,
                                         dict(spec.get("params") or {}))
            except ModelError as exc:
                raise CompareError(f"scaling {spec['model']} to the subject: {exc}") from None
            out["params"] = {**dict(spec.get("params") or {}), **params}
            rec = {"mass": float(body.mass), "sex": body.sex,
                   "lengths": {k: float(v) for k, v in body.lengths.items()},
                   "table": "de Leva 1996, Table 4", "strength": strength or "none"}
            if body.height is not None:
                rec["height"] = float(body.height)
            out["subject"]["body"] = rec
        if duration_tolerance is not None:
            f = float(duration_tolerance)
            if not 0.0 < f < 1.0:
                raise CompareError(f"duration tolerance must lie in (0, 1), got {f}")
            ft = dict(spec.get("final_time") or {})
            ft.update({"lower": self.duration * (1 - f), "upper": self.duration * (1 + f)})
            ft["resolution"] = min(float(ft.get("resolution", 0.01)),
                                   (ft["upper"] - ft["lower"]) / 8)
            out["final_time"] = ft
        return out


def _coordinates(model):
    from arm_model.model import read_model_file

    try:
        return list(read_model_file(model).get("coordinates") or [])
    except Exception as exc:  # noqa: BLE001 - named in the message
        raise CompareError(f"model {model}: {exc}") from None


def _rate_at(t, q, at):
    """The rates (per column) at time ``at``, the movement's start: the slope of a line
    fitted to the samples up to it (2 RATE_HALF_WINDOW frames back: how fast the subject was
    moving as the movement began; a window reaching into the movement would take its
    acceleration for a rate), or to those after it when the recording starts there."""
    k = int(np.clip(np.searchsorted(t, at, side="right"), 1, len(t)))
    lo, hi = max(0, k - 2 * RATE_HALF_WINDOW - 1), k
    if hi - lo < 3:
        lo, hi = k - 1, min(len(t), k + RATE_HALF_WINDOW)
    if hi - lo < 2:
        return np.zeros(q.shape[1])
    return np.polyfit(t[lo:hi] - at, q[lo:hi], 1)[0]


def trial_task(trial):
    """The :class:`TrialTask` of an :class:`arm_records.motion.ObservedTrial`."""
    t, q = np.asarray(trial.t, float), np.asarray(trial.q, float)
    at = lambda s: np.array([np.interp(s, t, q[:, j]) for j in range(q.shape[1])])  # noqa
    return TrialTask(name=trial.name, start=at(trial.start),
                     start_rate=_rate_at(t, q, trial.start), end=at(trial.end),
                     duration=float(trial.end - trial.start))


def subject_task(trials):
    """The :class:`SubjectTask` of observed trials of one task (CompareError when they are
    of several tasks or joints, or none)."""
    trials = list(trials)
    if not trials:
        raise CompareError("no observed trials: the subject's task needs one or more")
    tasks = {tr.task for tr in trials}
    if len(tasks) > 1:
        raise CompareError(f"the trials are of several tasks ({sorted(map(str, tasks))}); "
                           "the subject's task is taken from the trials of one")
    names = {tuple(tr.joint_names) for tr in trials}
    if len(names) > 1:
        raise CompareError(f"the trials have different joints {sorted(names)}")
    lengths = next((tr.segment_lengths for tr in trials if tr.segment_lengths), None)
    return SubjectTask(task=tasks.pop(), joint_names=list(trials[0].joint_names),
                       trials=[trial_task(tr) for tr in trials], segment_lengths=lengths)


def subject_task_from_bags(paths):
    """:func:`subject_task` of the trial bags ``paths`` (arm_mocap trial bags)."""
    from .bags import read_observed

    return subject_task([read_observed(Path(p)) for p in paths])


class HandSpeedWindow:
    """The rule that cut the trials into movements (section 5.6.2; arm_mocap.trials), applied
    to a predicted motion: its hand path sampled at the trials' ``rate`` with ``pad`` s of
    rest before and after (a prediction starts and ends at rest), in mm, the speed smoothed
    as the trials' (trials.hand_speed), start and end where it crosses ``fraction`` of its
    peak for more than five frames (trials.movement_from_speed). ``(t_start, t_end)`` in the
    motion's time, or None."""

    def __init__(self, rate, fraction=0.05, pad=0.5):
        self.rate, self.fraction, self.pad = float(rate), float(fraction), float(pad)

    def __call__(self, t, hand):
        from arm_mocap.trials import hand_speed, movement_from_speed

        t = np.asarray(t, dtype=float)
        tt = np.arange(-self.pad, t[-1] + self.pad, 1.0 / self.rate)
        P = np.column_stack([np.interp(tt, t, 1000.0 * np.asarray(hand)[:, j])
                             for j in range(3)])
        mv = movement_from_speed(hand_speed(P, self.rate), self.rate, self.fraction)
        if mv is None:
            return None
        return float(tt[mv.start]), float(tt[min(mv.end, len(tt) - 1)])


MOVEMENTS = ("hand_speed", "whole")

#: s either side of a trial's own movement within which :func:`model_cut` looks for it
CUT_MARGIN = 0.5


def model_cut(trial, hand, fraction=0.05):
    """The trial cut into its movement by the rule that cut it (section 5.6.2,
    :class:`HandSpeedWindow`) applied to the model's hand moved by the trial's own angles
    (``hand``: q (K, n) -> (K, 3) m, arm_optimizer.identification.model_hand), within
    CUT_MARGIN of its own cut: the point a prediction's movement is cut on. The session cut
    the trial on its hand marker, a point of the subject's body that the model's hand is
    not (another place, other segment lengths, soft tissue): the same rule on the two points
    gives windows tens of ms apart, several degrees of RMS in normalised time in a fast
    reach. Returns the trial with that ``start``/``end`` (``movement_source`` 'model_hand');
    CompareError when the rule finds no movement there."""
    from dataclasses import replace

    t, q = np.asarray(trial.t, float), np.asarray(trial.q, float)
    m = (t >= trial.start - CUT_MARGIN) & (t <= trial.end + CUT_MARGIN)
    if m.sum() < 8:
        raise CompareError(f"{trial.name}: too few frames about its movement to cut it on "
                           "the model's hand")
    rate = 1.0 / float(np.median(np.diff(t)))
    w = HandSpeedWindow(rate, fraction, pad=0.0)(t[m] - t[m][0], hand(q[m]))
    if w is None:
        raise CompareError(f"{trial.name}: the hand-speed rule finds no movement of the "
                           "model's hand moved by the trial's angles")
    return replace(trial, start=float(t[m][0] + w[0]), end=float(t[m][0] + w[1]),
                   movement_source="model_hand")


def cut_on_model(trials, problem, body=None):
    """:func:`model_cut` of every trial on the hand of the model of the built-in
    ``problem`` (scaled to ``body`` when given); the trials as they are when that model has
    no end effector."""
    from arm_optimizer.errors import ProblemError
    from arm_optimizer.identification import model_hand

    trials = list(trials)
    try:
        hand = model_hand(subject_task(trials).problem(problem, body=body))
    except ProblemError as exc:
        raise CompareError(str(exc)) from None
    return trials if hand is None else [model_cut(tr, hand) for tr in trials]


def observations(trials, points=101, fraction=0.05, movement="hand_speed", own_tasks=False):
    """The trials' joint angles in normalised time (their movement, start to end, on
    ``points`` samples) and durations, as the optimizer's identification takes them
    (:class:`arm_optimizer.identification.Observations`), with the window that measures a
    prediction the same way (:class:`HandSpeedWindow`, at the trials' frame rate and the
    conversion's threshold ``fraction``, arm-mocap convert's default 5 %). ``movement``
    'whole': the trials' movements are whole motions, rest to rest (generated, not cut by
    the hand-speed rule), and so is a prediction's. ``own_tasks``: each trial's own task
    with it (its start state and end posture, :func:`trial_task`), so that every trial is
    predicted from its own start and end (Observations.tasks). The trials as they are cut:
    cut them on the model's hand first (:func:`model_cut`) to measure them on the point a
    prediction is measured on."""
    if movement not in MOVEMENTS:
        raise CompareError(f"movement must be one of {', '.join(MOVEMENTS)}, got "
                           f"{movement!r}")
    from arm_optimizer.identification import Observations

    from .metrics import normalised_grid, resample_normalised

    trials = list(trials)
    if not trials:
        raise CompareError("no observed trials to identify a criterion from")
    tau = normalised_grid(points)
    q = np.stack([resample_normalised(tr.t, tr.q, tr.start, tr.end, tau) for tr in trials])
    rate = 1.0 / float(np.median(np.diff(trials[0].t)))
    return Observations(tau=tau, q=q, durations=[tr.end - tr.start for tr in trials],
                        names=[tr.name for tr in trials],
                        joint_names=list(trials[0].joint_names),
                        window=HandSpeedWindow(rate, fraction)
                        if movement == "hand_speed" else None,
                        tasks=[(np.concatenate([t.start, t.start_rate]), t.end)
                               for t in map(trial_task, trials)] if own_tasks else None)


def trial_bags(paths, task=None):
    """Trial bags from ``paths``: a bag as it is, a folder with a session summary
    (session.yaml) its trials of ``task`` (which it then needs)."""
    from arm_records.bagio import RecordError
    from arm_records.session import SessionSummary

    out = []
    for p in map(Path, paths):
        summary = p / "session.yaml"
        if p.is_dir() and summary.is_file():
            if task is None:
                raise CompareError(f"{p} is a session folder: say which task's trials "
                                   "(--task N)")
            try:
                s = SessionSummary.from_yaml(summary.read_text(), source=summary)
            except RecordError as exc:
                raise CompareError(str(exc)) from None
            bags = [p / t.bag for t in s.trials if t.task == int(task) and t.bag]
            if not bags:
                raise CompareError(f"{summary} lists no trial bags of task {task}")
            out += bags
        elif p.exists():
            out.append(p)
        else:
            raise CompareError(f"{p}: no such bag or folder")
    return out


def session_body(bags, mass=None, height=None, sex=None):
    """The subject's body (arm_model.scaling.Body) from the session summary beside the
    trial bags (its ``subject`` and ``segment_lengths``), each of ``mass``, ``height``,
    ``sex`` given here overriding it; None when no body mass is known. CompareError when
    the session has no segment lengths to scale by."""
    from arm_model.errors import ModelError
    from arm_model.scaling import Body
    from arm_records.bagio import RecordError
    from arm_records.session import SessionSummary

    summary = None
    for b in map(Path, bags):
        f = b.parent / "session.yaml"
        if f.is_file():
            try:
                summary = SessionSummary.from_yaml(f.read_text(), source=f)
            except RecordError as exc:
                raise CompareError(str(exc)) from None
            break
    known = dict((summary.subject if summary is not None else None) or {})
    mass = mass if mass is not None else known.get("mass")
    if mass is None:
        return None
    lengths = summary.segment_lengths if summary is not None else None
    if not lengths:
        raise CompareError("scaling to the subject needs the session's segment lengths "
                           "(session.yaml beside the bags)")
    try:
        return Body.from_session(lengths, mass,
                                 height if height is not None else known.get("height"),
                                 sex or known.get("sex") or "male")
    except ModelError as exc:
        raise CompareError(f"the subject's body: {exc}") from None
