"""Relative rotations (eq. 5.11) and their decomposition into three angles.

R_i = R_i_local R_{i-1}_local^T (eq. 5.11) maps the proximal segment's coordinates to the
distal's; the distal frame's orientation in the proximal one is O_i = R_i^T, and it is O_i
that the sequences decompose (rotations that carry the proximal frame onto the distal).
The sternum's proximal frame is the laboratory (R_0 = I).

Sequences (``THESIS``, section 5.6.2, Figures 5.9-5.13; uppercase = proximal-frame axis,
lowercase = the moving body's axis):

* sternum / ground:      theta1 about X, theta2 about Y (space-fixed), theta3 about z (body);
* clavicle / sternum:    Z, y, z   (Euler Z-y-z);
* humerus / clavicle:    Z, y, z;
* forearm / humerus:     Z, y, z;
* hand / forearm:        Y, Z, X   (space-fixed, the forearm's axes).

``ISB`` (Wu et al. 2005, J Biomech 38:981) applies the ISB sequences to anatomical frames:
each segment's frame rotated by a constant so that in the calibration posture (upright,
arm alongside, palm inwards) its Y axis runs along the segment (distal -> proximal joint
centre; clavicle: Z from the sternoclavicular to the glenohumeral centre) and its axes are
parallel to the laboratory's X anterior, Y up, Z right. Sequences: thorax Z-X-Y
(flexion, lateral bending, axial rotation), sternoclavicular Y-X-Z (protraction, elevation,
axial rotation), shoulder (humerus / clavicle here, there is no scapula) Y-X-Y (plane of
elevation, elevation, axial rotation), elbow Z-X-Y (flexion, carrying angle, pronation),
wrist Z-X-Y (flexion, deviation, axial rotation). Angles in radians.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class AngleSequence:
    segment: str          # distal segment
    joint: str            # joint name prefix in JointState names
    scipy_seq: str        # scipy Euler sequence (upper: intrinsic, lower: extrinsic)
    order: tuple          # indices of scipy's angles that give theta1, theta2, theta3
    names: tuple          # the three JointState names


THESIS = [
    AngleSequence("sternum", "sternum", "YXZ", (1, 0, 2),
                  ("sternum_X", "sternum_Y", "sternum_z")),
    AngleSequence("clavicle", "sternoclavicular", "ZYZ", (0, 1, 2),
                  ("sternoclavicular_Z", "sternoclavicular_y", "sternoclavicular_z")),
    AngleSequence("humerus", "shoulder", "ZYZ", (0, 1, 2),
                  ("shoulder_Z", "shoulder_y", "shoulder_z")),
    AngleSequence("forearm", "elbow", "ZYZ", (0, 1, 2), ("elbow_Z", "elbow_y", "elbow_z")),
    AngleSequence("hand", "wrist", "yzx", (0, 1, 2), ("wrist_Y", "wrist_Z", "wrist_X")),
]
ISB = [
    AngleSequence("sternum", "thorax", "ZXY", (0, 1, 2),
                  ("thorax_flexion", "thorax_lateral_bending", "thorax_axial_rotation")),
    AngleSequence("clavicle", "sternoclavicular", "YXZ", (0, 1, 2),
                  ("sternoclavicular_protraction", "sternoclavicular_elevation",
                   "sternoclavicular_axial_rotation")),
    AngleSequence("humerus", "shoulder", "YXY", (0, 1, 2),
                  ("shoulder_plane_of_elevation", "shoulder_elevation",
                   "shoulder_axial_rotation")),
    AngleSequence("forearm", "elbow", "ZXY", (0, 1, 2),
                  ("elbow_flexion", "elbow_carrying_angle", "elbow_pronation")),
    AngleSequence("hand", "wrist", "ZXY", (0, 1, 2),
                  ("wrist_flexion", "wrist_deviation", "wrist_axial_rotation")),
]
SEQUENCES = {"thesis": THESIS, "isb": ISB}


def sequences(name):
    try:
        return SEQUENCES[str(name).lower()]
    except KeyError:
        raise ValueError(f"unknown angle sequences {name!r}; known: {', '.join(SEQUENCES)}") \
            from None


def angle_names(name):
    return [n for s in sequences(name) for n in s.names]


def relative_rotations(R_prox, R_dist):
    """Eq. 5.11: R_i = R_i R_{i-1}^T, (F, 3, 3); ``R_prox=None`` for the ground (identity)."""
    if R_prox is None:
        return np.array(R_dist, float)
    return np.einsum("fij,fkj->fik", R_dist, R_prox)


def _unwrap(a):
    out = a.copy()
    ok = np.isfinite(a)
    if ok.sum() > 1:
        out[ok] = np.unwrap(a[ok])
    return out


def decompose(O, seq: AngleSequence, unwrap=True):
    """(F, 3) angles (rad) of orientation matrices O (F, 3, 3) in a sequence; NaN stays NaN."""
    O = np.asarray(O, float)
    F = O.shape[0]
    out = np.full((F, 3), np.nan)
    ok = np.isfinite(O).all(axis=(1, 2))
    if ok.any():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)     # gimbal lock: scipy sets angle 3
            e = Rotation.from_matrix(O[ok]).as_euler(seq.scipy_seq)
        out[ok] = e[:, list(seq.order)]
    if unwrap:
        for k in range(3):
            out[:, k] = _unwrap(out[:, k])
    return out


def orientation(seq_set, R_prox, R_dist, align_prox=None, align_dist=None):
    """Orientation O of the distal frame in the proximal frame (F, 3, 3).

    ``align_*``: constant 3x3 C (segment-local coordinates of the anatomical axes) for the
    ISB option; the anatomical frame's local->global rotation is R^T C.
    """
    Gd = np.swapaxes(R_dist, 1, 2)
    if align_dist is not None:
        Gd = Gd @ align_dist
    if R_prox is None:
        return Gd
    Gp = np.swapaxes(R_prox, 1, 2)
    if align_prox is not None:
        Gp = Gp @ align_prox
    return np.einsum("fji,fjk->fik", Gp, Gd)


def mean_rotation(G):
    """The rotation nearest (Frobenius) to the mean of rotation matrices G (F, 3, 3) (NaN
    frames ignored)."""
    ok = np.isfinite(G).all(axis=(1, 2))
    M = G[ok].mean(axis=0)
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    return U @ np.diag([1.0, 1.0, d]) @ Vt
