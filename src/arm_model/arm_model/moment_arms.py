"""Moment arms and muscle lengths over each coordinate's range, and their plot.

A muscle's moment arm about coordinate q_j is r_j = -dL/dq_j (the model's generated, exact
derivative of the path length; positive when the muscle's pull increases q_j). For each
coordinate the curves are swept over its range with the other coordinates held at their
range's middle, and over a grid of the other coordinates for the band the plot shades and
for the sign check (:func:`sign_changes`): a moment arm that changes sign inside the range is
the flaw of the thesis's straight muscles (section 4.2.4, Figure 4.5; section 6.4.1).

    arm-model moment-arms bio_arm bio_arm_3pt arm26 [--range q1 -1.75 1.37] [-o FILE.png]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ModelError


@dataclass
class MomentArmCurves:
    """One coordinate's sweep of one model: ``angles`` (S,), ``moment_arms`` and ``lengths``
    (S, muscles) at the other coordinates' middles, ``band_low``/``band_high`` (S, muscles)
    the moment arms' extremes over the other coordinates' grid."""

    model: str
    coordinate: str
    range: tuple
    muscles: list
    angles: np.ndarray
    moment_arms: np.ndarray
    lengths: np.ndarray
    band_low: np.ndarray
    band_high: np.ndarray


def coordinate_range(model, name, fallback=None):
    """The model's range of coordinate ``name``, else ``fallback[name]``, else [-pi, pi]."""
    if name in model.coordinate_ranges:
        return tuple(float(v) for v in model.coordinate_ranges[name])
    if fallback and name in fallback:
        return tuple(float(v) for v in fallback[name])
    return (-np.pi, np.pi)


def sweep(model, samples=181, grid=5, fallback_ranges=None):
    """:class:`MomentArmCurves` for every coordinate of ``model`` (zero velocities, full
    activation: neither changes a moment arm)."""
    if not model.muscles:
        raise ModelError(f"model {model.name} has no muscles")
    if samples < 2 or grid < 1:
        raise ModelError("moment-arm sweep needs samples >= 2 and grid >= 1")
    ranges = [coordinate_range(model, c, fallback_ranges) for c in model.coordinates]
    middles = np.array([(lo + hi) / 2 for lo, hi in ranges])
    n, k = model.n_q, len(model.muscles)
    u = np.ones((1, model.n_u))
    out = []
    for j, name in enumerate(model.coordinates):
        s = np.linspace(*ranges[j], samples)
        others = [i for i in range(n) if i != j]
        axes = [np.linspace(*ranges[i], grid) for i in others]
        combos = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(others), -1).T \
            if others else np.zeros((1, 0))
        q = np.repeat(middles[None, :], samples, axis=0)
        q[:, j] = s
        ms = model.muscle_state(np.hstack([q, np.zeros_like(q)]), u)
        arms = ms["moment_arms"][:, :, j]
        qg = np.repeat(middles[None, :], samples * len(combos), axis=0)
        qg[:, j] = np.repeat(s, len(combos))
        qg[:, others] = np.tile(combos, (samples, 1))
        band = model.muscle_state(np.hstack([qg, np.zeros_like(qg)]), u)["moment_arms"]
        band = band[:, :, j].reshape(samples, len(combos), k)
        out.append(MomentArmCurves(model.name, name, ranges[j], list(model.muscles), s, arms,
                                   ms["lengths"], band.min(axis=1), band.max(axis=1)))
    return out


#: a moment arm below this (m) counts as zero: the muscle does not span the coordinate
SPANS_TOLERANCE = 1e-9


def sign_changes(curves):
    """(muscle, coordinate) pairs whose moment arm takes both signs inside the range, over
    the band (every grid combination of the other coordinates)."""
    found = []
    for c in curves:
        for m, muscle in enumerate(c.muscles):
            lo, hi = c.band_low[:, m], c.band_high[:, m]
            if lo.min() < -SPANS_TOLERANCE and hi.max() > SPANS_TOLERANCE:
                found.append((muscle, c.coordinate))
    return found


def summary_lines(curves):
    """One line per muscle and coordinate it spans: the moment arm's extremes (mm)."""
    lines = []
    for c in curves:
        for m, muscle in enumerate(c.muscles):
            lo, hi = c.band_low[:, m].min(), c.band_high[:, m].max()
            if max(abs(lo), abs(hi)) <= SPANS_TOLERANCE:
                continue
            flag = "  CHANGES SIGN" if lo < -SPANS_TOLERANCE < SPANS_TOLERANCE < hi else ""
            lines.append(f"{c.model:>16} {c.coordinate:>16} {muscle:>16}  "
                         f"{1000 * lo:8.2f} .. {1000 * hi:8.2f} mm{flag}")
    return lines


def plot(curve_sets, path):
    """PNG: one row per model, one column per coordinate (at most 4), every muscle's moment
    arm (mm) against the coordinate (deg); the band is the range over the other
    coordinates."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = max(len(c) for c in curve_sets)
    fig, axes = plt.subplots(len(curve_sets), cols, figsize=(5.2 * cols, 3.6 * len(curve_sets)),
                             squeeze=False)
    for row, curves in zip(axes, curve_sets):
        for ax, c in zip(row, curves):
            deg = np.degrees(c.angles)
            for m, muscle in enumerate(c.muscles):
                if np.abs(c.band_high[:, m]).max() <= SPANS_TOLERANCE and \
                        np.abs(c.band_low[:, m]).max() <= SPANS_TOLERANCE:
                    continue
                (line,) = ax.plot(deg, 1000 * c.moment_arms[:, m], label=muscle)
                ax.fill_between(deg, 1000 * c.band_low[:, m], 1000 * c.band_high[:, m],
                                color=line.get_color(), alpha=0.15, linewidth=0)
            ax.axhline(0.0, color="k", linewidth=0.8)
            ax.set_title(f"{c.model}: about {c.coordinate}")
            ax.set_xlabel(f"{c.coordinate} (deg)")
            ax.set_ylabel("moment arm (mm)")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
        for ax in row[len(curves):]:
            ax.axis("off")
    fig.suptitle("Moment arm -dL/dq of every muscle over each coordinate's range "
                 "(others at mid-range; band: over their range)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
