"""Trials (sections 5.6.2-5.6.3): movement start and end, clipping, time normalisation and
per-task mean and standard deviation.

Start and end come from the hand marker's speed: "the points in time at which the slope of
the movement surpassed a small threshold (start) and then fell below the threshold (end) for
more than five continuous time frames". Here: the hand marker's path (gaps filled) is
smoothed (2nd-order zero-phase Butterworth, 6 Hz), its speed taken by central differences;
the threshold is ``fraction`` (default 5 %) of the trial's peak speed, or an absolute speed;
the start is the first frame of the first run of more than five frames above the threshold,
the end the first frame of the next run of more than five frames below it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

MIN_RUN = 6          # "more than five continuous time frames"


@dataclass
class Movement:
    start: int               # first moving frame
    end: int                 # first frame of the rest after the movement
    threshold: float         # mm/s
    peak_speed: float        # mm/s
    rate: float
    complete: bool = True    # False: no rest after the movement before the trial ends

    @property
    def start_time(self):
        return self.start / self.rate

    @property
    def end_time(self):
        return self.end / self.rate

    @property
    def performance_time(self):
        return (self.end - self.start) / self.rate

    def to_dict(self):
        return {"start_frame": int(self.start), "end_frame": int(self.end),
                "start_time": float(self.start_time), "end_time": float(self.end_time),
                "performance_time": float(self.performance_time),
                "threshold_mm_s": float(self.threshold), "peak_speed_mm_s": float(self.peak_speed),
                "complete": bool(self.complete)}


def fill_gaps(x, t=None):
    """Linear interpolation over NaN along axis 0, at sample times ``t`` (default: the frame
    index; ends: nearest value); all-NaN stays NaN. The one gap filler of the suite (a hidden
    marker, section 5.6.1; arm_compare fills undefined angles with it)."""
    x = np.array(x, dtype=float, copy=True)
    flat = x.reshape(x.shape[0], -1)
    idx = np.arange(x.shape[0]) if t is None else np.asarray(t, dtype=float)
    for c in range(flat.shape[1]):
        good = np.isfinite(flat[:, c])
        if good.any() and not good.all():
            flat[:, c] = np.interp(idx, idx[good], flat[good, c])
    return x


def lowpass(x, rate, cutoff, order=2):
    """Zero-phase Butterworth low-pass along axis 0 (unchanged when too short to pad)."""
    b, a = butter(order, cutoff / (0.5 * rate))
    if x.shape[0] <= 3 * max(len(a), len(b)):
        return np.asarray(x, float)
    return filtfilt(b, a, x, axis=0)


def hand_speed(positions, rate, cutoff=6.0):
    """(F,) speed (mm/s) of a (F, 3) path with gaps, smoothed at ``cutoff`` Hz."""
    p = fill_gaps(positions)
    if not np.isfinite(p).all():
        raise ValueError("the hand marker is never visible in this trial")
    p = lowpass(p, rate, cutoff)
    return np.linalg.norm(np.gradient(p, 1.0 / rate, axis=0), axis=1)


def _first_run(mask, start=0, n=MIN_RUN):
    """First index >= start where mask holds for n consecutive frames, else None."""
    m = np.asarray(mask[start:], bool).astype(int)
    if m.size < n:
        return None
    runs = np.convolve(m, np.ones(n, int), mode="valid")
    hit = np.flatnonzero(runs == n)
    return int(hit[0]) + start if hit.size else None


def detect_movement(positions, rate, fraction=0.05, threshold=None, cutoff=6.0,
                    min_run=MIN_RUN):
    """:class:`Movement` of a trial from the hand marker's (F, 3) path, or None if it rests.

    Raises ValueError for a ``fraction`` outside (0, 1) or a ``threshold`` that is not a
    positive finite speed (a NaN threshold would silently find no movement)."""
    if threshold is None and not 0.0 < fraction < 1.0:
        raise ValueError(f"movement threshold fraction must be between 0 and 1, got "
                         f"{fraction}")
    if threshold is not None and not 0.0 < float(threshold) < np.inf:
        raise ValueError(f"movement threshold must be a positive speed, got {threshold}")
    return movement_from_speed(hand_speed(positions, rate, cutoff), rate, fraction, threshold,
                               min_run)


def movement_from_speed(speed, rate, fraction=0.05, threshold=None, min_run=MIN_RUN):
    """The start/end rule of section 5.6.2 on any (F,) speed sampled at ``rate``: the first
    frame of the first run of ``min_run`` frames above the threshold (``fraction`` of the
    peak, or an absolute speed), the end the first frame of the next run of ``min_run``
    frames below it. :class:`Movement`, or None if the speed never exceeds it (NaN speeds
    count as rest). The one movement detector of the suite: :func:`detect_movement` applies
    it to the hand marker's speed, arm_compare to the joint angular speed of a trial whose
    session states no movement."""
    speed = np.nan_to_num(np.asarray(speed, dtype=float), nan=0.0)
    if speed.size == 0:
        return None
    peak = float(speed.max())
    thr = float(threshold) if threshold is not None else fraction * peak
    if not thr > 0:
        return None
    above = speed > thr
    start = _first_run(above, 0, min_run)
    if start is None:
        return None
    end = _first_run(~above, start, min_run)
    complete = end is not None
    if end is None:
        end = len(speed) - 1
    return Movement(start=start, end=end, threshold=thr, peak_speed=peak, rate=float(rate),
                    complete=complete)


def time_normalise(x, start, end, samples=101, per_frame=1):
    """Clip ``x`` (axis 0 at ``per_frame`` samples per marker frame) to [start, end] frames and
    resample it on ``samples`` points of normalised time 0..1 (linear interpolation; NaN
    where the clip has none)."""
    x = np.asarray(x, float)
    a, b = int(start) * per_frame, int(end) * per_frame
    clip = x[a:b + 1]
    if clip.shape[0] < 2:
        raise ValueError(f"clip [{start}, {end}] holds fewer than 2 samples")
    s = np.linspace(0.0, 1.0, clip.shape[0])
    u = np.linspace(0.0, 1.0, samples)
    flat = clip.reshape(clip.shape[0], -1)
    out = np.full((samples, flat.shape[1]), np.nan)
    for c in range(flat.shape[1]):
        good = np.isfinite(flat[:, c])
        if good.sum() >= 2:
            out[:, c] = np.interp(u, s[good], flat[good, c])
    return out.reshape((samples,) + x.shape[1:])


@dataclass
class TaskStatistics:
    """Per task: mean and SD over trials of time-normalised curves, and performance times."""
    task: int
    trials: list                 # trial names
    performance_times: list      # s
    curves: dict                 # name -> {"mean": (S, ...), "sd": (S, ...)}
    labels: dict                 # name -> channel labels

    @property
    def mean_performance_time(self):
        return float(np.mean(self.performance_times)) if self.performance_times else float("nan")

    @property
    def sd_performance_time(self):
        return float(np.std(self.performance_times, ddof=1)) if len(self.performance_times) > 1 \
            else 0.0


def task_statistics(task, items, samples=None):
    """Mean and SD (ddof=1) of each named curve over a task's trials.

    ``items``: list of dicts ``{"name", "movement": Movement, "curves": {name: (array,
    per_frame, labels)}}``; each curve is clipped to the trial's movement and normalised in
    time. ``samples``: {curve name: number of points} (default 101; the thesis samples EMG at
    1000 intervals, section 5.6.3).
    """
    samples = samples or {}
    names = []
    for it in items:
        for k in it["curves"]:
            if k not in names:
                names.append(k)
    curves, labels = {}, {}
    for k in names:
        stack = []
        for it in items:
            if k not in it["curves"]:
                continue
            arr, per_frame, labs = it["curves"][k]
            mv = it["movement"]
            stack.append(time_normalise(arr, mv.start, mv.end, samples.get(k, 101), per_frame))
            labels[k] = list(labs)
        st = np.stack(stack)
        with np.errstate(invalid="ignore"), _quiet():
            mean = np.nanmean(st, axis=0)
            sd = np.nanstd(st, axis=0, ddof=1) if st.shape[0] > 1 else np.zeros_like(mean)
        curves[k] = {"mean": mean, "sd": sd, "n": st.shape[0]}
    return TaskStatistics(task=int(task), trials=[it["name"] for it in items],
                          performance_times=[it["movement"].performance_time for it in items],
                          curves=curves, labels=labels)


class _quiet:
    def __enter__(self):
        import warnings
        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)
