"""Figures of the comparison, as PNG and SVG (matplotlib, Agg backend).

* :func:`stick_figures`: the planar arm at successive instants, prediction beside the
  observed mean (Figures 4.6 and 5.22/5.24);
* :func:`angle_trajectories`: shoulder and elbow angles in normalised time, observed mean
  +/- 1 SD band, the trials and the prediction (Figures 5.23, 5.25);
* :func:`controls_and_emg`: each actuator's predicted control beside the EMG envelope of its
  muscle, mean +/- 1 SD with the movement's start and end marked (Figures 4.8/4.11 against
  5.26-5.29);
* :func:`convergence`: the optimizer's best cost and best final time per generation.

Each function returns the matplotlib Figure (tests inspect its labels) and saves
``<out>/<name>.png`` and ``.svg`` when ``out`` is given.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .bags import planar_points  # noqa: E402

PRED = "#c0392b"
OBS = "#1f4e9c"
TRIAL = "#9aa5b1"
DPI = 130
JOINT_LABELS = {"q1": "shoulder q1: humerus from anterior (deg)",
                "q2": "elbow q2: flexion (deg)"}


def _save(fig, out, name):
    paths = []
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        for ext in ("png", "svg"):
            p = out / f"{name}.{ext}"
            fig.savefig(p, dpi=DPI if ext == "png" else None, bbox_inches="tight")
            paths.append(p)
    return paths


def _task_text(task, task_name):
    if task:
        return f"task {task} ({(task_name or '').replace('_', ' ')})"
    return "task unknown"


def stick_figures(tau, predicted_q, observed_q, pred_lengths, obs_lengths, title_info,
                  out=None, instants=11):
    """Arm positions at ``instants`` equally spaced normalised times, coloured by time."""
    fig, axes = plt.subplots(1, 2, figsize=(9.8, 6.0), sharex=True, sharey=True,
                             constrained_layout=True)
    cmap = matplotlib.colors.ListedColormap(plt.get_cmap("viridis")(np.linspace(0, 0.9, 256)))
    sel = np.linspace(0.0, 1.0, instants)
    paths = {}
    for who, q, (l1, l2) in (("predicted", predicted_q, pred_lengths),
                             ("observed", observed_q, obs_lengths)):
        fine = np.column_stack([np.interp(np.linspace(0, 1, 201), tau, q[:, j])
                                for j in range(2)])
        paths[who] = np.array([planar_points(x, l1, l2)[2] for x in fine])
    for ax, who, q, (l1, l2), colour in (
            (axes[0], "predicted", predicted_q, pred_lengths, PRED),
            (axes[1], "observed", observed_q, obs_lengths, OBS)):
        other = "observed" if who == "predicted" else "predicted"
        ax.plot(paths[other][:, 0], paths[other][:, 1], color="0.6", lw=1.2, ls="--",
                label=f"{other} hand path")
        for s in sel:
            x = np.array([np.interp(s, tau, q[:, j]) for j in range(2)])
            pts = planar_points(x, l1, l2)
            c = cmap(s)
            ax.plot(pts[:, 0], pts[:, 1], "-", color=c, lw=2.2, solid_capstyle="round")
            ax.plot(pts[1:, 0], pts[1:, 1], "o", color=c, ms=4)
        ax.plot(paths[who][:, 0], paths[who][:, 1], color=colour, lw=2.0,
                label=f"{who} hand path")
        ax.plot([0], [0], "ks", ms=7, label="shoulder")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("anterior x (m)")
        name = "Prediction" if who == "predicted" else "Observed mean"
        extra = (f"T = {title_info['predicted_time']:.3f} s" if who == "predicted" else
                 f"T = {title_info['observed_time']:.3f} s, {title_info['trials']} trial(s)")
        ax.set_title(f"{name} ({extra})\nl1 = {l1:.3f} m, l2 = {l2:.3f} m", fontsize=10)
        ax.legend(loc="lower right", fontsize=8)
    axes[0].set_ylabel("vertical y (m)")
    reach = max(pred_lengths[0] + pred_lengths[1], obs_lengths[0] + obs_lengths[1])
    allp = np.concatenate([paths["predicted"], paths["observed"], [[0.0, 0.0]]])
    pad = 0.1 * reach
    axes[0].set_xlim(min(allp[:, 0].min(), -0.25 * reach) - pad, allp[:, 0].max() + pad)
    axes[0].set_ylim(min(allp[:, 1].min(), -reach) - pad, max(allp[:, 1].max(), 0.2) + pad)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=matplotlib.colors.Normalize(0, 1))
    cb = fig.colorbar(sm, ax=axes, shrink=0.8, ticks=[0, 0.25, 0.5, 0.75, 1.0])
    cb.set_label("normalised time (arm drawn every 0.1)")
    fig.suptitle(f"Planar motion, {_task_text(title_info['task'], title_info['task_name'])}:"
                 " prediction (cf. Fig. 4.6) and subject (cf. Fig. 5.22)", fontsize=12)
    return fig, _save(fig, out, "stick_figures")


def angle_trajectories(tau, predicted, mean, sd, trial_curves, joint_names, title_info,
                       metrics=None, counter=None, out=None):
    """Angles (deg) against normalised time: observed mean +/- 1 SD, trials, prediction."""
    n = len(joint_names)
    fig, axes = plt.subplots(n, 1, figsize=(8.5, 3.3 * n), sharex=True,
                             constrained_layout=True)
    axes = np.atleast_1d(axes)
    deg = 180.0 / math.pi
    for j, (ax, name) in enumerate(zip(axes, joint_names)):
        for k, c in enumerate(trial_curves):
            ax.plot(tau, c[:, j] * deg, color=TRIAL, lw=0.8, alpha=0.8,
                    label="observed trials" if k == 0 else None)
        ax.fill_between(tau, (mean[:, j] - sd[:, j]) * deg, (mean[:, j] + sd[:, j]) * deg,
                        color=OBS, alpha=0.18, lw=0, label="observed mean ± 1 SD")
        ax.plot(tau, mean[:, j] * deg, color=OBS, lw=2.0, label="observed mean")
        ax.plot(tau, predicted[:, j] * deg, color=PRED, lw=2.2, ls=":", label="prediction")
        if counter is not None and j == 0:
            cp = counter.get("predicted") or {}
            if cp.get("present"):
                ax.plot([cp["time"]], [np.interp(cp["time"], tau, predicted[:, 0]) * deg],
                        "v", color=PRED, ms=9, label="counter-movement (prediction)")
            cm = counter.get("mean_curve") or {}
            if cm.get("present"):
                ax.plot([cm["time"]], [np.interp(cm["time"], tau, mean[:, 0]) * deg],
                        "v", color=OBS, ms=9, mfc="white", mew=2,
                        label="counter-movement (observed mean)")
        ax.set_ylabel(JOINT_LABELS.get(name, f"{name} (deg)"))
        ax.grid(True, alpha=0.3)
        if counter is not None and j == 0:
            _counter_inset(ax, tau, predicted[:, 0] * deg, mean[:, 0] * deg, sd[:, 0] * deg)
        if metrics is not None and name in metrics:
            m = metrics[name]
            ax.set_title(f"{name}: RMS error {m['rms_error'] * deg:.1f}°, max "
                         f"{m['max_error'] * deg:.1f}°, r = {m['correlation']:.3f}, "
                         f"{100 * m['fraction_in_band']:.0f}% inside ±1 SD", fontsize=10)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("normalised time (0 = movement start, 1 = end)")
    axes[-1].set_xlim(0, 1)
    fig.suptitle(f"Joint angles in normalised time, "
                 f"{_task_text(title_info['task'], title_info['task_name'])} "
                 f"(cf. Figs. 5.23, 5.25)\npredicted T = {title_info['predicted_time']:.3f} s,"
                 f" observed T = {title_info['observed_time']:.3f} s "
                 f"(ratio {title_info['time_ratio']:.2f})", fontsize=11)
    return fig, _save(fig, out, "angle_trajectories")


def _emg_scale(bands, unit):
    """Volts shown as mV when the envelopes are small (surface EMG is of the order of mV)."""
    peak = max((float(np.nanmax(np.abs(b[1]) + b[2])) for b in bands.values()), default=0.0)
    if unit == "V" and 0 < peak < 0.05:
        return 1e3, "mV"
    return 1.0, unit


def _counter_inset(ax, tau, pred, mean, sd, until=0.35):
    """Zoom on the start of the shoulder trajectory, where the counter-movement is."""
    ins = ax.inset_axes([0.64, 0.13, 0.34, 0.30])
    k = tau <= until
    ins.fill_between(tau[k], (mean - sd)[k], (mean + sd)[k], color=OBS, alpha=0.18, lw=0)
    ins.plot(tau[k], mean[k], color=OBS, lw=1.5)
    ins.plot(tau[k], pred[k], color=PRED, lw=1.8, ls=":")
    ins.axhline(mean[0], color="0.5", lw=0.6, ls="--")
    ins.set_xlim(0, until)
    lo = min(pred[k].min(), (mean - sd)[k].min())
    ins.set_ylim(lo - 2, max(mean[0], pred[0]) + 0.6 * (max(mean[0], pred[0]) - lo) + 2)
    ins.set_title(f"zoom on the counter-movement (normalised time 0-{until})", fontsize=7.5)
    ins.set_ylabel("q1 (deg)", fontsize=7)
    ins.tick_params(labelsize=7)
    ins.grid(True, alpha=0.3)
    return ins


def controls_and_emg(tau, controls, control_names, per_actuator, bands, title_info,
                     emg_unit="V", out=None):
    """One row per actuator: the predicted control (left) beside the EMG envelope of the
    mapped muscle (right), mean +/- 1 SD; movement start and end as vertical lines."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    m = len(control_names)
    fig, axes = plt.subplots(m, 2, figsize=(11, 2.0 * m + 1.6), sharex=True,
                             constrained_layout=True, squeeze=False)
    scale, unit = _emg_scale(bands, emg_unit)
    for i, act in enumerate(control_names):
        e = per_actuator.get(act, {})
        axc, axe = axes[i]
        axc.plot(tau, controls[:, i], color=PRED, lw=1.8)
        axc.axhline(0.0, color="0.5", lw=0.6)
        onset = e.get("control_onset", float("nan"))
        if not math.isnan(onset):
            axc.axvline(onset, color=PRED, ls="--", lw=1)
        axc.set_ylabel(f"{act} activation (–)")
        axc.set_title(f"{act}: control of the model's {e.get('muscle') or '?'}; onset "
                      f"{onset:.2f}, peak {e.get('control_peak', float('nan')):.2f}",
                      fontsize=9, loc="left")
        ch = e.get("channel")
        if ch and ch in bands:
            et, mean, sd, n = bands[ch]
            axe.fill_between(et, (mean - sd) * scale, (mean + sd) * scale, color=OBS,
                             alpha=0.25, lw=0)
            axe.plot(et, mean * scale, color=OBS, lw=1.5)
            if not math.isnan(e["emg_onset"]):
                axe.axvline(e["emg_onset"], color=OBS, ls="--", lw=1)
            axe.set_title(f"EMG {ch} ({n} trials): onset {e['emg_onset']:+.2f} "
                          f"(diff {e['onset_difference']:+.2f}), r = {e['correlation']:.2f}, "
                          f"xcorr max {e['xcorr_peak']:.2f} at lag {e['xcorr_lag']:+.2f}",
                          fontsize=9, loc="left")
            axe.set_ylabel(f"envelope ({unit})")
        else:
            axe.text(0.5, 0.5, f"no EMG channel for the {e.get('muscle') or act}",
                     ha="center", va="center", transform=axe.transAxes, color="0.4")
            axe.set_yticks([])
            axe.set_ylabel(f"envelope ({unit})")
            axe.set_title(f"EMG: {e.get('muscle') or act} not recorded", fontsize=9,
                          loc="left")
        for ax in (axc, axe):
            ax.grid(True, alpha=0.3)
            for v in (0.0, 1.0):
                ax.axvline(v, color="k", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("normalised time (0 = movement start, 1 = end)")
    axes[0, 0].set_xlim(-0.25, 1.25)
    handles = [Line2D([], [], color=PRED, lw=1.8, label="predicted control"),
               Line2D([], [], color=OBS, lw=1.5, label="EMG envelope, mean of the trials"),
               Patch(color=OBS, alpha=0.25, label="EMG mean ± 1 SD"),
               Line2D([], [], color="0.3", ls="--", lw=1, label="onset"),
               Line2D([], [], color="k", lw=0.8, label="movement start / end")]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=8, frameon=False)
    fig.suptitle(f"Predicted controls (left, cf. Figs. 4.8/4.11) beside the subject's EMG "
                 f"envelopes (right, cf. Figs. 5.26-5.29),\n"
                 f"{_task_text(title_info['task'], title_info['task_name'])}", fontsize=11)
    return fig, _save(fig, out, "controls_emg")


