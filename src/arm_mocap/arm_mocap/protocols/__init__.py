"""Marker protocols as data (issue 10): which markers a lab placed, how each segment frame is
built from them and how each joint centre is found. A protocol is a YAML file
(``format: arm_mocap.protocol/1``); the built-in ones are in this folder (``thesis18``: the
thesis's 18 Optotrak markers, Table 5.2 and section 5.3.2), a user's own file is read the
same way (``arm-mocap convert SESSION --protocol FILE``).

Layout (see thesis18.yaml)::

    markers:  {LABEL: {index: N, description: ...}}     # N: the marker's item in an NDI file
    segments: {NAME: {frame: thesis, markers: [LABEL, LABEL, LABEL, ...], borrowed: [LABEL]}}
    chain:    [NAME, ...]                                 # proximal to distal
    joints:   {NAME: {between: [PROXIMAL, DISTAL],
                      method: functional | landmarks | regression,
                      markers: [LABEL, ...],                  # markers: for landmarks
                      trials: [TRIAL, ...]}}                  # functional: which trials
              # regression: {regression: meskers1998, side: right | left,
              #              markers: {AC: LABEL, AA: LABEL, TS: LABEL, AI: LABEL, PC: LABEL}}
    emg_channels: [ANALOG_LABEL, ...]     # optional (C3D): the analog channels that are EMG
    laboratory: {forward: -X, up: +Z}     # optional (C3D): the recording's axes, turned into
                                          # the suite's X forward, Y up, Z right
    hand_marker: LABEL                                    # movement start/end (5.6.2)
    isb_landmarks: {EL: LABEL, EM: LABEL, RS: LABEL, US: LABEL}   # optional: ISB frames
    extends: NAME|FILE      # optional: a base protocol; markers, segments and joints given
                            # here add to or replace the base's by name

Joint method ``landmarks`` (``markers: [LABEL, ...]``): the centre is the mean of those
markers in the calibration trial (the elbow between the epicondyles, the wrist between the
styloids; ISB, Wu et al. 2005), fixed in both segments' frames.

Joint method ``regression``: a published regression on bony landmarks, where neither a
functional fit nor landmarks around the joint suit the data; ``meskers1998`` gives the
glenohumeral centre from the scapular landmarks AC, AA, TS, AI and PC (Meskers et al. 1998,
arm_mocap.reconstruction.regression). It is computed in every frame of the calibration trial
and fixed in both segments' frames, like a landmark centre.

Frame ``thesis`` (section 5.3.2): first marker the origin, second minus first the z axis,
third in the yz plane, every other marker carried. A marker belongs to the bone it lies on;
a segment may use a neighbour's marker only by listing it in its ``borrowed`` (the thesis's
sternum frame uses marker 16, which lies on the clavicle). Joint method ``functional``: eq. 5.6-5.9
between the two segments over every frame of every trial.

This version reconstructs the thesis's chain: the segments sternum, clavicle, humerus,
forearm and hand and the joints sternoclavicular, shoulder, elbow and wrist between them (the
planar angles of section 5.8.1 and the anatomical frames are built on those); the markers
that define them are the protocol's. A protocol is refused, before anything is read or
written, with a :class:`ProtocolError` naming its file, the line and the item: an unknown
segment or marker label, fewer than three markers for a frame, a marker on two segments
that neither borrows, a joint
between segments that are not neighbours in the chain, an unknown frame rule or method.
Collinear frame markers show in the calibration trial: that error names the segment's line.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import numpy as np
import yaml

from arm_records.values import ValueProblem, choice

from ..errors import MocapError
from ..reconstruction.regression import REGRESSIONS, SIDES

PROTOCOL_FORMAT = "arm_mocap.protocol/1"
MAX_INDEX = 32767
FRAME_RULES = ("thesis",)
JOINT_METHODS = ("functional", "landmarks", "regression")
THESIS_CHAIN = ("sternum", "clavicle", "humerus", "forearm", "hand")
THESIS_JOINTS = ("sternoclavicular", "shoulder", "elbow", "wrist")
ISB_ROLES = {"EL": "lateral epicondyle", "EM": "medial epicondyle", "RS": "radial styloid",
             "US": "ulnar styloid", "IJ": "incisura jugularis", "PX": "processus xiphoideus",
             "C7": "7th cervical vertebra", "T8": "8th thoracic vertebra"}
BUILTIN = ("thesis18", "thesis18_isb", "vicon_upper", "vicon_upper_meskers")


class ProtocolError(MocapError):
    """A protocol file that cannot be used; names the file, the line and the item."""


@dataclass(frozen=True)
class ProtocolJoint:
    name: str
    proximal: str
    distal: str
    method: str = "functional"
    landmarks: tuple = ()          # marker numbers whose mean is the centre ("landmarks"), or
    #                                the regression's landmarks in its order ("regression")
    trials: tuple = ()             # functional: the trials whose frames it uses (all if empty)
    regression: str = ""           # regression: its name (reconstruction.regression)
    side: str = "right"            # regression: the body side of the landmarks


@dataclass
class Protocol:
    """A loaded protocol: marker numbers (NDI items) by label, segments as marker numbers in
    frame order, the chain, the joints, the hand marker's number; ``lines`` where each item
    is in ``source`` (for errors found later, e.g. collinear markers)."""
    name: str
    source: str
    markers: dict                      # label -> NDI marker number
    segments: dict                     # segment -> [marker numbers]
    chain: list
    joints: list                       # ProtocolJoint, in chain order
    hand_marker: int
    frames: dict = field(default_factory=dict)     # segment -> frame rule
    lines: dict = field(default_factory=dict)      # ("segments", name) -> line (1-based)
    c3d_labels: dict = field(default_factory=dict)  # label -> C3D point label (C3D protocols)
    ndi_indices: bool = True           # the numbers are NDI items (else the protocol's order)
    isb_landmarks: dict = field(default_factory=dict)   # EL/EM/RS/US/IJ/PX/C7/T8 -> number
    emg_channels: list = field(default_factory=list)    # analog labels that are EMG (C3D)
    lab_rotation: np.ndarray = None    # recording axes -> the suite's (X forward, Y up, Z right)

    def emg_index(self, analog_labels, source):
        """Indices of the protocol's EMG channels among a recording's analog labels (a
        ``Subject:`` or device prefix before the last ':' is ignored); a label the recording
        lacks raises ProtocolError naming it."""
        plain = {}
        for i, lab in enumerate(analog_labels):
            plain.setdefault(str(lab), i)
        out = []
        for c in self.emg_channels:
            if c not in plain:
                raise ProtocolError(f"{source} has no analog channel labelled {c!r} "
                                    f"({self.where('emg_channels')})", source=self.source)
            out.append(plain[c])
        return out

    @property
    def for_c3d(self):
        """Every marker has a C3D label."""
        return bool(self.c3d_labels) and len(self.c3d_labels) == len(self.markers)

    @property
    def for_ndi(self):
        """Every marker has an NDI index (else the numbers are the protocol's order)."""
        return self.ndi_indices

    def select(self, labels, markers, source):
        """(F, K, 3) the protocol's markers from a C3D recording's ``markers`` (F, N, 3)
        with point ``labels`` (a ``Subject:`` prefix is ignored), marker number n in column
        n - 1 (the numbers of the protocol). A label the recording lacks raises
        ProtocolError naming it, the protocol line and the recording."""
        plain = {}
        for i, lab in enumerate(labels):
            plain.setdefault(str(lab), i)
            plain.setdefault(str(lab).split(":")[-1], i)
        out = np.full((markers.shape[0], max(self.markers.values()), 3), np.nan)
        for label, c3d in self.c3d_labels.items():
            if c3d not in plain:
                raise ProtocolError(f"{source} has no marker labelled {c3d!r} (marker {label}, "
                                    f"{self.where('markers', label)})", source=self.source)
            out[:, self.markers[label] - 1] = markers[:, plain[c3d]]
        if self.lab_rotation is not None:
            out = out @ self.lab_rotation.T
        return out

    def where(self, *item):
        """``FILE, line N`` of an item (``("segments", "humerus")``), for messages."""
        line = self.lines.get(tuple(item))
        return f"{self.source}, line {line}" if line else str(self.source)

    def to_dict(self):
        return {"name": self.name, "file": str(self.source)}


def load_protocol(name_or_path):
    """The :class:`Protocol` of a built-in name (``thesis18``) or a YAML file."""
    data, lines, source = _load(name_or_path, depth=0)
    return _build(data, lines, source)


def _load(name_or_path, depth):
    """(data, lines, source) of a protocol file, ``extends`` resolved: the base protocol's
    markers, segments and joints with this file's added or replacing them by name, its
    other keys replacing the base's."""
    text, source = _read(name_or_path)
    try:
        root = yaml.compose(text)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f", line {mark.line + 1}" if mark is not None else ""
        raise ProtocolError(f"not YAML ({getattr(exc, 'problem', exc)})",
                            source=f"{source}{line}") from None
    lines = _lines(root)
    if isinstance(data, dict) and "extends" in data:
        base_name = data.pop("extends")
        where = f"{source}, line {lines.get(('extends',), '?')}"
        if depth > 4:
            raise ProtocolError("extends: more than 5 levels (a loop?)", source=where)
        if not isinstance(base_name, str):
            raise ProtocolError(f"extends: a protocol name or file, got {base_name!r}",
                                source=where)
        if base_name not in BUILTIN and not Path(base_name).is_absolute():
            base_name = str(Path(str(name_or_path)).parent / base_name)
        base, _, _ = _load(base_name, depth + 1)
        merged = dict(base)
        for key, value in data.items():
            if key in ("markers", "segments", "joints") and isinstance(value, dict) \
                    and isinstance(base.get(key), dict):
                merged[key] = {**base[key], **value}
            else:
                merged[key] = value
        data = merged
    return data, lines, source


def _read(name_or_path):
    if str(name_or_path) in BUILTIN:
        res = files("arm_mocap.protocols") / f"{name_or_path}.yaml"
        return res.read_text(), f"protocol {name_or_path} ({res.name})"
    p = Path(name_or_path)
    try:
        found = p.is_file()
    except OSError as exc:               # a name too long for a path, say
        raise ProtocolError(f"not a protocol file name ({exc.strerror})",
                            source=f"{str(p):.120}") from None
    if not found:
        raise ProtocolError(f"no such protocol file (built-in protocols: "
                            f"{', '.join(BUILTIN)})", source=str(p))
    try:
        return p.read_text(encoding="utf-8"), str(p)
    except (OSError, UnicodeDecodeError) as exc:
        raise ProtocolError(f"cannot read it ({exc})", source=str(p)) from None


def _lines(root):
    """{path tuple: 1-based line} of every mapping key and sequence item of the document."""
    out = {}

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = path + (k.value,)
                out[key] = k.start_mark.line + 1
                walk(v, key)
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                out[path + (i,)] = v.start_mark.line + 1
                walk(v, path + (i,))
    if root is not None:
        walk(root, ())
    return out


def _build(data, lines, source):
    def fail(message, *item):
        line = None
        for n in range(len(item), 0, -1):          # the deepest item with a known line
            line = lines.get(tuple(item[:n]))
            if line:
                break
        where = f"{source}, line {line}" if line else str(source)
        what = " ".join(str(i) for i in item if not isinstance(i, int)) or "protocol"
        raise ProtocolError(f"{what}: {message}", source=where)

    if not isinstance(data, dict):
        fail("a protocol is a YAML mapping (format, name, markers, segments, chain, joints)")
    if data.get("format") != PROTOCOL_FORMAT:
        fail(f"format must be {PROTOCOL_FORMAT!r}, got {data.get('format')!r}", "format")
    known = {"format", "name", "description", "markers", "segments", "chain", "joints",
             "hand_marker", "extends", "isb_landmarks", "emg_channels", "laboratory"}
    for k in data:
        if k not in known:
            fail(f"unknown key (a protocol has {', '.join(sorted(known))})", k)
    markers = data.get("markers")
    if not isinstance(markers, dict) or not markers:
        fail("a mapping of marker labels to {index: N}", "markers")
    numbers, c3d = {}, {}
    keys = {frozenset(k for k in s if k in ("index", "c3d")) for s in markers.values()
            if isinstance(s, dict)}
    if len(keys) > 1:
        fail("every marker gives the same of index (NDI files) and c3d (C3D labels)",
             "markers")
    by_index = any("index" in k for k in keys)
    for k, (label, spec) in enumerate(markers.items()):
        if not isinstance(spec, dict) or not ({"index", "c3d"} & set(spec)):
            fail("needs {index: N} (the marker's item in an NDI file) and/or {c3d: LABEL}",
                 "markers", label)
        for key in spec:
            if key not in ("index", "c3d", "description"):
                fail("unknown key (a marker has index, c3d, description)", "markers", label,
                     key)
        if "c3d" in spec:
            name = spec["c3d"]
            if not isinstance(name, str) or not name.strip():
                fail(f"c3d must be the marker's C3D label, got {name!r}", "markers", label,
                     "c3d")
            if name in c3d.values():
                other = next(a for a, b in c3d.items() if b == name)
                fail(f"C3D label {name} is also marker {other}'s", "markers", label, "c3d")
            c3d[str(label)] = name
        if not by_index:
            numbers[str(label)] = k + 1          # its column in the selected markers
            continue
        idx = spec["index"]
        if isinstance(idx, bool) or not isinstance(idx, int) or not 1 <= idx <= MAX_INDEX:
            fail(f"index must be a marker number 1 ... {MAX_INDEX} (an NDI file's items are "
                 f"an int16), got {idx!r}", "markers", label, "index")
        if idx in numbers.values():
            other = next(k for k, v in numbers.items() if v == idx)
            fail(f"index {idx} is also marker {other}'s", "markers", label, "index")
        numbers[str(label)] = idx
    segments = data.get("segments")
    if not isinstance(segments, dict) or not segments:
        fail("a mapping of segment names to {frame, markers}", "segments")
    segs, frames, owner = {}, {}, {}
    for seg, spec in segments.items():
        if not isinstance(seg, str):
            fail(f"a segment name is text, got {seg!r}", "segments")
        if not isinstance(spec, dict):
            fail("needs {frame: thesis, markers: [...]}", "segments", seg)
        for k in spec:
            if k not in ("frame", "markers", "borrowed"):
                fail("unknown key (a segment has frame, markers, borrowed)", "segments", seg,
                     k)
        rule = spec.get("frame", "thesis")
        if rule not in FRAME_RULES:
            fail(f"unknown frame rule {rule!r} (known: {', '.join(FRAME_RULES)})",
                 "segments", seg, "frame")
        labels = spec.get("markers")
        if not isinstance(labels, list):
            fail("markers must be a list of marker labels", "segments", seg, "markers")
        if len(labels) < 3:
            fail(f"has {len(labels)} marker(s); a segment frame needs three or more",
                 "segments", seg, "markers")
        borrowed = spec.get("borrowed", [])
        if not isinstance(borrowed, list) or any(str(b) not in map(str, labels)
                                                 for b in borrowed):
            fail("borrowed lists markers of this segment's own markers list", "segments",
                 seg, "borrowed")
        nums = []
        for i, lab in enumerate(labels):
            if str(lab) not in numbers:
                fail(f"marker {lab!r} is not in the protocol's markers", "segments", seg,
                     "markers", i)
            if str(lab) in map(str, borrowed):
                nums.append(numbers[str(lab)])
                continue
            if str(lab) in owner:
                fail(f"marker {lab} is also on segment {owner[str(lab)]}: a marker lies on "
                     "one bone; list it under borrowed to use it on another", "segments",
                     seg, "markers", i)
            owner[str(lab)] = str(seg)
            nums.append(numbers[str(lab)])
        segs[str(seg)], frames[str(seg)] = nums, rule
    chain = data.get("chain")
    if not isinstance(chain, list) or not chain:
        fail("the segments from proximal to distal, a list", "chain")
    for i, seg in enumerate(chain):
        if not isinstance(seg, str) or seg not in segs:
            fail(f"unknown segment {seg!r} (segments: {', '.join(segs)})", "chain", i)
    if tuple(chain) != THESIS_CHAIN:
        fail(f"this version reconstructs the chain {', '.join(THESIS_CHAIN)}; got "
             f"{', '.join(map(str, chain))}", "chain")
    joints = data.get("joints")
    if not isinstance(joints, dict) or not joints:
        fail("a mapping of joint names to {between: [proximal, distal], method}", "joints")
    out_joints = []
    for name, spec in joints.items():
        if not isinstance(name, str):
            fail(f"a joint name is text, got {name!r}", "joints")
        if not isinstance(spec, dict) or not isinstance(spec.get("between"), list) \
                or len(spec["between"]) != 2:
            fail("needs between: [proximal, distal]", "joints", name)
        a, b = spec["between"]
        for k, seg in enumerate((a, b)):
            if not isinstance(seg, str) or seg not in segs:
                fail(f"unknown segment {seg!r} (segments: {', '.join(segs)})", "joints",
                     name, "between", k)
        if seg_pos(chain, b) - seg_pos(chain, a) != 1:
            fail(f"joins {a} and {b}, which are not neighbours in the chain "
                 f"({' - '.join(chain)}); a joint is between a segment and the next",
                 "joints", name, "between")
        method = _choice(spec.get("method", "functional"), JOINT_METHODS, fail, "joints",
                         name, "method")
        for k in spec:
            if k not in ("between", "method", "markers", "trials", "regression", "side"):
                fail("unknown key (a joint has between, method, markers, trials, regression, "
                     "side)", "joints", name, k)
        trials = spec.get("trials")
        if trials is not None and (method != "functional" or not isinstance(trials, list)
                                   or not trials or not all(isinstance(t, str)
                                                            for t in trials)):
            fail("trials: a list of trial names whose frames the functional fit uses",
                 "joints", name, "trials")
        landmarks = ()
        if method == "landmarks":
            labs = spec.get("markers")
            if not isinstance(labs, list) or not labs:
                fail("method landmarks needs markers: [LABEL, ...] (their mean is the "
                     "centre)", "joints", name, "markers")
            for i, lab in enumerate(labs):
                if str(lab) not in numbers:
                    fail(f"marker {lab!r} is not in the protocol's markers", "joints", name,
                         "markers", i)
            landmarks = tuple(numbers[str(lab)] for lab in labs)
        elif method == "regression":
            landmarks = _regression_landmarks(spec, numbers, fail, name)
        elif "markers" in spec:
            fail("markers belong to methods landmarks and regression", "joints", name,
                 "markers")
        for k in ("regression", "side"):
            if k in spec and method != "regression":
                fail(f"{k} belongs to method regression", "joints", name, k)
        out_joints.append(ProtocolJoint(str(name), a, b, method, landmarks,
                                        tuple(trials or ()),
                                        regression=str(spec.get("regression", "")),
                                        side=str(spec.get("side", "right"))))
    if tuple(sorted(j.name for j in out_joints)) != tuple(sorted(THESIS_JOINTS)):
        fail(f"this version reconstructs the joints {', '.join(THESIS_JOINTS)}; got "
             f"{', '.join(j.name for j in out_joints)}", "joints")
    out_joints.sort(key=lambda j: seg_pos(chain, j.proximal))
    isb = data.get("isb_landmarks") or {}
    if not isinstance(isb, dict):
        fail("a mapping of ISB landmark roles (EL, EM, RS, US) to marker labels",
             "isb_landmarks")
    isb_numbers = {}
    for role, lab in isb.items():
        if not isinstance(role, str) or role not in ISB_ROLES:
            fail(f"unknown landmark role {role!r} (known: {', '.join(ISB_ROLES)})",
                 "isb_landmarks", role)
        if str(lab) not in numbers:
            fail(f"marker {lab!r} is not in the protocol's markers", "isb_landmarks", role)
        isb_numbers[role] = numbers[str(lab)]
    if isb_numbers and not {"EL", "EM"} <= set(isb_numbers):
        fail("the humerus's ISB frame needs both epicondyles, EL and EM", "isb_landmarks")
    if ({"RS", "US"} & set(isb_numbers)) and not {"RS", "US"} <= set(isb_numbers):
        fail("the forearm's ISB frame needs both styloids, RS and US", "isb_landmarks")
    thorax = {"IJ", "PX", "C7", "T8"}
    if (thorax & set(isb_numbers)) and not thorax <= set(isb_numbers):
        fail("the thorax's ISB frame needs IJ, PX, C7 and T8", "isb_landmarks")
    emg = data.get("emg_channels")
    if emg is not None and (not isinstance(emg, list) or not emg
                            or not all(isinstance(c, str) for c in emg)):
        fail("a list of the analog channel labels that are EMG", "emg_channels")
    lab = data.get("laboratory")
    lab_rotation = None
    if lab is not None:
        axes = {"+X": (1, 0, 0), "-X": (-1, 0, 0), "+Y": (0, 1, 0), "-Y": (0, -1, 0),
                "+Z": (0, 0, 1), "-Z": (0, 0, -1)}
        if not isinstance(lab, dict) or set(lab) != {"forward", "up"}:
            fail("laboratory: {forward: AXIS, up: AXIS}, each one of +X -X +Y -Y +Z -Z (the "
                 "recording's axes that point forward and up)", "laboratory")
        for k in ("forward", "up"):
            _choice(lab[k], list(axes), fail, "laboratory", k)
        fwd, up = np.array(axes[lab["forward"]], float), np.array(axes[lab["up"]], float)
        if abs(fwd @ up) > 0:
            fail("forward and up must be different axes", "laboratory")
        lab_rotation = np.vstack([fwd, up, np.cross(fwd, up)])    # rows: the suite's X, Y, Z
    hand = data.get("hand_marker")
    if str(hand) not in numbers:
        fail(f"{hand!r} is not in the protocol's markers", "hand_marker")
    line_of = {("segments", s): lines.get(("segments", s)) for s in segs}
    line_of.update({("joints", j.name): lines.get(("joints", j.name)) for j in out_joints})
    line_of[("emg_channels",)] = lines.get(("emg_channels",))
    line_of.update({("markers", m): lines.get(("markers", m)) for m in numbers})
    return Protocol(name=str(data.get("name") or Path(str(source)).stem), source=str(source),
                    markers=numbers, segments=segs, chain=list(chain), joints=out_joints,
                    hand_marker=numbers[str(hand)], frames=frames, lines=line_of,
                    c3d_labels=c3d, ndi_indices=by_index, isb_landmarks=isb_numbers,
                    emg_channels=list(emg or []), lab_rotation=lab_rotation)


def _choice(value, choices, fail, *item):
    """arm_records.values.choice of the protocol's ``item``, refused through ``fail`` (the
    file, line and item named)."""
    try:
        return choice(value, item[-1], choices)
    except ValueProblem as exc:
        fail(str(exc).split(" ", 1)[1], *item)


def _regression_landmarks(spec, numbers, fail, name):
    """The marker numbers of a regression joint's landmarks, in the regression's order:
    ``regression: NAME``, ``markers: {ROLE: LABEL, ...}`` with every role it takes,
    ``side: right|left``."""
    model = _choice(spec.get("regression"), list(REGRESSIONS), fail, "joints", name,
                    "regression")
    roles = REGRESSIONS[model]
    _choice(spec.get("side", "right"), SIDES, fail, "joints", name, "side")
    labs = spec.get("markers")
    if not isinstance(labs, dict):
        fail(f"method regression needs markers: {{ROLE: LABEL}} for the roles "
             f"{', '.join(roles)} of {model}", "joints", name, "markers")
    for role in labs:
        if role not in roles:
            fail(f"{model} has no landmark {role!r} (its landmarks: {', '.join(roles)})",
                 "joints", name, "markers", role)
    out = []
    for role in roles:
        if role not in labs:
            fail(f"{model} needs landmark {role} (its landmarks: {', '.join(roles)})",
                 "joints", name, "markers")
        if str(labs[role]) not in numbers:
            fail(f"marker {labs[role]!r} is not in the protocol's markers", "joints", name,
                 "markers", role)
        out.append(numbers[str(labs[role])])
    return tuple(out)


def seg_pos(chain, seg):
    return chain.index(seg)
