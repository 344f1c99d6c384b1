"""The comparison of a predicted motion with observed trials of the same task (section 5.8).

:func:`compare_bags` reads the bags and calls :func:`compare_motions`, which checks that the
inputs belong together (same joints, same task), computes every number (kinematics in
normalised time, performance time, counter-movement, controls against EMG), draws the
figures, writes ``report.md``, ``metrics.json`` and the comparison bag, and returns a
:class:`ComparisonResult`.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arm_records import topics
from arm_records.typestore import time_msg

from . import bags as bagio
from .counter_movement import (DEFAULT_MIN_AMPLITUDE, compare_counter_movements,
                               detect_counter_movement)
from .emg import ONSET_FRACTION, compare_controls, model_muscles
from .errors import CompareError
from .metrics import (kinematic_metrics, mean_band, normalised_grid, performance_times,
                      resample_normalised)
from .tasks import parse_task, task_name

DEFAULT_LENGTHS = (0.33, 0.28)   # bio_arm: l1 = r3 - r2, l2 = r5 - r4 (m)


@dataclass
class ComparisonResult:
    metrics: dict
    out_dir: Path
    report_path: Path = None
    metrics_path: Path = None
    bag_path: Path = None
    figures: dict = field(default_factory=dict)     # name -> [png, svg]
    warnings: list = field(default_factory=list)

    def message_fields(self):
        """The fields of arm_interfaces/msg/MotionComparison (without the header)."""
        return message_fields(self.metrics, self.report_path, self.bag_path)


def model_segment_lengths(model="bio_arm"):
    """(l1, l2) of a built-in arm_model model from its parameter file (humerus r3 - r2,
    forearm r5 - r4), without deriving the model; bio_arm's (0.33, 0.28) m otherwise."""
    try:
        from arm_model.model import read_model_file

        par = read_model_file(model)["parameters"]
        return (float(par["r3"]) - float(par["r2"]), float(par["r5"]) - float(par["r4"]))
    except Exception:  # noqa: BLE001
        return DEFAULT_LENGTHS


def check_inputs(predicted, trials, task=None):
    """Joint names and tasks must agree; returns (task, warnings). CompareError otherwise."""
    if not trials:
        raise CompareError("no observed trials to compare with")
    warnings = []
    for tr in trials:
        if list(tr.joint_names) != list(predicted.joint_names):
            if sorted(tr.joint_names) == sorted(predicted.joint_names):
                continue   # same joints, other order: reordered by the caller
            raise CompareError(f"joint names do not match: the prediction "
                               f"({predicted.source}) has {list(predicted.joint_names)}, this "
                               f"trial has {list(tr.joint_names)}", source=tr.source)
    obs_tasks = {tr.task for tr in trials if tr.task}
    if len(obs_tasks) > 1:
        listing = ", ".join(f"{Path(tr.source).name}: task {tr.task}" for tr in trials)
        raise CompareError(f"the observed trials are of different tasks ({listing})")
    obs_task = obs_tasks.pop() if obs_tasks else None
    unknown = [Path(tr.source).name for tr in trials if not tr.task]
    if unknown:
        warnings.append(f"task unknown for trial(s) {', '.join(unknown)}")
    want = parse_task(task) or predicted.task
    if task is not None and predicted.task and parse_task(task) != predicted.task:
        raise CompareError(f"task {task} was asked for, but the prediction is of problem "
                           f"{predicted.problem} = task {predicted.task} "
                           f"({task_name(predicted.task)})", source=predicted.source)
    if want and obs_task and want != obs_task:
        bad = next(tr for tr in trials if tr.task == obs_task)
        what = (f"problem {predicted.problem} predicts task {want} ({task_name(want)})"
                if predicted.task else f"the requested task is {want} ({task_name(want)})")
        raise CompareError(f"bags of different tasks: {what}, but the observed trial is task "
                           f"{obs_task} ({task_name(obs_task)}); compare a prediction only "
                           "with trials of its task", source=bad.source)
    if not want:
        warnings.append(f"the prediction's task is unknown (problem "
                        f"{predicted.problem or 'not recorded'}): not checked against the "
                        "trials")
    return want or obs_task, warnings


def _in_trial_angles(predicted, trials, model):
    """``(predicted, planar)``: a prediction whose joints are not the trials' planar q1, q2
    but ``model``'s coordinates, measured as those angles (:mod:`arm_compare.planar`);
    ``planar`` is then ``(segment lengths, note)``, else None and the prediction as it is."""
    from .planar import PLANAR_NAMES, as_planar

    if not trials or sorted(predicted.joint_names) == sorted(trials[0].joint_names) \
            or sorted(trials[0].joint_names) != PLANAR_NAMES:
        return predicted, None
    from arm_model.model import BUILTIN, load_builtin

    if model not in BUILTIN:
        return predicted, None      # check_inputs names the mismatch
    try:
        arm = load_builtin(model)
    except Exception as exc:  # noqa: BLE001 - a model that cannot be loaded is named
        raise CompareError(f"model {model}: {exc}", source=predicted.source) from None
    if list(arm.coordinates) != list(predicted.joint_names):
        return predicted, None
    out, lengths, note = as_planar(predicted, arm)
    return out, (lengths, note)


