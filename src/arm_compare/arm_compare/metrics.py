"""Kinematic comparison in normalised time (thesis sections 5.6.2 and 5.8.2).

Trials of a task are clipped between movement start and end, normalised in time (0 at the
start, 1 at the end) and averaged on a common grid into the observed mean and standard
deviation (the "prototypical" trajectory of section 5.6.2); the prediction, normalised the
same way, is compared with that band as in Figures 5.23 and 5.25. Performance times are
compared as a ratio (0.328 s predicted against 1.13 s observed for task 1, section 5.8.2).
"""
from __future__ import annotations

import math

import numpy as np


def normalised_grid(points=101, start=0.0, stop=1.0):
    """Normalised time tau in [start, stop] with ``points`` samples."""
    points = int(points)
    if points < 2:
        raise ValueError("a grid needs 2 or more points")
    return np.linspace(float(start), float(stop), points)


def resample_normalised(t, y, start, end, tau):
    """Values of ``y(t)`` (N,) or (N, n) at t = start + tau (end - start), linearly
    interpolated (held at the ends outside the recording)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    tq = float(start) + np.asarray(tau, dtype=float) * (float(end) - float(start))
    if y.ndim == 1:
        return np.interp(tq, t, y)
    return np.column_stack([np.interp(tq, t, y[:, j]) for j in range(y.shape[1])])


def mean_band(curves):
    """Mean and standard deviation over trials of ``curves`` (trials, P[, n]); the sample
    SD (ddof 1, as Matlab's std) for two or more trials, zeros for one."""
    c = np.asarray(curves, dtype=float)
    mean = c.mean(axis=0)
    sd = c.std(axis=0, ddof=1) if c.shape[0] > 1 else np.zeros_like(mean)
    return mean, sd


def _corr(a, b):
    a = np.asarray(a, dtype=float) - np.mean(a)
    b = np.asarray(b, dtype=float) - np.mean(b)
    den = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b / den) if den > 0 else float("nan")


def joint_metrics(tau, predicted, mean, sd, band_tolerance=1e-9):
    """Per-joint numbers for one joint's curves on the grid ``tau``.

    rms_error / max_error: of prediction - observed mean (rad); max_error_time: the
    normalised time of the largest error; mean_error: the bias; correlation: Pearson's r
    (NaN if a curve is constant); fraction_in_band: fraction of grid points with
    |prediction - mean| <= SD (+ a rounding tolerance).
    """
    p, m, s = (np.asarray(x, dtype=float) for x in (predicted, mean, sd))
    err = p - m
    i = int(np.argmax(np.abs(err)))
    return {
        "rms_error": float(np.sqrt(np.mean(err ** 2))),
        "max_error": float(np.abs(err[i])),
        "max_error_time": float(tau[i]),
        "mean_error": float(np.mean(err)),
        "correlation": _corr(p, m),
        "fraction_in_band": float(np.mean(np.abs(err) <= s + band_tolerance)),
    }


def kinematic_metrics(tau, predicted, mean, sd, joint_names):
    """{joint: joint_metrics} for curves (P, n) on ``tau``."""
    return {name: joint_metrics(tau, predicted[:, j], mean[:, j], sd[:, j])
            for j, name in enumerate(joint_names)}


def performance_times(predicted_time, observed_times):
    """Predicted against observed performance time (s): mean, SD (ddof 1), the ratio
    predicted / observed mean (1: as fast as the subject; 0.29 for the thesis's task 1) and
    the ratio to each trial."""
    obs = np.asarray(observed_times, dtype=float)
    mean = float(obs.mean())
    sd = float(obs.std(ddof=1)) if obs.size > 1 else 0.0
    return {
        "predicted": float(predicted_time),
        "observed_mean": mean,
        "observed_sd": sd,
        "observed": [float(x) for x in obs],
        "ratio": float(predicted_time) / mean if mean > 0 else float("nan"),
        "ratio_per_trial": [float(predicted_time) / x if x > 0 else float("nan")
                            for x in obs],
    }
