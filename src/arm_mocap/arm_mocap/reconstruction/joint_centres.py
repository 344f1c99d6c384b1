"""Joint centres by the linear least squares of eq. 5.6-5.9.

Two adjacent segments i-1 (proximal) and i (distal), with origins o and local rotations R,
share a joint centre C = o_{i-1} + R_{i-1}^T c_{i-1} = o_i + R_i^T c_i (eq. 5.6) with fixed
local vectors c. Over all frames of all trials (aleph frames) minimise eq. 5.7, i.e. solve
the regression y = X beta + v of eq. 5.9:

    y = o_{i-1} - o_i  (3 aleph x 1),   X = [-R_{i-1}^T  R_i^T]  (3 aleph x 6),
    beta = [c_{i-1}; c_i].

The residual v (per frame, the distance between the joint centre as carried by the two
segments) is reported.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class JointCentre:
    name: str
    proximal: str
    distal: str
    c_proximal: np.ndarray     # (3,) in the proximal segment frame (mm)
    c_distal: np.ndarray       # (3,) in the distal segment frame (mm)
    frames: int                # frames used (both segments defined)
    residual_rms: float        # mm, RMS of |v| over the frames
    residual_max: float        # mm
    condition: float           # condition number of X (large: the joint hardly moved)
    method: str = "functional"  # or "landmarks"

    def to_dict(self, unit=1.0):
        return {"proximal": self.proximal, "distal": self.distal, "method": self.method,
                "in_proximal": [float(x) * unit for x in self.c_proximal],
                "in_distal": [float(x) * unit for x in self.c_distal],
                "frames": int(self.frames),
                "residual_rms": float(self.residual_rms) * unit,
                "residual_max": float(self.residual_max) * unit,
                "condition_number": float(self.condition)}


def fit_joint_centre(name, proximal, distal, motions_p, motions_d):
    """Eq. 5.9 over every frame where both segments are defined.

    ``motions_p`` / ``motions_d``: lists (one per trial) of
    :class:`~arm_mocap.reconstruction.frames.SegmentMotion` of the two segments.
    """
    Rp = np.concatenate([m.R for m in motions_p])
    op = np.concatenate([m.o for m in motions_p])
    Rd = np.concatenate([m.R for m in motions_d])
    od = np.concatenate([m.o for m in motions_d])
    ok = np.isfinite(Rp[:, 0, 0]) & np.isfinite(Rd[:, 0, 0])
    n = int(ok.sum())
    if n < 2:
        raise ValueError(f"joint {name}: segments {proximal} and {distal} are both defined in "
                         f"only {n} frames")
    Rp, op, Rd, od = Rp[ok], op[ok], Rd[ok], od[ok]
    X = np.concatenate([-np.swapaxes(Rp, 1, 2), np.swapaxes(Rd, 1, 2)], axis=2)  # (n, 3, 6)
    y = (op - od)                                                                   # (n, 3)
    Xf = X.reshape(-1, 6)
    beta, *_ = np.linalg.lstsq(Xf, y.reshape(-1), rcond=None)
    v = y - np.einsum("fij,j->fi", X, beta)
    dist = np.linalg.norm(v, axis=1)
    s = np.linalg.svd(Xf, compute_uv=False)
    return JointCentre(name=name, proximal=proximal, distal=distal, c_proximal=beta[:3],
                       c_distal=beta[3:], frames=n,
                       residual_rms=float(np.sqrt(np.mean(dist ** 2))),
                       residual_max=float(dist.max()), condition=float(s[0] / s[-1]))


def landmark_joint_centre(name, proximal, distal, landmarks, calib_p, calib_d, motions_p,
                          motions_d):
    """A joint centre from anatomical landmarks: the mean of the landmark markers'
    positions ``landmarks`` (F, K, 3) in the calibration trial (e.g. the elbow as the
    midpoint of the two epicondyles, the wrist between the styloids; ISB, Wu et al. 2005),
    fixed in both segments' frames (:func:`fixed_joint_centre`)."""
    C = np.nanmean(np.asarray(landmarks, float), axis=1)                 # (F, 3)
    return fixed_joint_centre(name, proximal, distal, C, calib_p, calib_d, motions_p,
                              motions_d, method="landmarks")


def fixed_joint_centre(name, proximal, distal, C, calib_p, calib_d, motions_p, motions_d,
                       method):
    """A joint centre given as a point ``C`` (F, 3) in every frame of the calibration trial
    (from landmarks, or a regression on them), fixed in both segments' frames as the mean
    over its frames of R (C - o); then carried by the segments like a functional centre
    (eq. 5.6). ``residual_*``: the distance between the two carried positions over every
    frame of every trial (``motions_*``)."""
    C = np.asarray(C, float)
    cp = np.einsum("fij,fj->fi", calib_p.R, C - calib_p.o)
    cd = np.einsum("fij,fj->fi", calib_d.R, C - calib_d.o)
    ok = np.isfinite(cp).all(axis=1) & np.isfinite(cd).all(axis=1)
    if not ok.any():
        raise ValueError(f"joint {name} ({method}): its landmarks and segments {proximal} and "
                         f"{distal} are never all visible in the calibration trial")
    jc = JointCentre(name=name, proximal=proximal, distal=distal,
                     c_proximal=cp[ok].mean(axis=0), c_distal=cd[ok].mean(axis=0),
                     frames=int(ok.sum()), residual_rms=float("nan"),
                     residual_max=float("nan"), condition=float("nan"), method=method)
    gaps = []
    for mp, md in zip(motions_p, motions_d):
        a = mp.o + np.einsum("fji,j->fi", mp.R, jc.c_proximal)
        b = md.o + np.einsum("fji,j->fi", md.R, jc.c_distal)
        d = np.linalg.norm(a - b, axis=1)
        gaps.append(d[np.isfinite(d)])
    gaps = np.concatenate(gaps) if gaps else np.zeros(0)
    if gaps.size:
        jc.residual_rms = float(np.sqrt(np.mean(gaps ** 2)))
        jc.residual_max = float(gaps.max())
    return jc


def joint_centre_positions(jc, motion_p, motion_d):
    """Global joint-centre trajectory (F, 3): the mean of its positions as carried by the two
    segments (eq. 5.6) where both are defined, the one available otherwise, NaN when neither."""
    a = motion_p.o + np.einsum("fji,j->fi", motion_p.R, jc.c_proximal)
    b = motion_d.o + np.einsum("fji,j->fi", motion_d.R, jc.c_distal)
    both = np.stack([a, b])
    with np.errstate(invalid="ignore"):
        cnt = np.isfinite(both).all(axis=2).sum(axis=0)
        tot = np.nansum(both, axis=0)
        out = tot / np.maximum(cnt, 1)[:, None]
    out[cnt == 0] = np.nan
    return out
