"""rosbag2 (version 9, MCAP storage) bags of trials, written and read with rosbags (no ROS).

One bag per trial, a directory ``OUT/<trial>/`` with ``metadata.yaml`` and ``<trial>.mcap``.
Topics (marker frame k at time t_k = stamp_offset + k / rate, both as the bag's log time and,
for JointState, as ``header.stamp``; ``stamp_offset`` is the trial's place on the session's
one time base, its ``first_stamp``: arm_mocap.session.place_on_session_clock):

``/mocap/session``        std_msgs/String, once, at stamp_offset - 1 ms: the session summary
                          (the YAML of ``session.yaml``).
``/mocap/markers``        std_msgs/Float64MultiArray per frame: markers x 3 in metres, NaN
                          for a hidden marker; layout dim[0] = ("marker:M1,M2,...", N, 3N),
                          dim[1] = ("xyz", 3, 3).
``/mocap/planar_angles``  sensor_msgs/JointState per frame: names ["q1", "q2"] (bio_arm's
                          convention), positions (rad), velocities (rad/s); NaN where a
                          segment is undefined; frame_id "best_plane".
``/mocap/joint_angles``   sensor_msgs/JointState per frame: the relative-rotation angles
                          (rad) in the session's sequences (names such as ``shoulder_Z``,
                          or ``shoulder_elevation`` with ISB), no velocities.
``/mocap/emg/raw``        std_msgs/Float64MultiArray per marker frame k: the analog samples
                          30 k ... 30 k + 29 (those starting at the frame's instant), all
                          channels; layout dim[0] = ("sample", 30, 30 C),
                          dim[1] = ("channel:teres_major,...", C, C).
``/mocap/emg/envelope``   the same for the envelopes (section 5.4.3).

Standalone recordings (no reconstruction) have only the session, marker and EMG topics; an
ODAU (analog) file alone only the session and EMG topics, one message per block of
``round(rate / 80 Hz)`` samples (30 at 2400 Hz) at the block rate. The EMG samples per frame
and their rate are in the trial's summary entry (``emg_rate``, ``emg_per_frame``; with
``emg_resampled`` when an analog rate that is not an integer multiple of the marker rate was
resampled to the frames, arm_mocap.emg.align_to_frames).

Bags are written by arm_records.bagio.BagWriter: into ``OUT/.partial-<pid>-<name>/<name>``
and renamed to ``OUT/<name>`` only when complete (a re-conversion replaces the earlier bag
once the new one is whole), with MCAP chunk CRCs; an interrupted conversion never leaves a
half bag under the final name (a stale ``.partial-*`` directory is removed by the next
conversion into ``OUT``).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from arm_records import topics
from arm_records import bagio
from arm_records.bagio import BagWriter, RecordError
from arm_records.layout import layout_msg
from arm_records.layout import named as _labels
from arm_records.session import SessionSummary
from arm_records.stamps import frame_times_ns as _frame_times_ns
from arm_records.typestore import time_msg as _stamp
from arm_records.typestore import typestore

from .errors import MocapError

SESSION_TOPIC = topics.MOCAP_SESSION
MARKERS_TOPIC = topics.MOCAP_MARKERS
PLANAR_TOPIC = topics.MOCAP_PLANAR
ANGLES_TOPIC = topics.MOCAP_ANGLES
EMG_RAW_TOPIC = topics.MOCAP_EMG_RAW
EMG_ENV_TOPIC = topics.MOCAP_EMG_ENVELOPE
STAMP_OFFSET = 1.0           # s: the stamp of a trial's first frame
SESSION_LEAD_NS = 1_000_000  # /mocap/session precedes the first frame by 1 ms


def _layout(dims):
    return layout_msg(typestore().types, [s for _, s in dims], [lab for lab, _ in dims])


def frame_times_ns(n_frames, rate, stamp_offset=STAMP_OFFSET):
    """The trial's frame stamps (arm_records.stamps.frame_times_ns from ``stamp_offset``)."""
    return _frame_times_ns(n_frames, rate, stamp_offset)