def _reorder(trial, names):
    if list(trial.joint_names) == list(names):
        return trial.q
    idx = [trial.joint_names.index(n) for n in names]
    return trial.q[:, idx]


def _checked_settings(grid_points, onset_fraction):
    """The comparison's numbers checked before any work (arm_records.values: the same
    checks and limits for arm-compare's options and compare_node's parameters)."""
    from arm_records.values import ValueProblem, count, fraction

    try:
        return (count(grid_points, "grid_points", 2, limit="grid_points"),
                fraction(onset_fraction, "onset_fraction"))
    except ValueProblem as exc:
        raise CompareError(str(exc)) from None


def compare_motions(predicted, trials, out_dir, mapping=None, grid_points=101, task=None,
                    onset_fraction=ONSET_FRACTION, min_cm_amplitude=DEFAULT_MIN_AMPLITUDE,
                    emg_points=1001, model=None, figures=True, write_bag=True):
    """Compare a :class:`~arm_compare.bags.PredictedMotion` with
    :class:`~arm_compare.bags.ObservedTrial` s; write figures, report and bag to ``out_dir``.

    ``mapping`` overrides the actuator -> EMG channel matching (see
    :func:`arm_compare.emg.actuator_mapping`); ``task`` overrides the task of the prediction
    when its problem is not a known one.
    """
    grid_points, onset_fraction = _checked_settings(grid_points, onset_fraction)
    model = model or (predicted.summary.model if predicted.summary else None) or "bio_arm"
    predicted, planar = _in_trial_angles(predicted, trials, model)
    task_no, warnings = check_inputs(predicted, trials, task)
    warnings = list(predicted.warnings) + [w for tr in trials for w in tr.warnings] + warnings
    out = Path(out_dir)
    try:        # one check: a file in the way, a name too long, no permission all raise here
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise CompareError(f"output {out} exists and is not a folder") from None
    except OSError as exc:
        raise CompareError(f"cannot create the output folder {out}: {exc.strerror}") from None
    names = list(predicted.joint_names)
    T = predicted.final_time
    tau = normalised_grid(grid_points)
    pred_curve = resample_normalised(predicted.t, predicted.q, 0.0, T, tau)
    obs_curves = np.array([resample_normalised(tr.t, _reorder(tr, names), tr.start, tr.end, tau)
                           for tr in trials])
    mean, sd = mean_band(obs_curves)
    joints = kinematic_metrics(tau, pred_curve, mean, sd, names)
    ptimes = performance_times(T, [tr.performance_time for tr in trials])

    # counter-movement on a fine grid (the shoulder is the first joint named q1, or the first)
    fine = normalised_grid(1001)
    j1 = names.index("q1") if "q1" in names else 0
    j2 = names.index("q2") if "q2" in names else (1 if len(names) > 1 else None)

    def cm(t, q, s, e):
        c = resample_normalised(t, q, s, e, fine)
        return detect_counter_movement(fine, c[:, j1], c[:, j2] if j2 is not None else None,
                                       min_cm_amplitude)

    cm_pred = cm(predicted.t, predicted.q, 0.0, T)
    cm_trials = [cm(tr.t, _reorder(tr, names), tr.start, tr.end) for tr in trials]
    counter = compare_counter_movements(cm_pred, cm_trials)
    fine_obs = np.array([resample_normalised(tr.t, _reorder(tr, names), tr.start, tr.end, fine)
                         for tr in trials]).mean(axis=0)
    counter["mean_curve"] = detect_counter_movement(
        fine, fine_obs[:, j1], fine_obs[:, j2] if j2 is not None else None,
        min_cm_amplitude).to_dict()
    for tr, c in zip(trials, counter["trials"]):
        c["trial"] = tr.name

    # controls against EMG
    muscles = model_muscles(model)
    emg = {"model": model, "mapping": {}, "actuators": {}, "onset_fraction": onset_fraction}
    bands = {}
    ctrl_tau = normalised_grid(emg_points)
    ctrl_curve = None
    if predicted.controls is not None:
        ctrl_curve = resample_normalised(predicted.t, predicted.controls, 0.0, T, ctrl_tau)
        if any(tr.emg is not None for tr in trials):
            per, bands, w = compare_controls(ctrl_tau, ctrl_curve, predicted.control_names,
                                             muscles, trials, mapping, onset_fraction)
            warnings += w
            emg["actuators"] = per
            emg["mapping"] = {a: e["channel"] for a, e in per.items()}
        else:
            warnings.append("no trial has EMG envelopes: controls not compared with EMG")
    emg["channels"] = sorted({c for tr in trials for c in tr.emg_channels})

    conv = None
    if predicted.feedback:
        fb = predicted.feedback
        cost = np.asarray(fb.get("best_cost", []), dtype=float)
        conv = {"generations": int(len(cost)),
                "best_cost_first": float(cost[0]) if cost.size else float("nan"),
                "best_cost_last": float(cost[-1]) if cost.size else float("nan")}

    obs_lengths = [tr.segment_lengths for tr in trials if tr.segment_lengths]
    pred_lengths = planar[0] if planar else model_segment_lengths(model)
    if obs_lengths:
        o_l = (float(np.mean([d["humerus"] for d in obs_lengths])),
               float(np.mean([d["forearm"] for d in obs_lengths])))
    else:
        o_l = pred_lengths
    metrics = {
        "format": "arm_compare.metrics/1",
        "units": {"angle": "rad", "time": "s", "normalised_time": "0 = start, 1 = end"},
        "task": task_no, "task_name": task_name(task_no),
        "predicted": {"source": predicted.source, "problem": predicted.problem,
                      "task": predicted.task, "final_time": T,
                      "samples": int(len(predicted.t)),
                      "controls": list(predicted.control_names),
                      "cost": predicted.summary.cost if predicted.summary else None,
                      "segment_lengths": list(pred_lengths),
                      "joints_measured": planar[1] if planar else None},
        "observed": {"trials": [{"name": tr.name, "source": tr.source, "task": tr.task,
                                 "start": tr.start, "end": tr.end,
                                 "performance_time": tr.performance_time,
                                 "movement_from": tr.movement_source,
                                 "emg_channels": list(tr.emg_channels)} for tr in trials],
                     "segment_lengths": list(o_l)},
        "grid_points": int(grid_points),
        "joint_names": names,
        "joints": joints,
        "performance_time": ptimes,
        "counter_movement": counter,
        "emg": emg,
        "convergence": conv,
        "identification": predicted.identification,
        "warnings": warnings,
    }
    result = ComparisonResult(metrics=metrics, out_dir=out, warnings=warnings)
    info = {"task": task_no, "task_name": task_name(task_no), "predicted_time": T,
            "observed_time": ptimes["observed_mean"], "time_ratio": ptimes["ratio"],
            "trials": len(trials), "problem": predicted.problem}
    if figures:
        from . import figures as fg
        fdir = out / "figures"
        for name, call in (
                ("stick_figures", lambda: fg.stick_figures(tau, pred_curve, mean, pred_lengths,
                                                           o_l, info, fdir)),
                ("angle_trajectories", lambda: fg.angle_trajectories(
                    tau, pred_curve, mean, sd, obs_curves, names, info, joints, counter, fdir)),
                ("controls_emg", (lambda: fg.controls_and_emg(
                    ctrl_tau, ctrl_curve, predicted.control_names, emg["actuators"], bands,
                    info, out=fdir)) if ctrl_curve is not None else None),
                ("convergence", (lambda: fg.convergence(predicted.feedback, info, fdir))
                 if predicted.feedback else None)):
            if call is None:
                continue
            fig, paths = call()
            fg.close(fig)
            result.figures[name] = paths
    metrics["figures"] = {k: [str(p.relative_to(out)) for p in v]
                          for k, v in result.figures.items()}
    from .report import write_report
    if write_bag:
        result.bag_path = out / "comparison_bag"
        metrics["bag"] = str(result.bag_path)
    result.report_path = write_report(out / "report.md", metrics)
    metrics["report"] = str(result.report_path)
    result.metrics_path = out / "metrics.json"
    result.metrics_path.write_text(to_json(metrics, indent=2) + "\n")
    if write_bag:
        ts = bagio.typestore()
        msg = ts.types[topics.MOTION_COMPARISON](
            header=ts.types["std_msgs/msg/Header"](stamp=time_msg(0),
                                                   frame_id=bagio.FRAME_PLANE),
            **result.message_fields())
        bagio.write_comparison_bag(
            result.bag_path, tau,
            {"predicted": (pred_curve, pred_lengths), "observed": (mean, o_l, sd)},
            ptimes["observed_mean"], names, result_msg=msg,
            report_text=result.report_path.read_text())
    return result



