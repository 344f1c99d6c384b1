"""The synthetic session written as C3D files (issue 10), so that the C3D path is tested
against truth like the NDI path.

``write_c3d_session(session, directory)``: one C3D file per trial (``calibration_001.c3d``,
``trial_001.c3d`` ..., ``end_calibration_001.c3d``; points at the marker rate, labels with a
subject prefix ``synth<seed>:``), with the 18 technical markers of Table 5.2 (``M1`` ...
``M18``, as recorded: artefact, noise, occlusions) and four anatomical landmarks of ISB
(Wu et al. 2005) placed on the generator's own joint axes: the lateral and medial
epicondyles ``EL``/``EM`` on the elbow's flexion axis, 30 mm either side of the true elbow
centre (fixed in the humerus), the radial and ulnar styloids ``RS``/``US`` on the wrist's
flexion axis 25 mm either side of the true wrist centre (fixed in the forearm), with the
same noise but no artefact or occlusion (a palpated landmark). Their midpoints are the true
joint centres. The EMG at its rate as analog channels labelled ``EMG <muscle>``. Beside
them the truth (truth.json, truth.yaml) as ``write_session`` writes it.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..protocol import EMG_CHANNELS, EMG_PER_FRAME

LANDMARKS = {"EL": ("humerus", "elbow", +30.0), "EM": ("humerus", "elbow", -30.0),
             "RS": ("forearm", "wrist", +25.0), "US": ("forearm", "wrist", -25.0)}


def landmark_positions(session, trial, rng, noise_mm=0.4):
    """(F, 4, 3) mm: EL, EM, RS, US of ``trial`` (see the module docstring)."""
    pose = trial.pose
    out = []
    for body, joint, half in LANDMARKS.values():
        axis = pose.G[body][:, :, 2]                 # the joint's flexion axis (body z)
        p = pose.joints[joint] + half * axis
        out.append(p + rng.normal(0.0, noise_mm, p.shape))
    return np.stack(out, axis=1)


def write_c3d_session(session, directory):
    """Write the session's trials as C3D files and its truth; returns the C3D paths."""
    import ezc3d
    import yaml

    from .session import truth_dict

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(np.random.SeedSequence([int(session.seed), 3003]))
    prefix = f"synth{session.seed}"
    labels = [f"{prefix}:M{m}" for m in range(1, 19)] + [f"{prefix}:{k}" for k in LANDMARKS]
    written = []
    for t in session.trials:
        X = np.concatenate([t.observed, landmark_positions(session, t, rng)], axis=1)
        c = ezc3d.c3d()
        c["parameters"]["POINT"]["RATE"]["value"] = [float(session.rate)]
        c["parameters"]["POINT"]["LABELS"]["value"] = labels
        c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
        pts = np.ones((4, X.shape[1], X.shape[0]))
        pts[:3] = np.transpose(X, (2, 1, 0))
        c["data"]["points"] = pts
        c["parameters"]["ANALOG"]["RATE"]["value"] = [float(session.rate * EMG_PER_FRAME)]
        c["parameters"]["ANALOG"]["LABELS"]["value"] = [f"EMG {n}" for n in EMG_CHANNELS]
        c["parameters"]["ANALOG"]["UNITS"]["value"] = ["V"] * len(EMG_CHANNELS)
        c["data"]["analogs"] = np.asarray(t.emg, float).T[None]
        path = d / f"{t.name}.c3d"
        tmp = d / f".{t.name}.part.c3d"          # ezc3d wants the .c3d suffix
        c.write(str(tmp))
        tmp.replace(path)
        written.append(path)
    (d / "truth.json").write_text(json.dumps(truth_dict(session, arrays=True)))
    (d / "truth.yaml").write_text(yaml.safe_dump(truth_dict(session, arrays=False),
                                                 sort_keys=False))
    return written


def isb_elbow_flexion(trial):
    """(F,) rad: the elbow flexion of Wu et al. (2005) of the generator's own landmarks (no
    noise) and GH centre: humerus frame Y from the epicondyles' midpoint E to GH, X = Y x
    (EL - EM), Z = X x Y; forearm frame Y from the ulnar styloid to E, X = Y x (RS - US),
    Z = X x Y; flexion the first angle of the Z-X-Y decomposition of the forearm frame in
    the humerus frame. The truth of an ISB elbow flexion (it differs from the generator's
    rotation about its own elbow axis by the ISB axes' definitions, about 2 deg RMS)."""
    from scipy.spatial.transform import Rotation

    pose = trial.pose
    lm = {k: pose.joints[j] + half * pose.G[b][:, :, 2] for k, (b, j, half) in LANDMARKS.items()}
    E = 0.5 * (lm["EL"] + lm["EM"])

    def frame(y, lateral):
        y = y / np.linalg.norm(y, axis=1, keepdims=True)
        x = np.cross(y, lateral)
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        return np.stack([x, y, np.cross(x, y)], axis=2)

    Ah = frame(pose.joints["shoulder"] - E, lm["EL"] - lm["EM"])
    Af = frame(E - lm["US"], lm["RS"] - lm["US"])
    O = np.einsum("fji,fjk->fik", Ah, Af)
    return np.unwrap(Rotation.from_matrix(O).as_euler("ZXY")[:, 0])
