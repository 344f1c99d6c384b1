"""Counter-movement: the initial shoulder extension before flexion (thesis 4.2.4, 5.8.2, 6.1).

"A counter-movement preceding the motion where the humerus is pulled back before swinging the
forearm forward" (4.2.4), seen in both the prediction and the subject, "more so in the loaded
case" (5.8.2). In bio_arm's convention q1 is the humerus angle from the anterior +x axis,
counter-clockwise (hanging arm -pi/2), so flexion raises q1 and extension lowers it: the
counter-movement is q1 falling below its start value before the main rise.

Measured here: the amplitude (q1 at the start minus the lowest q1 before the shoulder's main
flexion, rad), the normalised time of that lowest point, when q1 is back at its start value,
and the elbow flexion change up to the lowest point (the "immediate elbow flexion coupled
with a small counter-movement" of 6.1).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

DEFAULT_MIN_AMPLITUDE = math.radians(0.5)   # below this it is noise, not a counter-movement


@dataclass
class CounterMovement:
    present: bool
    amplitude: float          # rad, >= 0
    time: float               # normalised time of the deepest extension
    end_time: float           # normalised time q1 is back at its start value (NaN: never)
    elbow_flexion: float      # rad, q2 change from the start to the deepest extension

    def to_dict(self):
        return asdict(self)


def detect_counter_movement(tau, q1, q2=None, min_amplitude=DEFAULT_MIN_AMPLITUDE):
    """Counter-movement in one shoulder trajectory ``q1`` (rad) over normalised time ``tau``.

    The search runs from the start to the peak of shoulder flexion (the maximum of q1); the
    counter-movement is present when q1 drops at least ``min_amplitude`` below its start
    value there.
    """
    tau = np.asarray(tau, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    i_peak = int(np.argmax(q1))
    seg = q1[:i_peak + 1]
    i_min = int(np.argmin(seg))
    amp = float(q1[0] - seg[i_min])
    present = amp >= min_amplitude and i_min > 0
    end_time = float("nan")
    if present:
        back = np.flatnonzero(q1[i_min:] >= q1[0])
        if back.size:
            k = i_min + int(back[0])
            # linear interpolation of the crossing
            a, b = q1[k - 1], q1[k]
            f = (q1[0] - a) / (b - a) if b != a else 1.0
            end_time = float(tau[k - 1] + f * (tau[k] - tau[k - 1]))
    elbow = float(q2[i_min] - q2[0]) if q2 is not None else float("nan")
    return CounterMovement(present=bool(present), amplitude=max(amp, 0.0),
                           time=float(tau[i_min]) if present else float("nan"),
                           end_time=end_time, elbow_flexion=elbow if present else float("nan"))


def compare_counter_movements(predicted, trials):
    """Prediction (CounterMovement) against the trials' (list): the observed mean and SD of
    amplitude and timing over the trials that show one, and the differences."""
    found = [c for c in trials if c.present]
    amps = np.array([c.amplitude for c in found])
    times = np.array([c.time for c in found])

    def stats(x):
        if x.size == 0:
            return float("nan"), float("nan")
        return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0

    am, asd = stats(amps)
    tm, tsd = stats(times)
    return {
        "predicted": predicted.to_dict(),
        "trials": [c.to_dict() for c in trials],
        "observed_present": len(found) * 2 > len(trials),
        "observed_count": len(found),
        "observed_amplitude_mean": am,
        "observed_amplitude_sd": asd,
        "observed_time_mean": tm,
        "observed_time_sd": tsd,
        "amplitude_difference": (predicted.amplitude - am) if found else float("nan"),
        "time_difference": (predicted.time - tm) if (found and predicted.present)
        else float("nan"),
    }