MAX_OBSERVED = 1000     # observed bags per comparison (a session of the thesis has 45 trials)


def compare_bags(predicted, observed, out_dir, mapping=None, grid_points=101, task=None,
                 onset_fraction=ONSET_FRACTION, figures=True, write_bag=True, **topics):
    """Read a predicted bag and observed trial bags (or folders of them) and compare them.

    Returns a :class:`ComparisonResult`: ``.metrics`` (dict, also ``metrics.json``),
    ``.report_path`` (report.md), ``.figures``, ``.bag_path``. Raises CompareError naming the
    bag at fault for bad input (missing topic, other task, other joints).
    """
    grid_points, onset_fraction = _checked_settings(grid_points, onset_fraction)
    if isinstance(observed, (str, Path)):
        observed = [observed]
    observed = list(observed)
    if len(observed) > MAX_OBSERVED:
        raise CompareError(f"{len(observed)} observed inputs given; at most {MAX_OBSERVED}")
    pred = bagio.read_predicted(predicted, **{k: v for k, v in topics.items()
                                              if k in ("trajectory_topic", "controls_topic",
                                                       "feedback_topic", "result_topic")})
    paths = [b for o in observed for b in bagio.find_bags(o)]
    if not paths:
        raise CompareError("no observed bags given")
    if len(paths) > MAX_OBSERVED:
        raise CompareError(f"{len(paths)} observed bags found; at most {MAX_OBSERVED}")
    seen = {}
    for p in paths:          # one trial twice would count twice in every statistic
        key = os.path.realpath(p)
        if key in seen:
            raise CompareError("observed bag given more than once (also as "
                               f"{seen[key]})", source=p)
        seen[key] = p
    trials = [bagio.read_observed(p, **{k: v for k, v in topics.items()
                                        if k in ("angles_topic", "envelope_topic",
                                                 "session_topic")}) for p in paths]
    return compare_motions(pred, trials, out_dir, mapping=mapping, grid_points=grid_points,
                           task=task, onset_fraction=onset_fraction, figures=figures,
                           write_bag=write_bag)


