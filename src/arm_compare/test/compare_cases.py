"""Constructed cases for the arm_compare tests (arm_compare.synthetic writes them in the exact
layouts of arm_optimizer and arm_mocap).

The "exact" set is laid out so that the normalised-time grid of 101 points falls on recorded
samples: trials of 1.25 s at 80 Hz (100 frames per movement, 0.4 s = 32 frames before it), and
predictions of 201 samples. Interpolation then adds no error, and numbers can be asserted
to rounding."""
import numpy as np

from arm_compare import synthetic as syn

T_OBS = 1.25
OFFSETS = np.array([0.05, 0.02])   # trials: f + OFFSETS and f - OFFSETS  ->  SD = OFFSETS * sqrt(2)
SHAPE = dict(cm_amplitude=0.08, cm_time=0.12, elbow_peak=1.5, elbow_time=0.4)


def f(tau):
    return syn.reach_angles(tau, **SHAPE)


def observed_pair(out, task=1, **kw):
    a = syn.write_observed_bag(out, f"task{task}_trial_a", task=task, performance_time=T_OBS,
                               angles=lambda s: f(s) + OFFSETS, **kw)
    b = syn.write_observed_bag(out, f"task{task}_trial_b", task=task, performance_time=T_OBS,
                               angles=lambda s: f(s) - OFFSETS, **kw)
    return [a, b]


