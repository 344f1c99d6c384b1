"""Stamps in integer nanoseconds, exact: seconds <-> (sec, nanosec) <-> ns.

Every bag of the suite stores times as integer ns (rosbag2 log times); message stamps are
(sec, nanosec) pairs. Floats appear only at the edges (a time in seconds handed in, or
read out for arithmetic), and are rounded once, to the nearest ns, with the carry into
``sec`` done exactly (the helpers this replaces computed ``round(frac * 1e9) % 1e9`` and
could lose a whole second).
"""
from __future__ import annotations

import math

import numpy as np

NS = 1_000_000_000
# The suite's time base for recorded motion: a record's first sample (a trial's first marker
# frame, a prediction's start) at 1 s, so that no stamp is zero and every bag of one run
# starts its motion at the same instant in a viewer.
MOTION_ORIGIN_NS = NS


def seconds_to_ns(t):
    """Nearest integer ns of ``t`` seconds (a finite number)."""
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f"time must be finite, got {t}")
    return int(round(t * NS))


def split_ns(ns):
    """(sec, nanosec) of ``ns``, with 0 <= nanosec < 1e9 (sec < 0 before the origin)."""
    ns = int(ns)
    return ns // NS, ns % NS


def split_seconds(t):
    """(sec, nanosec) of ``t`` seconds, rounded to the nearest ns."""
    return split_ns(seconds_to_ns(t))


def stamp_ns(stamp):
    """Integer ns of any object with ``sec`` and ``nanosec`` (rosbags or rclpy Time,
    Duration)."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def stamp_seconds(stamp):
    """Seconds (float) of an object with ``sec`` and ``nanosec``."""
    return stamp_ns(stamp) / NS


def frame_times_ns(n_frames, rate, offset_s=0.0):
    """Integer ns of frames 0..n-1 sampled at ``rate`` Hz from ``offset_s`` seconds: each
    rounded once from its exact time, so no error accumulates over a trial."""
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f"rate must be a positive number, got {rate}")
    k = np.arange(int(n_frames), dtype=np.int64)
    return np.int64(seconds_to_ns(offset_s)) + np.round(k * (NS / rate)).astype(np.int64)