def convergence(feedback, title_info, out=None):
    """Best cost and best final time per generation of the hybrid GA-SQP (chapter 3)."""
    gen = np.asarray(feedback.get("generation", np.arange(len(next(iter(feedback.values()))))))
    cost = np.asarray(feedback.get("best_cost", np.full(gen.shape, np.nan)), dtype=float)
    ft = np.asarray(feedback.get("best_final_time", np.full(gen.shape, np.nan)), dtype=float)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True, constrained_layout=True)
    a1.plot(gen, cost, "-o", color=PRED, ms=3, lw=1.5, label="best cost J")
    finite = cost[np.isfinite(cost)]
    if finite.size and np.all(finite > 0) and finite.max() / finite.min() > 20:
        a1.set_yscale("log")
    a1.set_ylabel("best cost J (–)")
    a1.grid(True, alpha=0.3, which="both")
    a1.legend(loc="upper right", fontsize=8)
    a2.plot(gen, ft, "-o", color=OBS, ms=3, lw=1.5, label="best final time")
    a2.set_ylabel("best final time (s)")
    a2.set_xlabel("generation")
    a2.grid(True, alpha=0.3)
    a2.legend(loc="upper right", fontsize=8)
    a1.set_title(f"Optimizer convergence, problem {title_info.get('problem') or '?'}: "
                 f"{len(gen)} generation(s), final J = "
                 f"{finite[-1] if finite.size else float('nan'):.4g}", fontsize=11)
    a1.xaxis.get_major_locator().set_params(integer=True)
    return fig, _save(fig, out, "convergence")


def close(fig):
    plt.close(fig)


__all__ = ["stick_figures", "angle_trajectories", "controls_and_emg", "convergence", "close"]