# ----------------------------------------------------------------------------- output
def _clean(x):
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, Path):
        return str(x)
    return x


def to_json(metrics, **kw):
    """Strict JSON (NaN and inf as null)."""
    return json.dumps(_clean(metrics), **kw)


def _f(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return float("nan")
    return v


def message_fields(metrics, report_path=None, bag_path=None):
    """arm_interfaces/msg/MotionComparison fields (no header) from the metrics dict."""
    names = metrics["joint_names"]
    J = metrics["joints"]
    cm = metrics["counter_movement"]
    pt = metrics["performance_time"]
    acts = metrics["emg"].get("actuators") or {}
    arr = lambda key: np.array([_f(J[n][key]) for n in names], dtype=np.float64)  # noqa: E731
    aarr = lambda key: np.array([_f(acts[a][key]) for a in acts], dtype=np.float64)  # noqa: E731
    return {
        "predicted_source": str(metrics["predicted"]["source"]),
        "observed_sources": [str(t["source"]) for t in metrics["observed"]["trials"]],
        "problem": str(metrics["predicted"].get("problem") or ""),
        "task": int(metrics.get("task") or 0),
        "task_name": str(metrics.get("task_name") or ""),
        "trials": len(metrics["observed"]["trials"]),
        "grid_points": int(metrics["grid_points"]),
        "joint_names": list(names),
        "rms_error": arr("rms_error"), "max_error": arr("max_error"),
        "max_error_time": arr("max_error_time"), "mean_error": arr("mean_error"),
        "correlation": arr("correlation"), "fraction_in_band": arr("fraction_in_band"),
        "predicted_time": _f(pt["predicted"]), "observed_time_mean": _f(pt["observed_mean"]),
        "observed_time_sd": _f(pt["observed_sd"]), "time_ratio": _f(pt["ratio"]),
        "predicted_counter_movement": bool(cm["predicted"]["present"]),
        "predicted_cm_amplitude": _f(cm["predicted"]["amplitude"]),
        "predicted_cm_time": _f(cm["predicted"]["time"]),
        "observed_counter_movement": bool(cm["observed_present"]),
        "observed_cm_amplitude": _f(cm["observed_amplitude_mean"]),
        "observed_cm_amplitude_sd": _f(cm["observed_amplitude_sd"]),
        "observed_cm_time": _f(cm["observed_time_mean"]),
        "observed_cm_time_sd": _f(cm["observed_time_sd"]),
        "actuators": list(acts),
        "muscles": [str(acts[a].get("muscle") or "") for a in acts],
        "emg_channels": [str(acts[a].get("channel") or "") for a in acts],
        "emg_correlation": aarr("correlation"), "emg_xcorr_peak": aarr("xcorr_peak"),
        "emg_xcorr_lag": aarr("xcorr_lag"), "onset_difference": aarr("onset_difference"),
        "peak_difference": aarr("peak_difference"),
        "metrics_json": to_json(metrics),
        "report_path": str(report_path or ""),
        "bag_path": str(bag_path or ""),
        "warnings": [str(w) for w in metrics.get("warnings", [])],
    }