def clean_partials(out_dir):
    """Remove ``.partial-*`` leftovers of interrupted conversions in ``out_dir``."""
    out = Path(out_dir)
    if out.is_dir():
        for p in out.glob(".partial-*"):
            shutil.rmtree(p, ignore_errors=True)


def write_trial_bag(out_dir, trial, session, stamp_offset=STAMP_OFFSET, _fail_after=None):
    """Write one trial (:class:`arm_mocap.session.TrialResult`) as ``OUT/<trial.name>``, with
    ``session`` (arm_records.session.SessionSummary, or its YAML text) on /mocap/session.

    Returns the bag's path. ``_fail_after`` (tests): raise after that many messages.
    """
    ts = typestore()
    T = ts.types
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    final = out / trial.name
    count = [0]

    with BagWriter(final, existing="replace") as writer:     # a re-conversion replaces
        def write(topic, typename, t, msg):
            writer.write(topic, typename, int(t), msg)
            count[0] += 1
            if _fail_after is not None and count[0] >= _fail_after:
                raise RuntimeError(f"simulated failure after {count[0]} messages")

        writer.set_custom_data("arm_mocap.trial", trial.name)
        writer.set_custom_data("arm_mocap.kind", trial.kind)
        writer.set_custom_data("arm_mocap.task", str(trial.task) if trial.task else "")
        writer.set_custom_data("arm_mocap.source", str(trial.source))
        writer.set_custom_data("arm_mocap.stamp_offset", repr(float(stamp_offset)))
        S, F64, JS = topics.STRING, topics.FLOAT64_ARRAY, topics.JOINT_STATE
        kin = trial.kin
        has_emg = trial.emg_raw is not None
        has_env = has_emg and trial.emg_envelope is not None and trial.emg_envelope.size
        # the connections in the order the layout documents, whatever the messages' order
        has_markers = trial.markers.shape[1] > 0      # an ODAU file alone has none
        for topic, typename, present in ((SESSION_TOPIC, S, True),
                                         (MARKERS_TOPIC, F64, has_markers),
                                         (PLANAR_TOPIC, JS, kin is not None),
                                         (ANGLES_TOPIC, JS, kin is not None),
                                         (EMG_RAW_TOPIC, F64, has_emg),
                                         (EMG_ENV_TOPIC, F64, has_env)):
            if present:
                writer.connection(topic, typename)

        times = frame_times_ns(trial.n_frames, trial.rate, stamp_offset)
        text = session.to_yaml() if isinstance(session, SessionSummary) else str(session)
        write(SESSION_TOPIC, S, times[0] - SESSION_LEAD_NS, T[S](data=text))
        N = trial.markers.shape[1]
        mk_layout = _layout([(_labels("marker", trial.labels), N), ("xyz", 3)])
        mk = np.ascontiguousarray(trial.markers * 1e-3)
        empty = np.zeros(0)
        if kin is not None:
            q, qd, ang = kin.planar, kin.planar_velocity, kin.angles
            pnames, anames = ["q1", "q2"], list(kin.angle_names)
        if has_emg:
            per = trial.per_frame
            C = trial.emg_raw.shape[1]
            raw_layout = _layout([("sample", per), (_labels("channel", trial.emg_labels), C)])
            raw = trial.emg_raw.reshape(trial.n_frames, per * C)
            if has_env:
                Ce = trial.emg_envelope.shape[1]
                env_layout = _layout([("sample", per),
                                      (_labels("channel", trial.envelope_labels), Ce)])
                env = trial.emg_envelope.reshape(trial.n_frames, per * Ce)
        Header = T["std_msgs/msg/Header"]
        for k, t in enumerate(times):
            if has_markers:
                write(MARKERS_TOPIC, F64, t, T[F64](layout=mk_layout, data=mk[k].ravel()))
            if kin is not None:
                h = Header(stamp=_stamp(t), frame_id="best_plane")
                write(PLANAR_TOPIC, JS, t, T[JS](header=h, name=pnames, position=q[k].copy(),
                                                 velocity=qd[k].copy(), effort=empty))
                h = Header(stamp=_stamp(t), frame_id=f"{trial.name}:relative_rotations")
                write(ANGLES_TOPIC, JS, t, T[JS](header=h, name=anames,
                                                 position=ang[k].copy(), velocity=empty,
                                                 effort=empty))
            if has_emg:
                write(EMG_RAW_TOPIC, F64, t, T[F64](layout=raw_layout, data=raw[k].copy()))
                if has_env:
                    write(EMG_ENV_TOPIC, F64, t,
                          T[F64](layout=env_layout, data=env[k].copy()))
    return final


