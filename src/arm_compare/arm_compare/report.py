"""The comparison report (Markdown): inputs, the numbers of section 5.8 and the figures."""
from __future__ import annotations

import math
from pathlib import Path

DEG = 180.0 / math.pi


def _n(x, fmt="{:.3f}"):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "–"
    return "–" if not math.isfinite(v) else fmt.format(v)


def _deg(x):
    return _n(None if x is None else float(x) * DEG, "{:.1f}")


def write_report(path, m):
    """Write ``report.md`` from the metrics dict of :func:`arm_compare.compare_motions`."""
    path = Path(path)
    task = f"task {m['task']} ({m['task_name']})" if m.get("task") else "task unknown"
    p, pt, cm = m["predicted"], m["performance_time"], m["counter_movement"]
    L = []
    L += [f"# Predicted and observed motion: {task}", "",
          "Comparison of a model prediction with a subject's trials of the same task, after "
          "Seth (1999), section 5.8. Trials are clipped between movement start and end and "
          "normalised in time (0 = start, 1 = end); the observed mean and standard deviation "
          "are taken over the trials on a common grid (section 5.6.2).", ""]
    L += ["## Inputs", "",
          f"* prediction: `{p['source']}` (problem `{p.get('problem') or '?'}`, "
          f"{p['samples']} samples, final time {_n(p['final_time'])} s"
          + (f", cost {_n(p['cost'], '{:.4g}')}" if p.get("cost") is not None else "") + ")",
          *([f"* joint angles: {p['joints_measured']}"] if p.get("joints_measured") else []),
          f"* observed: {len(m['observed']['trials'])} trial(s)",
          "* path: " + ("received live on the ROS topics (compare_node's topic mode)"
                        if str(p["source"]).startswith("topic ") else "read from the bags"),
          ""]
    L += ["| trial | bag | task | start (s) | end (s) | performance time (s) | movement from |",
          "|---|---|---|---|---|---|---|"]
    for t in m["observed"]["trials"]:
        L.append(f"| {t['name']} | `{Path(t['source']).name}` | {t['task'] or '?'} | "
                 f"{_n(t['start'])} | {_n(t['end'])} | {_n(t['performance_time'])} | "
                 f"{t['movement_from']} |")
    L += ["", "## Performance time (section 5.8.2)", "",
          "| predicted (s) | observed mean (s) | observed SD (s) | ratio predicted / observed |",
          "|---|---|---|---|",
          f"| {_n(pt['predicted'])} | {_n(pt['observed_mean'])} | {_n(pt['observed_sd'])} | "
          f"{_n(pt['ratio'])} |", ""]
    r = pt["ratio"]
    if r and math.isfinite(r):
        L.append(f"The prediction is {1 / r:.2f} times as fast as the subject's mean "
                 "(the thesis: 0.328 s against 1.13 s for task 1, 0.715 s against 1.318 s for "
                 "task 7)." if r < 1 else f"The prediction takes {r:.2f} times the subject's "
                 "mean time.")
        L.append("")
    L += ["## Angle trajectories in normalised time (Figures 5.23, 5.25)", "",
          f"Grid of {m['grid_points']} points. Errors are prediction minus observed mean.", "",
          "| joint | RMS error (deg) | max error (deg) | at time | mean error (deg) | "
          "correlation r | inside mean ± 1 SD |",
          "|---|---|---|---|---|---|---|"]
    for name in m["joint_names"]:
        j = m["joints"][name]
        L.append(f"| {name} | {_deg(j['rms_error'])} | {_deg(j['max_error'])} | "
                 f"{_n(j['max_error_time'], '{:.2f}')} | {_deg(j['mean_error'])} | "
                 f"{_n(j['correlation'])} | {_n(100 * j['fraction_in_band'], '{:.0f}')} % |")
    figs = m.get("figures") or {}

    def fig(name, alt):
        return [f"![{alt}](figures/{name}.png)", ""] if name in figs else []
    L += [""] + fig("angle_trajectories", "angle trajectories") + \
        fig("stick_figures", "stick figures")
    c = cm["predicted"]
    L += ["## Counter-movement: initial shoulder extension (section 5.8.2)", "",
          "q1 falling below its start value before the shoulder's main flexion.", "",
          "| | present | amplitude (deg) | at time | back at start | elbow flexion meanwhile "
          "(deg) |", "|---|---|---|---|---|---|",
          f"| prediction | {'yes' if c['present'] else 'no'} | {_deg(c['amplitude'])} | "
          f"{_n(c['time'], '{:.3f}')} | {_n(c['end_time'], '{:.3f}')} | "
          f"{_deg(c['elbow_flexion'])} |"]
    for t in cm["trials"]:
        L.append(f"| {t.get('trial', 'trial')} | {'yes' if t['present'] else 'no'} | "
                 f"{_deg(t['amplitude'])} | {_n(t['time'], '{:.3f}')} | "
                 f"{_n(t['end_time'], '{:.3f}')} | {_deg(t['elbow_flexion'])} |")
    mc = cm.get("mean_curve")
    if mc:
        L.append(f"| observed mean curve | {'yes' if mc['present'] else 'no'} | "
                 f"{_deg(mc['amplitude'])} | {_n(mc['time'], '{:.3f}')} | "
                 f"{_n(mc['end_time'], '{:.3f}')} | {_deg(mc['elbow_flexion'])} |")
    L += ["", f"Observed in {cm['observed_count']} of {len(cm['trials'])} trial(s): amplitude "
          f"{_deg(cm['observed_amplitude_mean'])} ± {_deg(cm['observed_amplitude_sd'])} deg at "
          f"time {_n(cm['observed_time_mean'])} ± {_n(cm['observed_time_sd'])}; prediction "
          f"minus observed: amplitude {_deg(cm['amplitude_difference'])} deg, time "
          f"{_n(cm['time_difference'])}.", ""]
    emg = m["emg"]
    L += ["## Controls against EMG (section 5.8.3)", ""]
    if emg.get("actuators"):
        L += [f"Model `{emg['model']}`; onsets at {100 * emg['onset_fraction']:.0f} % of each "
              "curve's range above its minimum; times normalised (EMG may start before the "
              "movement, < 0). Cross-correlation lag > 0: the control comes later.", "",
              "| actuator | model muscle | EMG channel | trials | control onset | EMG onset | "
              "onset diff | control peak | EMG peak | peak diff | r (zero lag) | xcorr peak "
              "| lag |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for a, e in emg["actuators"].items():
            L.append(f"| {a} | {e.get('muscle') or '?'} | {e.get('channel') or '–'} | "
                     f"{e['trials']} | {_n(e['control_onset'], '{:.2f}')} | "
                     f"{_n(e['emg_onset'], '{:.2f}')} | {_n(e['onset_difference'], '{:+.2f}')} | "
                     f"{_n(e['control_peak'], '{:.2f}')} | {_n(e['emg_peak'], '{:.2f}')} | "
                     f"{_n(e['peak_difference'], '{:+.2f}')} | {_n(e['correlation'], '{:.2f}')} "
                     f"| {_n(e['xcorr_peak'], '{:.2f}')} | {_n(e['xcorr_lag'], '{:+.2f}')} |")
        L += [""] + fig("controls_emg", "controls and EMG")
    else:
        L += ["Not compared (no controls in the prediction or no EMG in the trials).", ""]
    conv = m.get("convergence")
    L += ["## Optimizer convergence", ""]
    if conv:
        L += [f"{conv['generations']} generation(s); best cost {_n(conv['best_cost_first'], '{:.4g}')}"
              f" at the first, {_n(conv['best_cost_last'], '{:.4g}')} at the last.", "",
              ] + fig("convergence", "convergence")
    else:
        L += ["No per-generation feedback in the prediction.", ""]
    if m.get("identification"):
        from arm_records.identification import IdentificationSummary

        from .identify import report_section

        L += [report_section(IdentificationSummary.from_dict(m["identification"]))]
    if m.get("warnings"):
        L += ["## Warnings", ""] + [f"* {w}" for w in m["warnings"]] + [""]
    L += ["## Files", "", "* `metrics.json`: every number above (angles in rad)",
          "* `figures/*.png`, `figures/*.svg`"]
    if m.get("bag"):
        L.append("* `comparison_bag/`: both motions as MarkerArray and /tf for Foxglove Studio")
    L.append("")
    path.write_text("\n".join(L))
    return path
