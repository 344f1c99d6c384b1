"""Processing of recordings: a whole session directory in the lab's scheme, or single files.

A *session directory* holds NDI files named as Table B.3 (``*`` any stem, io/naming.py):
``c#NNN.tsk`` / ``o#NNN.tsk`` (task trials), ``c#rom.tsk`` (a ``.tsk`` without a number: a
functional trial such as a range of motion, no task), ``c#*.cal`` / ``o#*.cal``
(calibration: ``c#.cal`` or ``c#001.cal``), ``c#*.end`` / ``o#*.end`` (end calibration) and
``o#*.0mg`` (background EMG), optionally ``trial_list.yaml`` (``trials: {number: task}``, as
Table 5.1). Functional trials enter the joint-centre fit (eq. 5.9 is over all frames of all
trials) and are reconstructed and converted, but get no movement and no task statistics. :func:`process_session` builds the subject's kinematic model from the
calibration and all trials (joint centres over every frame, section 5.3.4) and reconstructs
each trial: segment rotations, joint centres, relative-rotation angles, planar angles
(section 5.8.1), movement start and end and EMG envelopes; then per task the mean and SD
curves and the mean performance time (sections 5.6.2-5.6.3).

Which task a trial performed comes from ``trial_list.yaml`` when present, else from the 3D
file's header (description or user comment "task N"); otherwise it is unknown (null).

Any other file (an ``.n3d`` or ``.c3d`` recording) is a *standalone recording*: markers and
analog channels are carried over as they are, EMG-labelled analog channels get envelopes;
there is no segment reconstruction (its markers are not those of Table 5.2).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arm_records import topics
from arm_records.session import SessionSummary, TrialEntry

from . import emg as emg_mod
from .errors import MocapError, MocapFormatError
from .io import parse_name, read_c3d, read_ndi, sniff
from .protocol import EMG_CHANNELS, MARKER_LABELS, MARKER_RATE, TASKS, marker_label
from .reconstruction import KinematicModel
from .reconstruction.angles import angle_names
from .trials import Movement, detect_movement, task_statistics

_TASK_IN_TEXT = re.compile(r"\btask\s*#?\s*(\d+)\b|\bT\s*(\d)\b", re.I)


@dataclass
class TrialResult:
    """One converted trial (lengths mm, angles rad, EMG in the file's units)."""
    name: str
    kind: str                       # task / calibration / end_calibration / recording
    source: str                     # marker (or C3D) file
    rate: float
    markers: np.ndarray             # (F, N, 3) mm
    labels: list
    number: int = None
    task: int = None
    emg_source: str = None
    emg_raw: np.ndarray = None      # (F * per_frame, C)
    emg_envelope: np.ndarray = None # (F * per_frame, C') envelope channels
    emg_labels: list = None
    envelope_labels: list = None
    envelope_index: list = None     # indices of the enveloped channels in emg_raw
    emg_rate: float = None
    per_frame: int = None
    kin: object = None              # TrialKinematics
    movement: Movement = None
    recorded: str = ""
    warnings: list = field(default_factory=list)
    file_id: str = None             # the TrialName id its c#/o# files share (sessions)
    emg_resampled_from: float = None  # the analog file's rate when resampled to the frames
    stamp_offset: float = None      # s: its first frame on the session's clock (convert)

    @property
    def n_frames(self):
        return int(self.markers.shape[0])

    @property
    def duration(self):
        return self.n_frames / self.rate


@dataclass
class SessionResult:
    source: str
    trials: list
    model: KinematicModel = None
    sequences: str = "thesis"
    task_stats: dict = field(default_factory=dict)
    protocol: object = None         # protocols.Protocol
    emg_offset: np.ndarray = None
    emg_offset_source: str = None
    calibration: str = None
    end_calibration: str = None
    warnings: list = field(default_factory=list)

    def trial(self, name):
        for t in self.trials:
            if t.name == name:
                return t
        raise KeyError(name)


# ----------------------------------------------------------------------------- helpers
def _task_from_header(rec):
    for text in (rec.header.description, rec.header.user_comment):
        m = _TASK_IN_TEXT.search(text or "")
        if m:
            n = int(m.group(1) or m.group(2))
            if n in TASKS:
                return n
    return None


def _read_trial_list(directory):
    p = Path(directory) / "trial_list.yaml"
    if not p.is_file():
        return None
    import yaml
    try:
        data = yaml.safe_load(p.read_text())
        trials = data["trials"] if isinstance(data, dict) and "trials" in data else data
        out = {int(k): int(v) for k, v in dict(trials).items()}
    except Exception as exc:  # noqa: BLE001
        raise MocapError(f"cannot read the trial list ({exc})", source=str(p),
                         field="trials") from None
    for k, v in out.items():
        if v not in TASKS:
            raise MocapError(f"trial {k} has task {v}; tasks are 1..9", source=str(p),
                             field="trials")
    return out


def _bag_name(name, task):
    """The bag of a trial: its TrialName's id, and the task of a task trial."""
    return name.trial_id + (f"_task{task}" if name.kind == "task" and task else "")


def _fit_length(x, n, src, warns):
    """EMG of a trial cut or NaN-padded to ``n`` samples, with a warning when it is not."""
    if x.shape[0] == n:
        return x
    from .errors import format_warning
    if x.shape[0] > n:
        format_warning(f"{x.shape[0]} samples, {n} expected from the marker frames; the "
                       f"last {x.shape[0] - n} dropped", source=src, field="frames", sink=warns)
        return x[:n]
    format_warning(f"{x.shape[0]} samples, {n} expected from the marker frames; the missing "
                   "ones are NaN", source=src, field="frames", sink=warns)
    out = np.full((n, x.shape[1]), np.nan)
    out[:x.shape[0]] = x
    return out


def ndi_channel_labels(n_channels):
    """The thesis's EMG channel names (Table 5.3) for its 8 ODAU channels, else channelN."""
    return (list(EMG_CHANNELS) if n_channels == len(EMG_CHANNELS)
            else [f"channel{i + 1}" for i in range(n_channels)])


def attach_emg(tr, analog, analog_rate, source, labels, envelope_index=None, offset=None):
    """Put the analog samples of ``tr``'s marker frames on it (emg.align_to_frames: as
    recorded at an integer multiple of the marker rate, else resampled) with the envelopes
    of ``envelope_index`` (default every channel; section 5.4.3)."""
    raw, per, rate, resampled = emg_mod.align_to_frames(analog, analog_rate, tr.rate,
                                                        tr.n_frames)
    if resampled is None:
        raw = _fit_length(raw, tr.n_frames * per, source, tr.warnings)
    elif np.isnan(raw[-per:]).any() and np.asarray(analog).shape[0]:
        from .errors import format_warning
        short = int(np.isnan(raw[:, 0]).sum())
        format_warning(f"{np.asarray(analog).shape[0]} samples at {analog_rate} Hz end "
                       f"{short / rate:.3f} s before the last marker frame; those are NaN",
                       source=source, field="frames", sink=tr.warnings)
    idx = list(range(raw.shape[1])) if envelope_index is None else list(envelope_index)
    tr.emg_source, tr.emg_raw, tr.emg_rate, tr.per_frame = source, raw, rate, per
    tr.emg_resampled_from = resampled
    tr.emg_labels = list(labels)
    tr.envelope_index = idx
    tr.envelope_labels = [tr.emg_labels[i] for i in idx]
    off = None if offset is None else np.asarray(offset, float)[idx]
    tr.emg_envelope = _envelope_nan_safe(raw[:, idx], rate, off) if idx else None


def _envelope_nan_safe(raw, rate, offset):
    """Envelope of the finite part (a NaN-padded tail stays NaN)."""
    good = np.isfinite(raw).all(axis=1)
    env = np.full(raw.shape, np.nan)
    if good.sum() > 12:
        last = int(np.flatnonzero(good)[-1]) + 1
        env[:last] = emg_mod.envelope(np.nan_to_num(raw[:last]), rate, offset)
    return env


def discover(directory):
    """{TrialName.key: {"markers": path, "analog": path, "name": TrialName}} and the
    background files (``o#*.0mg``)."""
    d = Path(directory)
    if not d.is_dir():
        raise MocapError("not a directory", source=str(d))
    groups, background = {}, []
    for p in sorted(d.iterdir()):
        name = parse_name(p)
        if name is None or not p.is_file():
            continue
        if name.kind == "background":
            if name.signal == "analog":
                background.append(p)
            continue
        files = groups.setdefault(name.key, {"name": name})
        if name.signal in files:
            raise MocapError(f"{files[name.signal].name} and {p.name} are one trial "
                             f"({name.trial_id}); keep one of them", source=str(d))
        files[name.signal] = p
    return groups, background


# ----------------------------------------------------------------------------- session
def process_session(directory, sequences="thesis", fraction=0.05, threshold=None,
                    segments=None, strict=False, protocol=None):
    """A :class:`SessionResult` for a session directory (see the module docstring), its
    markers as ``protocol`` places them (arm_mocap.protocols: a built-in name or a file, or
    a loaded Protocol; default ``thesis18``). ``segments`` overrides the protocol's segment
    markers (tests)."""
    from .protocols import Protocol, load_protocol

    proto = protocol if isinstance(protocol, Protocol) else load_protocol(protocol or
                                                                          "thesis18")
    if not proto.for_ndi:
        raise MocapError(f"protocol {proto.name} places its markers by C3D label only; an "
                         "NDI session needs each marker's index (its item in the 3D files)",
                         source=proto.source)
    d = Path(directory)
    groups, background = discover(d)
    if not groups:
        raise MocapError("no recordings named in the lab's scheme (c#*.tsk, c#*.cal, ...; "
                         "Table B.3)", source=str(d))
    cal_keys = [k for k in groups if k[0] == "calibration" and "markers" in groups[k]]
    if not cal_keys:
        raise MocapError("no calibration trial (c#*.cal): the segment frames need one "
                         "(section 5.3.4)", source=str(d))
    angle_names(sequences)      # validates the name
    trial_list = _read_trial_list(d)
    warnings = []
    # background EMG: the offset of every channel
    offset, offset_src = None, None
    if background:
        recs = [read_ndi(p, strict=strict, expect="analog") for p in background]
        for r in recs:
            warnings += r.warnings
        offset = np.mean([emg_mod.background_offset(r.analog) for r in recs], axis=0)
        offset_src = ", ".join(p.name for p in background)

    def order(k):
        rank = {"calibration": 0, "functional": 1, "task": 2, "end_calibration": 3}[k[0]]
        return (rank, 0, k[1], "") if isinstance(k[1], int) else (rank, 1, 0, k[1])

    trials = []
    rate = None
    for key in sorted(groups, key=order):
        files = groups[key]
        name = files["name"]
        kind, number = name.kind, name.number
        if "markers" not in files:
            warnings.append(f"{files['analog']}: no marker file {name.filename('c')} beside it; "
                            "skipped")
            continue
        rec = read_ndi(files["markers"], strict=strict, expect="3d")
        need = max(proto.markers.values())
        if rec.n_items < need:
            raise MocapFormatError(f"is {rec.n_items}; the protocol ({proto.name}) places "
                                   f"markers up to number {need}", source=rec.path,
                                   field="items")
        if rate is None:
            rate = rec.rate
        elif abs(rec.rate - rate) > 1e-6:
            raise MocapFormatError(f"is {rec.rate} Hz; the session's other trials are at {rate} "
                                   "Hz", source=rec.path, field="frequency")
        task = None
        if kind == "task":
            task = trial_list.get(number) if trial_list else None
            if task is None:
                task = _task_from_header(rec)
        labels = {n: lab for lab, n in proto.markers.items()}
        tr = TrialResult(name=_bag_name(name, task), kind=kind, source=rec.path,
                         rate=rec.rate, markers=rec.markers,
                         labels=[labels.get(i, marker_label(i)) for i in range(1, rec.n_items + 1)],
                         number=number, task=task, file_id=name.trial_id,
                         recorded=f"{rec.header.date} {rec.header.time}".strip(),
                         warnings=list(rec.warnings))
        if "analog" in files:
            arec = read_ndi(files["analog"], strict=strict, expect="analog")
            tr.warnings += arec.warnings
            nch = arec.analog.shape[1]
            off = offset if offset is not None and len(offset) == nch else None
            if offset is not None and off is None:
                tr.warnings.append(f"{arec.path}: {nch} channels but the background EMG has "
                                   f"{len(offset)}; the trial's own mean is removed")
            attach_emg(tr, arec.analog, arec.rate, arec.path, ndi_channel_labels(nch),
                       offset=off)
        trials.append(tr)

    cal = next(t for t in trials if t.kind == "calibration")
    end = next((t for t in trials if t.kind == "end_calibration"), None)
    model = _reconstruct(trials, cal, [t for t in trials if t.kind != "calibration"], proto,
                         rate, sequences, fraction, threshold, end=end, segments=segments)
    result = SessionResult(source=str(d.resolve()), trials=trials, model=model, protocol=proto,
                           sequences=sequences, emg_offset=offset, emg_offset_source=offset_src,
                           calibration=cal.name, end_calibration=end.name if end else None,
                           warnings=warnings)
    result.task_stats = session_task_statistics(result)
    return result


def _reconstruct(trials, cal, motion, proto, rate, sequences, fraction, threshold=None,
                 end=None, segments=None):
    """The kinematic model of the calibration trial ``cal`` and the ``motion`` trials as the
    protocol places the markers (KinematicModel.build; an error names the protocol line),
    then every trial reconstructed and each task trial's movement detected from the
    protocol's hand marker (section 5.6.2). Returns the model."""
    try:
        model = KinematicModel.build(cal.markers, [t.markers for t in motion],
                                     trial_names=[t.name for t in motion],
                                     segments=segments or proto.segments,
                                     end_calibration=end.markers if end is not None else None,
                                     rate=rate, joints=proto.joints,
                                     hand_marker=proto.hand_marker,
                                     isb_landmarks=proto.isb_landmarks)
    except ValueError as exc:
        raise MocapError(f"{exc}{_protocol_line(proto, exc)}", source=cal.source) from None
    for tr in trials:
        tr.kin = model.reconstruct(tr.markers, sequences=sequences)
        if tr.kind == "task":
            try:
                path = model.hand_marker(tr.markers, tr.kin)
                tr.movement = detect_movement(path, tr.rate, fraction=fraction,
                                              threshold=threshold)
            except ValueError as exc:
                tr.warnings.append(f"{tr.source}: no movement detected ({exc})")
            if tr.movement is None:
                tr.warnings.append(f"{tr.source}: the hand marker never moves faster than the "
                                   "threshold; no start/end")
    return model


def _protocol_line(proto, exc):
    """`` (FILE, line N)`` of the protocol item a reconstruction error names."""
    m = re.match(r"(segment|joint) (\w+):", str(exc))
    if not m:
        return ""
    return f" ({proto.where('segments' if m.group(1) == 'segment' else 'joints', m.group(2))})"


def process_c3d_recordings(paths, protocol, static=None, sequences="thesis", fraction=0.05,
                           strict=False):
    """C3D recordings of one subject reconstructed with a C3D-labelled protocol (issue 10):
    the protocol's markers selected by label from each file, the segment frames from the
    static trial (``static``, else the first recording: local coordinates averaged over its
    frames, eq. 5.3), joint centres over every frame of every recording (functional, eq. 5.9)
    or from landmarks, then each recording reconstructed as an NDI session's trial is (joint
    and planar angles, residuals, movement start/end from the protocol's hand marker) with
    the envelopes of its EMG-labelled analog channels. Recordings are trials without a task
    number (kind task, task None); a separate static file is the calibration trial."""
    from .protocols import Protocol, load_protocol

    proto = protocol if isinstance(protocol, Protocol) else load_protocol(protocol)
    if not proto.for_c3d:
        raise MocapError(f"protocol {proto.name} does not give every marker a c3d label; a "
                         "C3D recording needs them (built-in: vicon_upper, thesis18)",
                         source=proto.source)
    angle_names(sequences)
    same = (lambda p: Path(p).resolve() == Path(static).resolve()) if static else \
        (lambda p: False)
    files = ([Path(static)] if static else []) + [Path(p) for p in paths if not same(p)]
    trials, rate, used = [], None, set()
    labels = sorted(proto.markers, key=proto.markers.get)
    for i, p in enumerate(files):
        rec = read_c3d(p, strict=strict)
        if rate is None:
            rate = rec.rate
        elif abs(rec.rate - rate) > 1e-6:
            raise MocapFormatError(f"is {rec.rate} Hz; the other recordings are at {rate} Hz",
                                   source=rec.path, field="point rate")
        name = _sanitize(p.stem)
        base, k = name, 2
        while name in used:
            name, k = f"{base}_{k}", k + 1
        used.add(name)
        kind = "calibration" if static and i == 0 else "task"
        tr = TrialResult(name=name, kind=kind, source=rec.path, rate=rec.rate,
                         markers=proto.select(rec.labels, rec.markers, rec.path),
                         labels=list(labels), file_id=name, warnings=list(rec.warnings))
        if rec.analog.shape[1] and rec.analog_rate:
            index = (proto.emg_index(rec.analog_labels, rec.path) if proto.emg_channels
                     else rec.emg_channels())
            attach_emg(tr, rec.analog, rec.analog_rate, rec.path,
                       [lab.replace(",", "_") for lab in rec.analog_labels],
                       envelope_index=index)
        trials.append(tr)
    cal = trials[0]
    model = _reconstruct(trials, cal, trials[1:], proto, rate, sequences, fraction)
    return SessionResult(source=str(Path(files[0]).resolve().parent), trials=trials,
                         model=model, protocol=proto, sequences=sequences,
                         calibration=cal.name, warnings=[])


def session_task_statistics(result):
    """Per task (section 5.6.2-5.6.3): mean and SD of the clipped, time-normalised planar
    angles, joint angles (101 points) and EMG envelopes (1000 points), performance times."""
    by_task = {}
    for tr in result.trials:
        if tr.kind == "task" and tr.task and tr.movement is not None and tr.movement.complete:
            by_task.setdefault(tr.task, []).append(tr)
    out = {}
    for task, trs in sorted(by_task.items()):
        items = []
        for tr in trs:
            curves = {"planar_angles": (tr.kin.planar, 1, ["q1", "q2"]),
                      "joint_angles": (tr.kin.angles, 1, tr.kin.angle_names)}
            if tr.emg_envelope is not None:
                curves["emg_envelope"] = (tr.emg_envelope, tr.per_frame, tr.envelope_labels)
            items.append({"name": tr.name, "movement": tr.movement, "curves": curves})
        out[task] = task_statistics(task, items, samples={"emg_envelope": 1000})
    return out


# ----------------------------------------------------------------------------- single files
def _sanitize(name):
    return re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_") or "recording"


def process_recording(path, strict=False, name=None):
    """A standalone recording (NDI 3D or C3D) as a :class:`TrialResult`, no reconstruction."""
    p = Path(path)
    kind = sniff(p)
    warns = []
    if kind == "c3d":
        rec = read_c3d(p, strict=strict)
        tr = TrialResult(name=name or _sanitize(f"{p.stem}_{p.suffix.lstrip('.')}"),
                         kind="recording", source=rec.path, rate=rec.rate, markers=rec.markers,
                         labels=[lab.replace(",", "_") for lab in rec.labels],
                         warnings=list(rec.warnings))
        if rec.analog.shape[1] and rec.analog_rate:
            attach_emg(tr, rec.analog, rec.analog_rate, rec.path,
                       [lab.replace(",", "_") for lab in rec.analog_labels],
                       envelope_index=rec.emg_channels())
        return tr
    nm = parse_name(p)
    rec = read_ndi(p, strict=strict)
    warns += rec.warnings
    stem = nm.trial_id if nm else _sanitize(f"{p.stem}_{p.suffix.lstrip('.')}")
    recorded = f"{rec.header.date} {rec.header.time}".strip()
    if rec.kind != "3d":
        return _analog_recording(rec, name or stem, recorded, warns)
    return TrialResult(name=name or stem, kind="recording", source=rec.path, rate=rec.rate,
                       markers=rec.markers,
                       labels=[marker_label(i + 1) for i in range(rec.n_items)],
                       recorded=recorded, warnings=warns)


def _analog_recording(rec, name, recorded, warns):
    """An ODAU (analog) file alone (EMG-only, or background EMG): no markers; its samples in
    blocks of ``per = round(rate / 80 Hz)`` (30 at 2400 Hz), one block per frame of the
    bag at ``rate / per`` Hz, so the EMG topics keep the layout of a trial's; the last block
    NaN-padded. Nothing is resampled."""
    n, c = rec.analog.shape
    per = max(1, int(round(rec.rate / MARKER_RATE)))
    frames = max(1, -(-n // per))
    analog = np.full((frames * per, c), np.nan)
    analog[:n] = rec.analog
    tr = TrialResult(name=name, kind="recording", source=rec.path, rate=rec.rate / per,
                     markers=np.zeros((frames, 0, 3)), labels=[], recorded=recorded,
                     warnings=warns)
    attach_emg(tr, analog, rec.rate, rec.path, ndi_channel_labels(c))
    return tr


def process_pair(markers, analog, strict=False, name=None):
    """A marker file (NDI 3D or C3D) and an ODAU analog file named explicitly as one
    recording (``arm-mocap convert --markers M --analog A``): the analog samples aligned
    with the marker frames (emg.align_to_frames: resampled when the analog rate is not an
    integer multiple of the marker rate, as the trial's summary entry says)."""
    tr = process_recording(markers, strict=strict, name=name)
    if not tr.markers.shape[1]:
        raise MocapError("holds no markers; --markers names a 3D (or C3D) file",
                         source=str(markers))
    if tr.emg_raw is not None:
        raise MocapError("already holds analog channels (a C3D file's own); convert it alone, "
                         "or name a marker file without them", source=str(markers))
    arec = read_ndi(analog, strict=strict, expect="analog")
    tr.warnings += arec.warnings
    attach_emg(tr, arec.analog, arec.rate, arec.path, ndi_channel_labels(arec.analog.shape[1]))
    return tr


# ----------------------------------------------------------------------------- summary
def _m(v):
    return [float(x) * 1e-3 for x in v]


GAP_S = 1.0          # s between trials placed one after the other (no usable header time)


def _recorded_datetime(text):
    """The header's date and time (NDI: ``dd/mm/yy HH:MM:SS``) as a datetime, or None."""
    import datetime as dt
    for fmt in ("%d/%m/%y %H:%M:%S", "%d/%m/%Y %H:%M:%S", "%Y-%m-%d %H:%M:%S"):
        try:
            return dt.datetime.strptime((text or "").strip(), fmt)
        except ValueError:
            continue
    return None


def place_on_session_clock(trials, stamp_offset=1.0):
    """Put every trial of a conversion on one time base (sets ``tr.stamp_offset``; a trial
    moved from its header time gets a warning; they are also returned). The rule: the earliest header date/time of the trials is at
    ``stamp_offset``; a trial with a header date/time (NDI ``dd/mm/yy HH:MM:SS``) starts
    that many seconds later, keeping the recording's order and spacing; a trial without one,
    or whose header time would start it before the previous trial has ended plus
    :data:`GAP_S`, starts at the first whole second after that. Taken in conversion order
    (calibration, functional trials, tasks by number, end calibration, then standalone
    recordings), so replaying the bags one after the other never overlaps them."""
    warnings = []
    times = [_recorded_datetime(tr.recorded) for tr in trials]
    known = [t for t in times if t is not None]
    base = min(known) if known else None
    origin = float(stamp_offset)
    cursor = origin
    for tr, when in zip(trials, times):
        earliest = origin + math.ceil(cursor - origin - 1e-9)
        want = origin + (when - base).total_seconds() if when is not None else None
        if want is not None and want < cursor - 1e-9:
            warnings.append(f"{tr.source}: its header time {tr.recorded} starts it before "
                            f"the previous trial has ended; placed at {earliest:.0f} s")
            tr.warnings.append(warnings[-1])
            want = None
        tr.stamp_offset = want if want is not None else earliest
        cursor = tr.stamp_offset + (tr.n_frames - 1) / tr.rate + GAP_S
    return warnings


def trial_summary(tr, stamp_offset):
    """The trial's entry in the session summary (arm_records.session.TrialEntry), its stamps
    from ``tr.stamp_offset`` (place_on_session_clock) or else ``stamp_offset``."""
    stamp_offset = tr.stamp_offset if tr.stamp_offset is not None else stamp_offset
    d = {"name": tr.name, "bag": tr.name, "kind": tr.kind, "number": tr.number,
         "task": tr.task, "task_name": TASKS[tr.task].name if tr.task else None,
         "marker_file": Path(tr.source).name if tr.markers.shape[1] else None,
         "emg_file": Path(tr.emg_source).name if tr.emg_source else None,
         "recorded": tr.recorded or None,
         "frames": tr.n_frames, "rate": float(tr.rate), "duration": float(tr.duration),
         "first_stamp": float(stamp_offset),
         "last_stamp": float(stamp_offset + (tr.n_frames - 1) / tr.rate)}
    if tr.movement is not None:
        mv = tr.movement.to_dict()
        d["movement"] = {"start_frame": mv["start_frame"], "end_frame": mv["end_frame"],
                         "start_time": mv["start_time"], "end_time": mv["end_time"],
                         "start_stamp": float(stamp_offset + mv["start_time"]),
                         "end_stamp": float(stamp_offset + mv["end_time"]),
                         "performance_time": mv["performance_time"],
                         "threshold": mv["threshold_mm_s"] * 1e-3,
                         "complete": mv["complete"]}
    elif tr.kind == "task":
        d["movement"] = None
    if tr.kin is not None:
        d["plane"] = {k: (v if not isinstance(v, list) else [float(x) for x in v])
                      for k, v in tr.kin.plane.to_dict().items()}
        d["segments_defined"] = {k: round(v, 4) for k, v in tr.kin.defined_fraction.items()}
        d["marker_residual_rms"] = {
            seg: {marker_label(m): (None if not np.isfinite(v) else round(v * 1e-3, 6))
                  for m, v in r.items()} for seg, r in tr.kin.residual_rms.items()}
    if tr.emg_rate:
        d["emg_rate"], d["emg_per_frame"] = float(tr.emg_rate), int(tr.per_frame)
        if tr.emg_resampled_from:
            d["emg_resampled"] = {"from_rate": float(tr.emg_resampled_from),
                                  "method": "scipy.signal.resample_poly (band-limited) to "
                                            "emg_rate, the first analog sample at the first "
                                            "frame's instant"}
    d["warnings"] = list(tr.warnings)
    return TrialEntry.from_dict(d, source=tr.name)


def session_summary(result=None, recordings=(), stamp_offset=1.0, sequences="thesis"):
    """The session summary (arm_records.session.SessionSummary: ``session.yaml`` and the
    ``/mocap/session`` message), metres."""
    from . import __version__
    trials = list(result.trials) if result is not None else []
    trials += list(recordings)
    first = trials[0] if trials else None
    out = {
        "created_by": f"arm_mocap {__version__}",
        "source": result.source if result is not None else None,
        "units": {"length": "m", "angle": "rad", "time": "s", "emg": "V (as recorded)"},
        "stamp_offset": float(stamp_offset),
        "stamp_rule": "one time base for the session's bags: header stamp and bag time of "
                      "marker frame k of a trial = its first_stamp + k / rate; the earliest "
                      "header date/time is at stamp_offset, a trial with one (dd/mm/yy "
                      "HH:MM:SS) starts that many seconds later, one without (or that "
                      "would overlap the previous) at the first whole second 1 s after the "
                      "previous trial's last frame; /mocap/session is 0.001 s before a "
                      "trial's first frame",
        "marker_rate": float(first.rate) if first else None,
        "topics": dict(topics.MOCAP_TOPICS),
    }
    if result is not None and result.model is not None:
        m = result.model
        em = next((t for t in result.trials if t.emg_rate), None)
        out.update({
            "emg_rate": float(em.emg_rate) if em else None,
            "emg_per_frame": int(em.per_frame) if em else None,
            "emg_channels": list(em.emg_labels) if em else None,
            "emg_offset": ({"source": result.emg_offset_source,
                            "values": [float(x) for x in result.emg_offset]}
                           if result.emg_offset is not None else
                           {"source": "each trial's own mean", "values": None}),
            "markers": (sorted(result.protocol.markers, key=result.protocol.markers.get)
                        if result.protocol is not None else list(MARKER_LABELS)),
            "protocol": result.protocol.to_dict() if result.protocol is not None else None,
            "angle_sequences": result.sequences,
            "joint_angle_names": angle_names(result.sequences),
            "planar_names": ["q1", "q2"],
            "segments": {n: [int(x) for x in d.markers] for n, d in m.segments.items()},
            "joint_centres": {n: jc.to_dict(1e-3) for n, jc in m.joints.items()},
            "joint_order": [j.name for j in m.joint_defs],
            "segment_lengths": {n: float(v) * 1e-3 for n, v in m.lengths.items()},
            "calibration": {"trial": result.calibration, "end_trial": result.end_calibration,
                            "max_distance_change": {n: float(v) * 1e-3 for n, v in
                                                    m.calibration_check.items()}},
            "tasks": {int(k): {"name": TASKS[k].name,
                               "trials": list(s.trials),
                               "mean_performance_time": s.mean_performance_time,
                               "sd_performance_time": s.sd_performance_time}
                      for k, s in result.task_stats.items()},
        })
    out["trials"] = [trial_summary(t, stamp_offset) for t in trials]
    out["warnings"] = list(result.warnings) if result is not None else []
    return SessionSummary(**out)
