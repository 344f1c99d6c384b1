"""Segment reference frames (eq. 5.1-5.2), local segment frames (eq. 5.3-5.4) and the "best"
local rotation from the visible markers (eq. 5.5), vectorised over frames.

Notation of section 5.3.4: the local rotation ``R`` (the thesis's script R) maps a vector
from global to local coordinates; its rows are the segment's unit axes i, j, k in global
coordinates (eq. 5.2). A marker at local position ``l`` is seen at ``o + R.T @ l``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_MARKERS = 3
MIN_SPREAD_MM2 = 1.0     # second principal variance of the visible local points (collinear)
MIN_FRAME_ANGLE_DEG = 2.0   # the three frame markers must span at least this angle


def segment_frame(p1, p2, p3):
    """Local rotation (eq. 5.1-5.2) of the frame defined by three points (..., 3) each.

    p1 origin; k = p2 - p1 (z); v = p3 - p1; i = v x k (x); j = k x i (y); normalised after
    the cross products. Returns ``R`` (..., 3, 3) with rows i^, j^, k^ (NaN if degenerate).
    """
    p1, p2, p3 = (np.asarray(p, float) for p in (p1, p2, p3))
    k = p2 - p1
    v = p3 - p1
    i = np.cross(v, k)
    j = np.cross(k, i)
    axes = np.stack([i, j, k], axis=-2)
    norm = np.linalg.norm(axes, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        R = axes / norm
    R[~np.isfinite(R).all(axis=(-1, -2))] = np.nan
    return R


@dataclass
class SegmentDefinition:
    """A segment's local frame L_s (eq. 5.4): its markers' fixed local coordinates (mm)."""
    name: str
    markers: list            # marker numbers, the first three define the frame (section 5.3.2)
    local: np.ndarray        # (M, 3) averaged local coordinates (eq. 5.3)
    frames_used: int         # calibration frames averaged
    spread: np.ndarray = None   # (M,) RMS deviation of each marker's local vector (mm)

    def to_dict(self):
        return {"markers": [int(m) for m in self.markers],
                "local_mm": {int(m): [float(x) for x in self.local[i]]
                             for i, m in enumerate(self.markers)},
                "calibration_frames": int(self.frames_used),
                "local_spread_mm": {int(m): float(self.spread[i])
                                    for i, m in enumerate(self.markers)}}


def calibrate_segment(name, markers, positions):
    """Local frame of a segment from a calibration trial.

    ``positions``: (F, M, 3) global positions of the segment's markers (in ``markers``
    order, NaN when missing). For each frame with the three defining markers present, the
    segment frame (eq. 5.1-5.2) maps every present marker into local coordinates
    l = R (p - o); they are averaged over the frames (eq. 5.3) into L_s (eq. 5.4).
    """
    X = np.asarray(positions, float)
    seen = np.isfinite(X[:, :3]).all(axis=(1, 2))
    if seen.any():
        a, b = X[seen, 1] - X[seen, 0], X[seen, 2] - X[seen, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            sin = np.linalg.norm(np.cross(a, b), axis=1) / (
                np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        angle = float(np.degrees(np.arcsin(np.clip(np.nan_to_num(np.median(sin)), 0, 1))))
        if angle < MIN_FRAME_ANGLE_DEG:
            raise ValueError(f"segment {name}: frame markers {list(markers[:3])} are collinear "
                             f"in the calibration trial (they span {angle:.2f} deg; a frame "
                             f"needs {MIN_FRAME_ANGLE_DEG:g} or more)")
    R = segment_frame(X[:, 0], X[:, 1], X[:, 2])
    ok = np.isfinite(R).all(axis=(1, 2))
    if not ok.any():
        raise ValueError(f"segment {name}: markers {markers[:3]} are never all visible in the "
                         "calibration trial")
    v = X[ok] - X[ok, :1]                                # (F', M, 3) from the origin marker
    local = np.einsum("fij,fmj->fmi", R[ok], v)           # (F', M, 3)
    with np.errstate(invalid="ignore"):
        mean = np.nanmean(local, axis=0)
        spread = np.sqrt(np.nanmean(np.sum((local - mean) ** 2, axis=2), axis=0))
    missing = ~np.isfinite(mean).all(axis=1)
    if missing.any():
        gone = [markers[i] for i in np.flatnonzero(missing)]
        raise ValueError(f"segment {name}: marker(s) {gone} never visible in the calibration "
                         "trial")
    return SegmentDefinition(name=name, markers=list(markers), local=mean,
                             frames_used=int(ok.sum()), spread=spread)


@dataclass
class SegmentMotion:
    """Per-frame pose of a segment: R (F, 3, 3) global->local, origin o (F, 3), NaN when
    fewer than three markers are visible (the rotation is then undefined)."""
    R: np.ndarray
    o: np.ndarray
    visible: np.ndarray      # (F,) number of markers used
    rms: np.ndarray          # (F,) RMS distance of the visible markers from the fit (mm)

    @property
    def defined(self):
        return np.isfinite(self.R[:, 0, 0])

    @property
    def G(self):
        """Local -> global rotation R.T (columns: segment axes in the laboratory frame)."""
        return np.swapaxes(self.R, 1, 2)


def best_rotation(local, positions, min_markers=MIN_MARKERS):
    """The "best" local rotation of eq. 5.5 at every frame, and the frame origin.

    Minimising eq. 5.5, the squared differences between all inter-marker vectors M_j - M_k
    and the rotated local ones R.T (L_j - L_k) subject to R R.T = I, is the orthogonal
    Procrustes problem on the centred point sets (the sum over all pairs equals m times the
    sum over deviations from the centroid), solved by an SVD with a proper-rotation
    correction. ``local`` (M, 3); ``positions`` (F, M, 3) with NaN for hidden markers.
    Frames with fewer than ``min_markers`` visible (or visible markers collinear) get NaN.
    The origin is the fitted position of the local origin, o = x_bar - R.T l_bar (the
    origin marker itself when it is visible and the segment rigid).
    """
    L = np.asarray(local, float)
    X = np.asarray(positions, float)
    F, M, _ = X.shape
    w = np.isfinite(X).all(axis=2).astype(float)              # (F, M)
    n = w.sum(axis=1)
    Xz = np.where(w[..., None] > 0, X, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        xbar = (w[..., None] * Xz).sum(axis=1) / n[:, None]
        lbar = (w @ L) / n[:, None]
    dl = (L[None] - lbar[:, None]) * w[..., None]             # (F, M, 3)
    dx = (Xz - xbar[:, None]) * w[..., None]
    H = np.einsum("fmi,fmj->fij", dl, dx)                     # sum (l - lbar)(x - xbar)^T
    ok = n >= min_markers
    # collinear visible markers give no rotation about their line
    C = np.einsum("fmi,fmj->fij", dl, dl) / np.maximum(n, 1)[:, None, None]
    ev = np.linalg.eigvalsh(np.where(ok[:, None, None], C, np.eye(3)))
    ok &= ev[:, 1] > MIN_SPREAD_MM2
    Hs = np.where(ok[:, None, None], H, np.eye(3))
    U, S, Vt = np.linalg.svd(Hs)
    d = np.sign(np.linalg.det(np.einsum("fji,fkj->fik", Vt, U)))   # det(V U^T)
    D = np.ones((F, 3))
    D[:, 2] = d
    G = np.einsum("fji,fj,fkj->fik", Vt, D, U)                # V diag(1,1,d) U^T: local->global
    o = xbar - np.einsum("fij,fj->fi", G, lbar)
    pred = o[:, None, :] + np.einsum("fij,mj->fmi", G, L)
    err = np.where(w > 0, np.linalg.norm(pred - Xz, axis=2), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt((err ** 2).sum(axis=1) / n)
    R = np.swapaxes(G, 1, 2).copy()
    R[~ok] = np.nan
    o[~ok] = np.nan
    rms[~ok] = np.nan
    return SegmentMotion(R=R, o=o, visible=n.astype(int), rms=rms)


def recreate_markers(definition, motion):
    """Markers re-created from the rotations (Figures 5.7-5.8): o + R.T l, (F, M, 3)."""
    return motion.o[:, None, :] + np.einsum("fji,mj->fmi", motion.R, definition.local)
