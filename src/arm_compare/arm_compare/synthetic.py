"""Constructed predicted and observed bags in the exact layouts of arm_optimizer and arm_mocap,
for tests and demonstrations (``arm-compare demo``): a vertical reach with a counter-movement
(section 5.8.2), trials that vary in timing and amplitude, and EMG envelopes whose bursts
follow the order described in section 5.8.3 (biceps and brachioradialis first, the deltoids
as the elbow reaches maximum flexion, triceps at the end).

Observed bags are written by arm_mocap's own trial writer (``arm_mocap.bags.write_trial_bag``)
with session summaries built from arm_records' records; predicted bags by
``arm_optimizer.recording.write_result_bag`` itself (a duck-typed result whose summary is an
arm_records PredictionSummary).
"""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from arm_mocap.protocol import EMG_CHANNELS, EMG_PER_FRAME as PER_FRAME, MARKER_RATE
from arm_records import bagio, topics
from arm_records.prediction import PredictionSummary
from arm_records.session import Movement, SessionSummary, TrialEntry
from arm_records.typestore import typestore

from .tasks import task_name

# (centre, width, amplitude) of each channel's burst in normalised time
EMG_BURSTS = {"biceps_brachii": (0.12, 0.12, 1.0), "brachioradialis": (0.18, 0.12, 0.7),
              "deltoid_anterior": (0.62, 0.16, 0.9), "deltoid_middle": (0.68, 0.16, 0.6),
              "deltoid_posterior": (0.08, 0.08, 0.3), "triceps_brachii": (0.82, 0.10, 0.8),
              "teres_major": (0.45, 0.2, 0.25), "pectoralis_major": (0.5, 0.25, 0.2)}


