"""The synthetic subject: a kinematic chain sternum-clavicle-humerus-forearm-hand with known
joint centres and the 18 markers of Table 5.2 fixed on its bodies (up to soft-tissue
artefact).

Body frames are anatomical and, in the neutral posture (seated upright, arm hanging along
the side, palm inwards: the calibration posture of section 5.2.5), parallel to the
laboratory frame: X anterior, Y superior, Z to the right. Each body's origin is its
proximal joint centre (the thorax's is the skin point of marker 18). Dimensions follow
Table 5.4, scaled per subject.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..protocol import SEGMENT_LENGTHS_THESIS_CM

BODIES = ["thorax", "clavicle", "humerus", "forearm", "hand"]
# the reconstruction's segment that each body is seen as
BODY_SEGMENT = {"thorax": "sternum", "clavicle": "clavicle", "humerus": "humerus",
                "forearm": "forearm", "hand": "hand"}
# joint centre -> (parent body, child body); the child's origin is the joint centre
JOINT_BODIES = {"sternoclavicular": ("thorax", "clavicle"), "shoulder": ("clavicle", "humerus"),
                "elbow": ("humerus", "forearm"), "wrist": ("forearm", "hand")}
# which body each marker lies on
MARKER_BODY = {1: "hand", 2: "hand", 3: "hand",
               4: "forearm", 5: "forearm", 6: "forearm", 7: "forearm", 8: "forearm",
               9: "forearm", 10: "forearm",
               11: "humerus", 12: "humerus", 13: "humerus",
               14: "clavicle", 15: "clavicle", 16: "clavicle",
               17: "thorax", 18: "thorax"}
# soft-tissue artefact amplitude (mm) per marker: worst on the humerus (Figure 5.5), above
# the greater tubercle (13) in particular
STA_AMPLITUDE = {13: 7.0, 12: 2.5, 11: 2.5, 14: 1.2, 15: 1.2, 16: 0.5, 17: 0.5, 18: 0.5,
                 10: 1.5, 8: 2.0, 9: 2.0, 4: 1.0, 5: 1.0, 6: 1.0, 7: 1.0,
                 1: 1.0, 2: 1.0, 3: 1.0}


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


@dataclass
class Subject:
    """Geometry of one synthetic subject (all in mm, in body frames)."""
    lengths: dict                    # Table 5.4 lengths of this subject (mm)
    joint_offsets: dict              # joint -> position in its parent body frame
    markers: dict                    # marker number -> position in its body frame
    thorax_origin: np.ndarray        # global position of the thorax origin (marker 18 skin point)
    sta_directions: dict = field(default_factory=dict)   # marker -> (4, 3) basis coefficients
    height: float = 1.75             # m: 1.75 m times the subject's scale
    mass: float = 68.9               # kg: a body-mass index of 22.5 at that height

    def to_dict(self):
        return {
            "units": "mm",
            "frames": "anatomical body frames, parallel to the laboratory frame (X anterior, "
                      "Y superior, Z right) in the neutral posture; origin = proximal joint "
                      "centre (thorax: marker 18)",
            "segment_lengths": {k: float(v) for k, v in self.lengths.items()},
            "joint_centres": {j: {"parent": JOINT_BODIES[j][0], "child": JOINT_BODIES[j][1],
                                  "in_parent": [float(x) for x in self.joint_offsets[j]]}
                              for j in JOINT_BODIES},
            "markers": {str(m): {"body": MARKER_BODY[m],
                                 "in_body": [float(x) for x in self.markers[m]]}
                        for m in sorted(self.markers)},
            "thorax_origin": [float(x) for x in self.thorax_origin],
            "height_m": float(self.height),
            "mass_kg": float(self.mass),
        }


def make_subject(rng):
    """A subject with Table 5.4's proportions, scaled by 0.94-1.06, marker placement jittered."""
    scale = rng.uniform(0.94, 1.06)
    L = {k: 10.0 * v * scale * rng.uniform(0.98, 1.02)
         for k, v in SEGMENT_LENGTHS_THESIS_CM.items()}
    sc = L["sternum"] * _unit([0.0, 0.986, 0.166])            # SC joint centre in thorax
    gh = L["clavicle"] * _unit([-0.12, 0.06, 0.99])           # GH centre in clavicle
    el = np.array([0.0, -L["humerus"], 0.0])                  # elbow centre in humerus
    wr = np.array([0.0, -L["forearm"], 0.0])                  # wrist centre in forearm
    hand_tip = L["hand"] * _unit([0.05, -0.99, 0.08])         # marker 1 in hand
    Lh, Lf = L["humerus"], L["forearm"]
    m = {
        18: [0.0, 0.0, 0.0],
        17: [-40.0, 30.0, -130.0],
        16: [3.0, 2.0, 2.0],     # over the joint line: nearly at the SC joint centre
        15: list(0.5 * gh + np.array([18.0, 8.0, 0.0])),
        14: list(gh + np.array([-8.0, 36.0, 4.0])),
        13: [12.0, -15.0, 28.0],
        12: [-3.0, -Lh + 5.0, 32.0],
        11: [-5.0, -Lh + 8.0, -30.0],
        10: [-25.0, 12.0, 0.0],
        8: [18.0, -0.66 * Lf, 10.0],
        9: [-20.0, -0.33 * Lf, -6.0],
        5: [22.0, -Lf + 10.0, 10.0],
        6: [22.0, -Lf + 10.0, -10.0],
        4: [-20.0, -Lf + 10.0, 10.0],
        7: [-20.0, -Lf + 10.0, -10.0],
        1: list(hand_tip),
        3: [24.0, -72.0, 10.0],
        2: [-22.0, -64.0, 10.0],
    }
    markers = {}
    for k, v in m.items():
        jitter = np.zeros(3) if k == 18 else rng.normal(0.0, 0.5 if k == 16 else 1.5, 3)
        markers[k] = np.asarray(v, float) + jitter
    sta = {}
    for k, amp in STA_AMPLITUDE.items():
        d = rng.normal(0.0, 1.0, (4, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        sta[k] = amp * d * rng.uniform(0.6, 1.0, (4, 1))
    return Subject(lengths=L,
                   joint_offsets={"sternoclavicular": sc, "shoulder": gh, "elbow": el,
                                  "wrist": wr},
                   markers=markers,
                   thorax_origin=np.array([200.0, 700.0, 0.0]) + rng.normal(0, 5.0, 3),
                   sta_directions=sta, height=1.75 * scale,
                   mass=22.5 * (1.75 * scale) ** 2)
