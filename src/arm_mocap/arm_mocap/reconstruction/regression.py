"""Joint centres by a published regression on bony landmarks, for data whose joints cannot be
found functionally or from landmarks on either side of the joint (issue 10).

``meskers1998``: the glenohumeral rotation centre from five palpated scapular landmarks,
Meskers, van der Helm, Rozendaal and Rozing (1998), "In vivo estimation of the glenohumeral
joint rotation center from scapular bony landmarks by linear regression", J. Biomech.
31(1):93-96. The landmarks (ISB names, Wu et al. 2005):

    AC  the dorsal point of the acromioclavicular joint
    AA  angulus acromialis
    TS  trigonum spinae (the root of the spine)
    AI  angulus inferior
    PC  the most ventral point of the coracoid process

The regression is stated in the authors' scapular frame: origin AC, x from TS to AC (lateral),
z normal to the plane of AC, TS and AI (x cross (AC - AI), pointing back for a right
scapula), y = z cross x (up); landmarks in millimetres. In that frame (coefficients as
published and as in the authors' own code, ``ghestnew``)::

    GH_x = 18.9743 + 0.2434 PC_x + 0.2341 AI_x + 0.1590 |AI - AA| + 0.0558 PC_y
    GH_y = -3.8791 - 0.1002 |AC - PC| + 0.1732 PC_y - 0.3940 |AC - AA| + 0.1205 AI_x
    GH_z =  9.2629 - 0.2403 PC_y + 1.0255 PC_z + 0.1720 |TS - PC|

The equations are for a right scapula. A left one is mirrored through a plane before and the
result mirrored back (the frame's handedness is what changes sides); which plane does not
matter, the regression is built in the scapula's own frame.
"""
from __future__ import annotations

import numpy as np

MESKERS1998_ROLES = ("AC", "AA", "TS", "AI", "PC")
SIDES = ("right", "left")


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n


def meskers1998_glenohumeral(AC, AA, TS, AI, PC, side="right"):
    """Glenohumeral centre (..., 3) in the landmarks' coordinates (mm) from the scapular
    landmarks, each (..., 3) in mm: Meskers et al. (1998)'s regression, evaluated for every
    frame at once. NaN where a landmark is missing or AC, TS and AI are collinear."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    pts = [np.asarray(p, float) for p in (AC, AA, TS, AI, PC)]
    mirror = np.array([1.0, 1.0, -1.0]) if side == "left" else np.ones(3)
    ac, aa, ts, ai, pc = (p * mirror for p in pts)
    x = _unit(ac - ts)
    z = _unit(np.cross(x, ac - ai))
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=-2)                 # rows: the scapular axes

    def local(p):
        return np.einsum("...ij,...j->...i", R, p - ac)

    pc_l, ai_l = local(pc), local(ai)
    dist = lambda a, b: np.linalg.norm(a - b, axis=-1)   # noqa: E731 (frame-free)
    gh_x = (18.9743 + 0.2434 * pc_l[..., 0] + 0.2341 * ai_l[..., 0]
            + 0.1590 * dist(ai, aa) + 0.0558 * pc_l[..., 1])
    gh_y = (-3.8791 - 0.1002 * dist(ac, pc) + 0.1732 * pc_l[..., 1]
            - 0.3940 * dist(ac, aa) + 0.1205 * ai_l[..., 0])
    gh_z = (9.2629 - 0.2403 * pc_l[..., 1] + 1.0255 * pc_l[..., 2]
            + 0.1720 * dist(ts, pc))
    gh_local = np.stack([gh_x, gh_y, gh_z], axis=-1)
    gh = ac + np.einsum("...ji,...j->...i", R, gh_local)
    return gh * mirror


REGRESSIONS = {"meskers1998": MESKERS1998_ROLES}           # name -> its landmark roles
_ESTIMATES = {"meskers1998": meskers1998_glenohumeral}     # name -> the estimate


def regression_centre(model, landmarks, side="right"):
    """The centre (F, 3) of regression ``model`` from the landmark positions (F, K, 3), K in
    the order of REGRESSIONS[model]."""
    if model not in REGRESSIONS:
        raise ValueError(f"unknown regression {model!r} (known: {', '.join(REGRESSIONS)})")
    L = np.asarray(landmarks, float)
    if L.shape[-2] != len(REGRESSIONS[model]):
        raise ValueError(f"regression {model} takes {len(REGRESSIONS[model])} landmarks "
                         f"({', '.join(REGRESSIONS[model])}), got {L.shape[-2]}")
    return _ESTIMATES[model](*(L[..., k, :] for k in range(L.shape[-2])), side=side)