def min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def reach_angles(tau, q0=(-1.745, 0.314), qf=(1.35, 0.35), cm_amplitude=0.08, cm_time=0.12,
                 elbow_peak=1.5, elbow_time=0.4):
    """(q1, q2) rad over normalised time ``tau`` in [0, 1]: the shoulder first extends by
    ``cm_amplitude`` (its lowest point exactly at ``cm_time``), then flexes to qf[0] by a
    minimum-jerk profile; the elbow flexes to about ``elbow_peak`` and extends to qf[1]."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    q1 = np.empty_like(tau)
    a = tau <= cm_time
    q1[a] = q0[0] - cm_amplitude * np.sin(0.5 * math.pi * tau[a] / cm_time) ** 2
    s = (tau[~a] - cm_time) / (1.0 - cm_time)
    q1[~a] = q0[0] - cm_amplitude + (qf[0] - q0[0] + cm_amplitude) * min_jerk(s)
    bump = np.sin(math.pi * np.clip(tau / (2 * elbow_time), 0, 1)) ** 2 * (tau <= 2 * elbow_time)
    late = np.where(tau > 2 * elbow_time, 0.0, 1.0)
    q2 = q0[1] + (qf[1] - q0[1]) * min_jerk(tau) + (elbow_peak - q0[1]) * bump * late
    return np.column_stack([q1, q2])


def envelope(tau, channel, scale=2e-4, baseline=1e-5):
    c, w, a = EMG_BURSTS.get(channel, (0.5, 0.3, 0.1))
    return baseline + scale * a * np.exp(-0.5 * ((np.asarray(tau) - c) / w) ** 2)


def trial_entry(name, n_frames, task=1, kind="task", pre=0.4, performance_time=1.13,
                movement=True, rate=MARKER_RATE, stamp_offset=1.0):
    """The trial's session entry (arm_records.session.TrialEntry): ``n_frames`` frames from
    ``stamp_offset`` and, with ``movement``, the movement from ``pre`` s for
    ``performance_time`` s (the generator's truth)."""
    mv = None
    if movement and kind == "task":
        start, end = stamp_offset + pre, stamp_offset + pre + performance_time
        mv = Movement(start_frame=int(round(pre * rate)),
                      end_frame=int(round((pre + performance_time) * rate)),
                      start_time=pre, end_time=pre + performance_time, start_stamp=start,
                      end_stamp=end, performance_time=performance_time, threshold=0.05,
                      complete=True)
    return TrialEntry(name=name, bag=name, kind=kind, number=1 if kind == "task" else 0,
                      task=task if kind == "task" else None,
                      task_name=task_name(task) if kind == "task" else None,
                      frames=n_frames, rate=float(rate), duration=n_frames / rate,
                      first_stamp=stamp_offset,
                      last_stamp=stamp_offset + (n_frames - 1) / rate, movement=mv)


def session_summary(trials, segment_lengths=(0.3257, 0.2845), channels=EMG_CHANNELS):
    """A session summary (arm_records.session.SessionSummary) of ``trials`` (TrialEntry or
    their dicts), with this subject's segment lengths and EMG channels."""
    return SessionSummary(
        created_by="arm_compare.synthetic", stamp_offset=1.0, source=None,
        units={"length": "m", "angle": "rad", "time": "s", "emg": "V (as recorded)"},
        marker_rate=float(MARKER_RATE), emg_rate=float(MARKER_RATE * PER_FRAME),
        emg_per_frame=PER_FRAME, emg_channels=list(channels), planar_names=["q1", "q2"],
        segment_lengths={"humerus": float(segment_lengths[0]),
                         "forearm": float(segment_lengths[1])},
        trials=list(trials))


def planar_markers(q, lengths=(0.3257, 0.2845)):
    """(F, 3, 3) mm: shoulder, elbow and wrist of the planar arm at angles ``q`` (the bio_arm
    convention, section 5.8.1: q1 from the x axis, q2 relative), in the x-y plane."""
    l1, l2 = 1e3 * lengths[0], 1e3 * lengths[1]
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    elbow = np.column_stack([l1 * np.cos(q1), l1 * np.sin(q1), np.zeros(len(q))])
    wrist = elbow + np.column_stack([l2 * np.cos(q12), l2 * np.sin(q12), np.zeros(len(q))])
    return np.stack([np.zeros_like(elbow), elbow, wrist], axis=1)


def write_observed_bag(out_dir, name, task=1, performance_time=1.13, pre=0.4, post=0.4,
                       angles=None, joint_names=("q1", "q2"), noise=0.0, seed=0,
                       emg=True, channels=EMG_CHANNELS, emg_shift=0.0, with_session=True,
                       with_angles=True, movement_in_session=True, session_trials=None,
                       **shape):
    """Write one trial bag ``out_dir/name`` with arm_mocap's own writer
    (``arm_mocap.bags.write_trial_bag``, as ``arm-mocap convert`` does).

    The movement lasts ``performance_time`` s after ``pre`` s of rest; ``angles(tau)`` (or
    :func:`reach_angles` with ``shape``) gives q over the movement's normalised time. The
    markers are the planar arm's shoulder, elbow and wrist; the EMG envelopes follow
    :data:`EMG_BURSTS` and the raw EMG is white noise of that envelope. ``session_trials``
    replaces the session's trial list; ``with_session=False`` drops /mocap/session (a bag
    another tool wrote without it). Returns the bag path.
    """
    from arm_mocap.bags import write_trial_bag
    from arm_mocap.session import TrialResult

    rng = np.random.default_rng(seed)
    f = angles or (lambda tau: reach_angles(tau, **shape))
    n = int(round((pre + performance_time + post) * MARKER_RATE)) + 1
    t = 1.0 + np.arange(n) / MARKER_RATE
    start = 1.0 + pre
    tau = (t - start) / performance_time
    q = f(np.clip(tau, 0, 1)) + noise * rng.standard_normal((n, 2))
    qd = np.gradient(q, t, axis=0)
    entry = trial_entry(name, n, task=task, pre=pre, performance_time=performance_time,
                        movement=movement_in_session)
    trial = TrialResult(name=name, kind="task", source=f"arm_compare.synthetic:{name}",
                        rate=float(MARKER_RATE), markers=planar_markers(q),
                        labels=["shoulder", "elbow", "wrist"], number=1, task=task)
    if with_angles:
        trial.kin = SimpleNamespace(planar=q, planar_velocity=qd, angles=q.copy(),
                                    angle_names=list(joint_names))
    if emg:
        ts = (t[:, None] + np.arange(PER_FRAME)[None, :] / (MARKER_RATE * PER_FRAME)).ravel()
        tau_s = (ts - start) / performance_time - emg_shift
        env = np.column_stack([envelope(tau_s, c) for c in channels])
        if noise:
            env *= 1.0 + 0.05 * rng.standard_normal(env.shape)
        raw = env * np.random.default_rng([seed, 1]).standard_normal(env.shape)
        trial.emg_raw, trial.emg_envelope = raw, env
        trial.emg_labels = trial.envelope_labels = list(channels)
        trial.emg_rate, trial.per_frame = float(MARKER_RATE * PER_FRAME), PER_FRAME
    session = session_summary(session_trials if session_trials is not None else [entry],
                              channels=channels)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    path = write_trial_bag(out_dir, trial, session)
    if with_angles and tuple(joint_names) != ("q1", "q2"):
        _rename_planar(path, list(joint_names))
    if not with_session:
        _drop_topic(path, topics.MOCAP_SESSION)
    return path


def _rewrite(path, transform):
    """Rewrite the bag at ``path`` message by message (arm_records' reader and writer):
    ``transform(topic, msgtype, t_ns, raw)`` returns the raw message or None to drop it."""
    bag = bagio.read_bag(path)
    with bagio.BagWriter(path, existing="replace") as out:
        for k, v in bag.custom_data.items():
            out.set_custom_data(k, v)
        for topic, typ, ns, raw in bag.messages:
            raw = transform(topic, typ, ns, raw)
            if raw is not None:
                out.write_raw(topic, typ, ns, raw)


def _drop_topic(path, topic):
    _rewrite(path, lambda tp, typ, ns, raw: None if tp == topic else raw)


def replace_session(path, text):
    """Replace the bag's /mocap/session text (a bag with a damaged or foreign summary)."""
    ts = typestore()
    data = ts.serialize_cdr(ts.types[topics.STRING](data=text), topics.STRING)
    _rewrite(path, lambda tp, typ, ns, raw: data if tp == topics.MOCAP_SESSION else raw)


def _rename_planar(path, names):
    """The planar angles under other joint names (a bag of another model's convention)."""
    ts = typestore()

    def rename(tp, typ, ns, raw):
        if tp != topics.MOCAP_PLANAR:
            return raw
        msg = ts.deserialize_cdr(raw, typ)
        msg.name = list(names)
        return ts.serialize_cdr(msg, typ)
    _rewrite(path, rename)


def predicted_result(final_time=0.328, problem="bio_reach", nodes=51, angles=None,
                     generations=25, controls=None, **shape):
    """A duck-typed arm_optimizer SolveResult (summary(), evaluation, history) of a reach."""
    tau = np.linspace(0.0, 1.0, 4 * (nodes - 1) + 1)
    f = angles or (lambda s: reach_angles(s, **shape))
    q = f(tau)
    t = tau * final_time
    qd = np.gradient(q, t, axis=0)
    if controls is None:
        def bump(c, w, a):
            return a * np.exp(-0.5 * ((tau - c) / w) ** 2)
        u = np.column_stack([bump(0.55, 0.15, 1.2) - bump(0.05, 0.04, 0.6),   # deltoid (push)
                             bump(0.15, 0.1, 1.5),                             # biceps
                             bump(0.25, 0.12, 0.8),                            # brachioradialis
                             bump(0.85, 0.08, 1.8),                            # triceps
                             bump(0.4, 0.2, 0.3)])                             # teres major
    else:
        u = controls(tau)
    ev = SimpleNamespace(tau=tau, final_time=final_time, x=np.hstack([q, qd]), u=u)
    gens = np.arange(1, generations + 1)
    cost = 0.4 + 5.0 * np.exp(-gens / 5.0)
    history = [{"generation": int(g), "best_cost": float(c), "best_final_time":
                float(final_time + 0.3 * math.exp(-g / 6.0)), "terminal_violation":
                float(0.1 * math.exp(-g / 3.0)), "dominance": 0.5, "mutation_rate": 0.02,
                "evaluations": int(120 * g), "elapsed": float(0.5 * g)}
               for g, c in zip(gens, cost)]
    from arm_optimizer.definitions import problem_model, problem_task
    summary = PredictionSummary(
        problem=problem, task=problem_task(problem), model=problem_model(problem),
        final_time=float(final_time),
        cost=float(cost[-1]), terminal_violation=1e-9, generations=int(generations),
        objective_evaluations=120 * generations, gradient_evaluations=0, sqp_steps=0,
        wall_time_s=1.0, seed=0, converged=True, reason="synthetic", cancelled=False)
    return SimpleNamespace(evaluation=ev, history=history, summary=summary.to_dict)


def write_predicted_bag(path, coordinates=("q1", "q2"),
                        control_names=("u1", "u2", "u3", "u4", "u5"), **kw):
    """Write a predicted bag with arm_optimizer's own writer (``kw``: of
    :func:`predicted_result`). Returns the path."""
    from arm_optimizer.recording import write_result_bag
    res = predicted_result(**kw)
    n_u = res.evaluation.u.shape[1]
    return write_result_bag(path, res, list(coordinates), list(control_names)[:n_u])


def write_demo(out_dir, task=1, trials=5, seed=1):
    """A prediction and ``trials`` observed trials of ``task`` under ``out_dir``:
    (predicted bag, [trial bags])."""
    out = Path(out_dir)
    rng = np.random.default_rng(seed)
    load = task == 7
    pred = write_predicted_bag(out / "predicted", final_time=0.715 if load else 0.328,
                               problem="bio_lift" if load else "bio_reach",
                               cm_amplitude=0.06, cm_time=0.1, elbow_peak=1.7,
                               elbow_time=0.35)
    mean_t = 1.318 if load else 1.13
    bags = []
    for i in range(trials):
        bags.append(write_observed_bag(
            out / "observed", f"task{task}_trial{i + 1}", task=task,
            performance_time=float(mean_t * (1 + 0.04 * rng.standard_normal())),
            cm_amplitude=float((0.12 if load else 0.08) * (1 + 0.2 * rng.standard_normal())),
            cm_time=float(0.13 + 0.02 * rng.standard_normal()),
            elbow_peak=float(1.5 + 0.08 * rng.standard_normal()),
            elbow_time=float(0.4 + 0.03 * rng.standard_normal()),
            noise=0.003, seed=seed + i, emg_shift=float(0.02 * rng.standard_normal())))
    return pred, bags
