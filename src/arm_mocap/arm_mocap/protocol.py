"""The thesis's collection protocol in data: markers, segments, joints, tasks, EMG channels.

Sources (Seth 1999, chapter 5): Table 5.2 (marker placement), section 5.3.2 (segment
definitions), section 5.6.1 (radius and ulna lumped into one forearm), Table 5.4 (segment
lengths), section 5.2.4 (the nine tasks), Table 5.1 (the randomised trial order),
section 5.4.1 (the eight EMG channels), sections 5.3.3 and 5.4.2 (80 Hz markers, 2400 Hz EMG).

Laboratory (global) frame, as in Figure 5.6: X anterior (forward), Y superior (vertical, up),
Z = X x Y, to the subject's right. Lengths in the core are millimetres (Optotrak units); the
bags carry metres.
"""
from __future__ import annotations

from dataclasses import dataclass

MARKER_RATE = 80.0          # Hz, section 5.3.3
EMG_RATE = 2400.0           # Hz, section 5.4.2: 30 x the marker rate
EMG_PER_FRAME = 30

# Table 5.2: marker number -> anatomical location
MARKERS = {
    1: "distal end of the middle finger proximal phalanx",
    2: "head of little finger metacarpal",
    3: "head of index finger metacarpal",
    4: "posterior of ulnar styloid process",
    5: "posterior of radial styloid process",
    6: "anterior of radial styloid process",
    7: "anterior of ulnar styloid process",
    8: "anterior ridge of the radius (2/3 proximal to distal)",
    9: "posterior ridge of the ulna (1/3 proximal to distal)",
    10: "olecranon (ulna)",
    11: "medial epicondyle (humerus)",
    12: "lateral epicondyle (humerus)",
    13: "greater tubercle (humerus)",
    14: "acromion (acromioclavicular junction)",
    15: "anterior ridge of clavicle (1/2 proximal to distal)",
    16: "sternoclavicular junction (on clavicle)",
    17: "angle of the 7th rib, left side of the thoracic cage",
    18: "sternum immediately above the xiphoid process",
}
N_MARKERS = 18


def marker_label(number):
    """Label of marker ``number`` (Table 5.2) in bags and summaries: ``M1`` ... ``M18``."""
    return f"M{int(number)}"


MARKER_LABELS = [marker_label(m) for m in range(1, N_MARKERS + 1)]

# Section 5.3.2 verbatim: first marker = origin, second - first = z axis, third in the yz plane.
SEGMENTS_THESIS = {
    "sternum": [18, 16, 17],
    "clavicle": [16, 14, 15],
    "humerus": [13, 12, 11],
    "radius": [12, 5, 8, 6],
    "ulna": [10, 7, 9, 4],
    "hand": [5, 3, 4, 1, 2, 6, 7],
}

# The definitions used by default: the thesis's, with radius and ulna lumped into one forearm
# (section 5.6.1) and every marker assigned only to the body it lies on (the styloid markers
# 4-7 are on the radius/ulna, marker 12 on the humerus), so that each segment is rigid up to
# soft-tissue movement. The forearm frame: origin olecranon (10), z towards the posterior
# radial styloid (5, the longest vector), yz plane through the posterior ulnar styloid (4)
# (the radius ridge, 8, is nearly on the line 10-5: the collinearity section 5.6.1 warns of).
SEGMENTS = {
    "sternum": [18, 16, 17],
    "clavicle": [16, 14, 15],
    "humerus": [13, 12, 11],
    "forearm": [10, 5, 4, 8, 6, 7, 9],
    "hand": [1, 3, 2],
}

# The kinematic chain sternum-clavicle-humerus-forearm-hand (section 5.3.4) and its joints.
CHAIN = ["sternum", "clavicle", "humerus", "forearm", "hand"]


@dataclass(frozen=True)
class Joint:
    name: str
    proximal: str
    distal: str


JOINTS = [
    Joint("sternoclavicular", "sternum", "clavicle"),
    Joint("shoulder", "clavicle", "humerus"),     # glenohumeral joint centre
    Joint("elbow", "humerus", "forearm"),
    Joint("wrist", "forearm", "hand"),
]
JOINT_BY_NAME = {j.name: j for j in JOINTS}

# Table 5.4: segment lengths between joint centres (or origin / distal marker), thesis values (cm)
SEGMENT_LENGTHS_THESIS_CM = {
    "sternum": 15.07,    # sternum origin (marker 18) to sternoclavicular joint centre
    "clavicle": 17.00,   # sternoclavicular to glenohumeral joint centre
    "humerus": 32.57,    # glenohumeral to elbow joint centre
    "forearm": 28.45,    # elbow to wrist joint centre
    "hand": 10.06,       # wrist joint centre to marker 1
}
# how each length is measured: (from, to); a joint name or ("marker", n)
SEGMENT_LENGTH_ENDS = {
    "sternum": (("origin", None), ("joint", "sternoclavicular")),
    "clavicle": (("joint", "sternoclavicular"), ("joint", "shoulder")),
    "humerus": (("joint", "shoulder"), ("joint", "elbow")),
    "forearm": (("joint", "elbow"), ("joint", "wrist")),
    "hand": (("joint", "wrist"), ("marker", 1)),
}

# Section 5.4.1: the eight EMG channels, in the order of the thesis's list.
EMG_CHANNELS = [
    "teres_major",
    "deltoid_anterior",
    "deltoid_middle",
    "deltoid_posterior",
    "pectoralis_major",
    "biceps_brachii",
    "triceps_brachii",
    "brachioradialis",
]


@dataclass(frozen=True)
class Task:
    number: int
    name: str
    description: str
    planar: bool = False
    load_kg: float = 0.0


# Section 5.2.4
TASKS = {
    1: Task(1, "vertical_reach", "from 'at ease' (arm alongside, palm inwards) to a maximum "
            "vertical reach", planar=True),
    2: Task(2, "horizontal_reach", "from the arm abducted 90 deg, parallel to the floor, to "
            "palm touch on the opposite (left) acromion", planar=True),
    3: Task(3, "diagonal_reach", "from the palm on the left hip to a target on a shelf ahead "
            "of and slightly above the right shoulder"),
    4: Task(4, "diagonal_reach_fast", "as task 3, as fast as possible"),
    5: Task(5, "horizontal_pass", "from the table right of a rectangular obstacle to a target "
            "left of it"),
    6: Task(6, "body_avoidance", "from the palm on the left hip to palm touch on a target on "
            "the back of the head"),
    7: Task(7, "vertical_lift", "as task 1 with a 5 kg load in hand", planar=True, load_kg=5.0),
    8: Task(8, "load_placement", "raise a 5 kg load from the table to a shelf just above "
            "shoulder height", load_kg=5.0),
    9: Task(9, "load_removal", "as task 8, lowering the load from the shelf to the table",
            load_kg=5.0),
}
TRIALS_PER_TASK = 5

# Table 5.1: collection trial number (1..45) -> task
TABLE_5_1 = [6, 5, 8, 1, 5, 3, 7, 6, 9, 4,
             3, 4, 2, 5, 2, 4, 5, 8, 9, 6,
             2, 4, 9, 1, 8, 7, 5, 2, 9, 6,
             7, 8, 2, 1, 3, 1, 7, 4, 3, 9,
             6, 1, 8, 7, 3]


def task_of(number):
    """The :class:`Task` for a task number (1..9); raises a clear error otherwise."""
    try:
        return TASKS[int(number)]
    except (KeyError, ValueError, TypeError):
        raise ValueError(f"unknown task {number!r}; tasks are 1..9 (section 5.2.4)") from None
