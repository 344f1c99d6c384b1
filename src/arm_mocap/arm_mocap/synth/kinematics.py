"""Forward kinematics of the synthetic subject, and what the Optotrak would see of it:
marker positions with soft-tissue artefact, measurement noise and occlusions."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .subject import JOINT_BODIES, MARKER_BODY, Subject
from .motion import TrialMotion

CHAIN_JOINTS = ["sternoclavicular", "shoulder", "elbow", "wrist"]


@dataclass
class Pose:
    """Global pose of every body over a trial (mm)."""
    G: dict          # body -> (F, 3, 3): columns = body axes in the laboratory frame
    o: dict          # body -> (F, 3): body origin in the laboratory frame
    joints: dict     # joint -> (F, 3): joint centre in the laboratory frame
    markers: np.ndarray   # (F, 18, 3): markers where the skin would hold them rigidly
    sta: np.ndarray       # (F, 18, 3): soft-tissue displacement (laboratory frame)


def forward(subject: Subject, motion: TrialMotion) -> Pose:
    G = {"thorax": motion.thorax_R.as_matrix()}
    o = {"thorax": subject.thorax_origin[None, :] + motion.thorax_shift}
    joints = {}
    parent = "thorax"
    for j in CHAIN_JOINTS:
        p, c = JOINT_BODIES[j]
        assert p == parent
        offset = subject.joint_offsets[j]
        o[c] = o[p] + G[p] @ offset
        G[c] = G[p] @ motion.R[j].as_matrix()
        joints[j] = o[c]
        parent = c
    F = len(motion.t)
    # soft-tissue artefact basis (section 5.6.1, Figure 5.5): displacements that follow
    # shoulder elevation and elbow flexion for the proximal markers, elbow, pronation and
    # wrist motion for the distal ones; ~0 in the calibration posture
    hum_axis = -G["humerus"][:, :, 1]
    elev = np.arccos(np.clip(-hum_axis[:, 1], -1.0, 1.0))
    el = motion.elbow_flexion
    prox = np.stack([1 - np.cos(elev), np.sin(elev) - np.sin(elev[:1]), 1 - np.cos(el),
                     np.sin(el) - np.sin(el[:1])], -1)
    dist = np.stack([1 - np.cos(el), np.sin(el) - np.sin(el[:1]),
                     np.sin(motion.pronation) - np.sin(motion.pronation[:1]),
                     np.sin(motion.wrist_flexion) - np.sin(motion.wrist_flexion[:1])], -1)
    markers = np.empty((F, 18, 3))
    sta = np.empty((F, 18, 3))
    for m in range(1, 19):
        b = MARKER_BODY[m]
        markers[:, m - 1] = o[b] + G[b] @ subject.markers[m]
        basis = prox if b in ("thorax", "clavicle", "humerus") else dist
        local = basis @ subject.sta_directions[m]                     # (F, 3) in body frame
        sta[:, m - 1] = np.einsum("fij,fj->fi", G[b], local)
    return Pose(G=G, o=o, joints=joints, markers=markers, sta=sta)


def observe(pose: Pose, rng, noise_mm=0.4, occlusion=True, sta_scale=1.0):
    """What the cameras record: markers + artefact + noise, NaN during occlusions."""
    F = pose.markers.shape[0]
    x = pose.markers + sta_scale * pose.sta + rng.normal(0.0, noise_mm, pose.markers.shape)
    if occlusion:
        # gaps: more on the hand and wrist (blocked by the limb and workspace), fewer proximal
        for m in range(1, 19):
            lam = 0.8 if m <= 7 else (0.4 if m <= 13 else 0.2)
            for _ in range(rng.poisson(lam)):
                length = int(rng.integers(3, 26))
                start = int(rng.integers(0, max(F - length, 1)))
                x[start:start + length, m - 1] = np.nan
    return x
