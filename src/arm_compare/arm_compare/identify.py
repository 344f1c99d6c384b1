"""The criterion identified from a subject's trials, end to end (thesis section 6.4.4): the
subject's task (:mod:`arm_compare.subject`), the weights of chosen criteria that make the
prediction best match the trials (:mod:`arm_optimizer.identification`), optionally each
trial held out in turn (weights identified on the others, the held-out trial predicted from
its own start and end), the identified criterion solved again by the suite's solver and
re-simulated, and everything written to one folder:

    identification.yaml        the summary (arm_records.identification.IdentificationSummary)
    identified_problem.yaml    the problem file of the identified criterion
    subject_problem.yaml       the subject's task (the problem the weights were found on)
    prediction/                the identified prediction's bag (/optimizer/* and
                               /identify/result), comparable with arm-compare
    figures/identification.png the trials, their mean and the prediction; the weights; the
                               search's loss
    identification.md          the report's section: weights, shares, fits
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .errors import CompareError
from .subject import SubjectTask, cut_on_model, observations, subject_task

DEFAULT_CRITERIA = ("final_time", "joint_reaction", "effort", "angle_jerk")


@dataclass
class IdentifyRun:
    summary: object            # arm_records IdentificationSummary
    identification: object     # arm_optimizer.identification.Identification
    solution: object           # the confirmed prediction (arm_optimizer Solution) or None
    out_dir: Path
    files: dict


#: how the predictions are fitted to the trials: each trial from its own start and end
#: (``trials``), or one prediction of the mean task against the trials' mean (``mean``)
FITS = ("trials", "mean")


def _held_out(trials, task, base, criteria, ident, executor, spi, callback, body=None,
              movement="hand_speed", fit="trials"):
    """Leave-one-trial-out: per trial, the weights identified on the others (from the
    full identification's weights, on its scales), then that trial predicted from its own
    start and end with them (the best optimum from the fold's predictions, of its mean
    task and of each of its trials, and from the fold's trials moved onto its task,
    WeightedProblem.transplant; never from its own motion) and compared with it alone."""
    from arm_optimizer.identification import forward, identify, inner_fit

    out = []
    for k, tr in enumerate(trials):
        rest = [t for i, t in enumerate(trials) if i != k]
        fold = identify(task.without(tr.name).problem(base, body=body),
                        observations(rest, movement=movement,
                                     own_tasks=fit == "trials"), criteria,
                        scales=ident.scales, executor=executor, start=ident.weights,
                        step=0.125, steps_per_interval=spi,
                        reference=(np.asarray(ident.scales), ident.w))
        own = subject_task([tr])
        trained = observations(rest, movement=movement)
        r, _ = forward(own.problem(base, body=body), criteria, fold.weights, fold.scales,
                       steps_per_interval=spi, w0=[fold.w] + list(fold.trial_w),
                       motions=[(trained.tau, q, T) for q, T in
                                zip(trained.q, trained.durations)])
        ok = r.success and r.violation <= 1e-6
        f = inner_fit(r, observations([tr], movement=movement)) if ok else None
        row = {"trial": tr.name, "weights": [float(v) for v in fold.weights],
               "solved": bool(ok)}
        if f is not None:
            row.update({"rms_deg": dict(zip(task.joint_names, f.rms_deg)),
                        "duration": f.duration, "observed_duration": f.observed_duration})
        out.append(row)
        if callback is not None:
            callback({"held_out": tr.name, **row})
    return out


def run_identification(trials, problem, out_dir, criteria=DEFAULT_CRITERIA, executor=None,
                       steps_per_interval=4, bootstrap=0, seed=0, leave_one_out=False,
                       confirm=True, figures=True, callback=None, executor_name=None,
                       body=None, movement="hand_speed", fit="trials"):
    """Identify, check and write (module docstring); returns an :class:`IdentifyRun`.
    ``trials``: ObservedTrial records of one task; ``problem``: the built-in problem whose
    model, bounds and constraints the prediction keeps (bio_reach for task 1); ``body``
    (arm_model.scaling.Body): the model scaled to the subject; ``movement``: how the trials
    were cut, and a prediction alike (subject.observations); ``fit``: one of
    :data:`FITS`."""
    from arm_optimizer.errors import ProblemError
    from arm_optimizer.identification import identify
    from arm_records.identification import IdentificationSummary

    t0 = time.perf_counter()
    trials = list(trials)
    out_dir = Path(out_dir)
    if (out_dir / "prediction").exists():
        raise CompareError(f"{out_dir / 'prediction'} exists: choose a new output folder")
    if fit not in FITS:
        raise CompareError(f"fit must be one of {', '.join(FITS)}, got {fit!r}")
    if movement == "hand_speed":
        # the trials cut on the model's hand, the point a prediction is cut on (model_cut);
        # their tasks taken at that cut
        trials = cut_on_model(trials, problem, body)
    task = subject_task(trials)
    spec = task.problem(problem, body=body)
    obs = observations(trials, movement=movement, own_tasks=fit == "trials")
    try:
        ident = identify(spec, obs, list(criteria), executor=executor,
                         steps_per_interval=steps_per_interval, bootstrap=bootstrap,
                         seed=seed, callback=callback)
        held = (_held_out(trials, task, problem, list(criteria), ident, executor,
                          steps_per_interval, callback, body, movement, fit)
                if leave_one_out else [])
    except ProblemError as exc:
        raise CompareError(str(exc)) from None
    solution = definition = None
    confirmed = None
    if confirm:
        from arm_optimizer.identification import confirm as confirm_solve

        solution, definition = confirm_solve(spec, ident)
        from arm_optimizer.identification import fit as motion_fit

        tr = solution.evaluation
        n = len(task.joint_names)
        prob = definition.problem
        f = motion_fit(tr.tau, tr.x[:, :n], tr.final_time, obs,
                hand=prob.model.end_effector(tr.x[:, :n], prob.params))
        confirmed = {"success": bool(solution.success), "reason": solution.reason,
                     "final_time": float(solution.final_time),
                     "rms_deg": dict(zip(task.joint_names, f.rms_deg)),
                     "steps_per_interval": int(solution.steps_per_interval),
                     "resimulated_terminal_violation":
                         float(solution.resimulated_violations.get("terminal", np.nan))}
    summary = IdentificationSummary(
        problem=str(spec["name"]), task=task.task, criteria=list(ident.criteria),
        weights=list(ident.weights), scales=list(ident.scales),
        rms_deg=dict(zip(task.joint_names, ident.fit.rms_deg)),
        duration=float(ident.fit.duration), observed_duration=float(obs.duration),
        loss=float(ident.fit.loss), trials=list(obs.names), fit=fit,
        per_trial=[{**row, "rms_deg": dict(zip(task.joint_names, row["rms_deg"]))}
                   for row in ident.trials] or None,
        spread=ident.spread() if ident.bootstrap else None,
        bootstrap=ident.bootstrap or None, held_out=held or None, confirmed=confirmed,
        evaluations=ident.evaluations, iterations=ident.iterations,
        seconds=time.perf_counter() - t0, executor=executor_name,
        steps_per_interval=ident.steps_per_interval, history=ident.history,
        message=ident.message)
    files = write_outputs(out_dir, summary, spec, ident, solution, obs, task, figures)
    return IdentifyRun(summary, ident, solution, out_dir, files)


def write_outputs(out_dir, summary, spec, ident, solution, obs, task, figures=True):
    from arm_optimizer.identification import weighted_spec

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    files["summary"] = out_dir / "identification.yaml"
    files["summary"].write_text(summary.to_yaml())
    files["subject_problem"] = out_dir / "subject_problem.yaml"
    files["subject_problem"].write_text(yaml.safe_dump(spec, sort_keys=False, width=100))
    files["identified_problem"] = out_dir / "identified_problem.yaml"
    files["identified_problem"].write_text(yaml.safe_dump(
        weighted_spec(spec, ident.criteria, ident.weights, ident.scales), sort_keys=False,
        width=100))
    if solution is not None:
        from arm_optimizer.recording import write_result_bag

        from arm_model.model import read_model_file

        coords = list(task.joint_names)
        controls = list(read_model_file(solution.model).get("controls") or [])
        files["bag"] = write_result_bag(out_dir / "prediction", solution, coords, controls,
                                        identification=summary)
    if figures:
        files["figure"] = identification_figure(out_dir / "figures" / "identification.png",
                                                summary, ident, obs, task)
    files["report"] = out_dir / "identification.md"
    files["report"].write_text(report_section(summary, files))
    return files


def identification_figure(path, summary, ident, obs, task):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = obs.q.shape[2]
    fig, axes = plt.subplots(1, n + 2, figsize=(4.2 * (n + 2), 3.6))
    for j in range(n):
        ax = axes[j]
        for q in obs.q:
            ax.plot(obs.tau, np.degrees(q[:, j]), color="0.75", lw=0.8)
        ax.plot(obs.tau, np.degrees(obs.mean[:, j]), color="k", lw=2, label="trials' mean")
        qm, dur = obs.measured(ident.tau, ident.q, ident.final_time, ident.hand)
        ax.plot(obs.tau, np.degrees(qm[:, j]), color="C3", lw=1.8, ls="--",
                label=f"identified ({dur:.3f} s moving, of {ident.final_time:.3f} s)")
        ax.set_title(f"{task.joint_names[j]}: RMS {summary.rms_deg[task.joint_names[j]]:.1f}"
                     " deg")
        ax.set_xlabel("normalised time of the movement (as the trials were cut)")
        ax.set_ylabel("deg")
        if j == 0:
            ax.legend(fontsize=7)
    ax = axes[n]
    x = np.arange(len(summary.criteria))
    ax.bar(x, summary.weights, color="C2",
           yerr=summary.spread if summary.spread else None, capsize=3)
    ax.set_xticks(x, summary.criteria, rotation=30, ha="right", fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_title("identified weights (normalised)")
    ax = axes[n + 1]
    hist = summary.history or []
    ax.semilogy([h["iteration"] for h in hist], [h["loss"] for h in hist], "o-")
    ax.set_xlabel("outer iteration")
    ax.set_title("misfit F (deg^2)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report_section(summary, files=None):
    """The report's section on the identified criterion (markdown)."""
    lines = ["## The identified criterion (inverse optimal control, thesis 6.4.4)", ""]
    lines.append(f"Problem {summary.problem} (task {summary.task}), identified on "
                 f"{len(summary.trials)} trials ({', '.join(summary.trials)}): "
                 f"{summary.iterations} outer iterations, {summary.evaluations} inner "
                 f"solves, {summary.seconds:.0f} s"
                 + (f" on {summary.executor}" if summary.executor else "") + ".")
    lines += ["", "| criterion | weight | spread (bootstrap SD) | scale |", "|---|---|---|---|"]
    spread = summary.spread or [float("nan")] * len(summary.criteria)
    for c, w, s, sc in zip(summary.criteria, summary.weights, spread, summary.scales):
        lines.append(f"| {c} | {w:.3f} | {'-' if s != s else f'{s:.3f}'} | {sc:.4g} |")
    lines += ["", "Weights are on normalised criteria (each divided by its scale: its value "
              "at the base problem's own optimum), so they are each term's share of the "
              "objective there.", ""]
    rms = ", ".join(f"{j} {v:.1f} deg" for j, v in summary.rms_deg.items())
    d = 100 * (summary.duration - summary.observed_duration) / summary.observed_duration
    how = ("each trial predicted from its own start and end" if summary.fit == "trials"
           else "one prediction of the mean task against the trials' mean")
    lines.append(f"Fit on the training trials ({how}): RMS {rms}; duration "
                 f"{summary.duration:.3f} s against {summary.observed_duration:.3f} s "
                 f"({d:+.1f} %).")
    for row in summary.per_trial or []:
        lines.append(f"- {row['trial']}: " + ", ".join(
            f"{j} {v:.1f} deg" for j, v in row["rms_deg"].items())
            + f", {row['duration']:.3f} s against {row['observed_duration']:.3f} s")
    if summary.confirmed:
        c = summary.confirmed
        lines.append(f"Re-solved at the problem's grid ({c['steps_per_interval']} per "
                     f"interval) and re-simulated: {'meets' if c['success'] else 'MISSES'} "
                     f"its constraints ({c['reason']}); RMS "
                     + ", ".join(f"{j} {v:.1f} deg" for j, v in c["rms_deg"].items())
                     + f", duration {c['final_time']:.3f} s.")
    if summary.held_out:
        lines += ["", "Held out (weights from the other trials, the trial's own start and "
                  "end):", "", "| trial | " + " | ".join(f"{j} RMS (deg)" for j in
                                                        summary.rms_deg) +
                  " | duration error |", "|---|" + "---|" * (len(summary.rms_deg) + 1)]
        for h in summary.held_out:
            if "rms_deg" not in h:
                lines.append(f"| {h['trial']} | not solved |")
                continue
            de = 100 * (h["duration"] - h["observed_duration"]) / h["observed_duration"]
            lines.append(f"| {h['trial']} | " + " | ".join(f"{v:.1f}" for v in
                                                         h["rms_deg"].values())
                         + f" | {de:+.1f} % |")
    if files and files.get("figure"):
        lines += ["", f"![identification]({Path(files['figure']).relative_to(Path(files['report']).parent)})"]
    return "\n".join(lines) + "\n"