# ----------------------------------------------------------------------------- reading
def path_state(p, error=MocapError):
    """arm_records.bagio.path_state with this package's error."""
    return bagio.path_state(p, error)


def open_bag_messages(path):
    """All messages of a bag, by log time: list of (topic, msgtype, t_ns, cdr bytes).

    Raises :class:`MocapError` naming the bag for a missing, incomplete or corrupt bag.
    """
    return bagio.read_bag(path, MocapError).messages


def bag_info(path):
    """Summary of a bag as plain data (``arm-mocap info BAG --json``), from one read
    (arm_records.bagio.read_bag: messages, CRC integrity, rosbag2 metadata)."""
    p = Path(path)
    bag = bagio.read_bag(p, MocapError)
    msgs, checked, meta = bag.messages, bag.integrity, bag.metadata
    per_topic = {}
    for topic, typ, t, _ in msgs:
        d = per_topic.setdefault(topic, {"type": typ, "count": 0, "first": t, "last": t})
        d["count"] += 1
        d["last"] = t
    info = {
        "path": str(p.resolve()),
        "storage": meta.get("storage_identifier"),
        "version": meta.get("version"),
        "messages": len(msgs),
        "start": msgs[0][2] * 1e-9 if msgs else None,
        "end": msgs[-1][2] * 1e-9 if msgs else None,
        "duration": (msgs[-1][2] - msgs[0][2]) * 1e-9 if msgs else 0.0,
        "topics": {k: {"type": v["type"], "count": v["count"], "first": v["first"] * 1e-9,
                       "last": v["last"] * 1e-9} for k, v in sorted(per_topic.items())},
        "custom_data": dict(meta.get("custom_data") or {}),
        "integrity": checked,
    }
    sess = next((m for m in msgs if m[0] == SESSION_TOPIC), None)
    if sess is not None:
        ts = typestore()
        text = ts.deserialize_cdr(sess[3], topics.STRING).data
        try:
            summary = SessionSummary.from_yaml(text, source=SESSION_TOPIC)
        except RecordError as exc:     # not a session summary: say so, keep going
            info["warnings"] = [f"{SESSION_TOPIC} holds no valid session summary ({exc})"]
            summary = None
        if summary is not None:
            trial = summary.trial(bag_name=p.name,
                                  trial_name=info["custom_data"].get("arm_mocap.trial"))
            info["trial"] = trial.to_dict() if trial is not None else None
            d = summary.to_dict()
            info["session"] = {k: d[k] for k in (
                "source", "marker_rate", "emg_rate", "emg_channels", "angle_sequences",
                "joint_angle_names", "segment_lengths", "joint_centres", "stamp_offset")
                if k in d}
    # layouts of the array topics
    layouts = {}
    ts = typestore()
    for topic, typ, _, raw in msgs:
        if typ == topics.FLOAT64_ARRAY and topic not in layouts:
            m = ts.deserialize_cdr(raw, typ)
            layouts[topic] = [{"label": d.label, "size": int(d.size), "stride": int(d.stride)}
                              for d in m.layout.dim]
        if typ == topics.JOINT_STATE and topic not in layouts:
            m = ts.deserialize_cdr(raw, typ)
            layouts[topic] = {"names": list(m.name)}
    info["layouts"] = layouts
    return info


def find_bags(path, error=MocapError):
    """arm_records.bagio.find_bags with this package's error."""
    return bagio.find_bags(path, error)
