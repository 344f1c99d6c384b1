"""Bag readers for predicted and observed motion, and the writer of the comparison bag.

Read (rosbag2 MCAP directories, with ``rosbags``; no ROS needed):

* a *predicted* bag (``arm_optimizer.recording.write_result_bag``): ``/optimizer/trajectory``
  sensor_msgs/JointState per sample (q1, q2 in rad; header stamps = start + t),
  ``/optimizer/controls`` Float64MultiArray per sample (1 x m, ``dim[1].label =
  "control:u1,..."``), ``/optimizer/feedback`` Float64MultiArray per generation (1 x 8,
  ``"field:generation,best_cost,..."``), ``/optimizer/result`` String (YAML summary);
* an *observed* trial bag (arm_mocap, one bag per trial): ``/mocap/planar_angles``
  JointState (q1, q2 in the model's convention, section 5.8.1), ``/mocap/emg/envelope``
  Float64MultiArray per marker frame (``("sample", 30) x ("channel:a,b,...", C)``, section
  5.4.3), ``/mocap/session`` String (YAML session summary: this trial's task and movement
  start/end, section 5.6.2).

Only the kinematic topic of each kind is required; the others are used when present (EMG,
controls and feedback are compared or drawn only if there). Errors name the bag and the
missing topic, and list the topics the bag has.

Written: the comparison bag (:func:`write_comparison_bag`) with both arms as
visualization_msgs/MarkerArray and /tf, for Foxglove Studio (see README).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from arm_mocap.trials import fill_gaps as mocap_fill_gaps, movement_from_speed

from arm_records import bagio, motion
from arm_records import topics as T_
from arm_records.bagio import BagWriter, RecordError
from arm_records.layout import names_of
from arm_records.prediction import PredictionSummary
from arm_records.session import SessionSummary
from arm_records.stamps import seconds_to_ns, stamp_seconds
from arm_records.typestore import time_msg, typestore  # noqa: F401 (typestore: the bags')

from .errors import CompareError
from .tasks import task_name

JS = T_.JOINT_STATE
F64 = T_.FLOAT64_ARRAY
STR = T_.STRING


# ----------------------------------------------------------------------------- data
# the records (arm_records.motion): what the readers below and the live node return
PredictedMotion = motion.PredictedMotion
ObservedTrial = motion.ObservedTrial


# ----------------------------------------------------------------------------- reading
def _read_bag(path, kind):
    """The bag at ``path`` (arm_records.bagio.read_bag, CRCs checked) with its messages by
    topic, deserialised; CompareError names the bag."""
    bag = bagio.read_bag(path, CompareError, what=f"{kind} bag")
    return bag, bag.by_topic()


def _topics_text(topics):
    return ", ".join(f"{k} ({v[0]})" for k, v in sorted(topics.items())) or "no topics"


def _require(topics, topic, msgtype, path, kind, hint=""):
    if topic not in topics or not topics[topic][1]:
        what = "no messages on" if topic in topics else "no topic"
        raise CompareError(f"{kind} bag has {what} {topic} ({msgtype}) {hint}; it has: "
                           f"{_topics_text(topics)}", source=path)
    typ = topics[topic][0]
    if typ != msgtype:
        raise CompareError(f"{topic} in the {kind} bag is {typ}, expected {msgtype}",
                           source=path)
    return topics[topic][1]


def _stamp_s(msg):
    return stamp_seconds(msg.header.stamp)


def joint_series(msgs, path, topic):
    """(t s, q (N, n), qd (N, n) or None, names) from JointState messages; header stamps,
    or the log time when the stamps are all zero."""
    names = list(msgs[0][1].name)
    n = len(names)
    if n == 0:
        raise CompareError(f"{topic}: the JointState messages name no joints", source=path)
    t, q, qd = [], [], []
    for ns, m in msgs:
        if list(m.name) != names:
            raise CompareError(f"{topic}: joint names change within the bag ({names} then "
                               f"{list(m.name)})", source=path)
        pos = np.asarray(m.position, dtype=float)
        if pos.size != n:
            raise CompareError(f"{topic}: {pos.size} positions for {n} joint names",
                               source=path)
        t.append((_stamp_s(m), ns * 1e-9))
        q.append(pos)
        vel = np.asarray(m.velocity, dtype=float)
        qd.append(vel if vel.size == n else np.full(n, np.nan))
    t = np.asarray(t)
    stamps = t[:, 0] if np.any(t[:, 0] != 0.0) else t[:, 1]
    order = np.argsort(stamps, kind="stable")
    stamps, q, qd = stamps[order], np.asarray(q)[order], np.asarray(qd)[order]
    keep = np.concatenate([[True], np.diff(stamps) > 0])    # drop duplicate stamps
    qd = qd[keep]
    return stamps[keep], q[keep], (None if np.all(np.isnan(qd)) else qd), names


def _labels(dim):
    return names_of(dim.label)


def read_predicted(path, trajectory_topic=T_.OPTIMIZER_TRAJECTORY,
                   controls_topic=T_.OPTIMIZER_CONTROLS, feedback_topic=T_.OPTIMIZER_FEEDBACK,
                   result_topic=T_.OPTIMIZER_RESULT):
    """Read an optimizer result bag into a :class:`PredictedMotion`."""
    return predicted_from_topics(path, _read_bag(path, "predicted")[1], trajectory_topic,
                                 controls_topic, feedback_topic, result_topic)


def predicted_from_topics(path, topics, trajectory_topic=T_.OPTIMIZER_TRAJECTORY,
                          controls_topic=T_.OPTIMIZER_CONTROLS,
                          feedback_topic=T_.OPTIMIZER_FEEDBACK,
                          result_topic=T_.OPTIMIZER_RESULT, kind="predicted"):
    """:class:`PredictedMotion` from ``{topic: (msgtype, [(log_ns, msg), ...])}`` (a bag's
    or, in the node, what was received; rosbags and rclpy messages alike)."""
    hint = ""
    if trajectory_topic not in topics and T_.MOCAP_PLANAR in topics:
        hint = "(this looks like an observed arm_mocap trial bag, not an optimizer result)"
    msgs = _require(topics, trajectory_topic, JS, path, kind, hint)
    t, q, qd, names = joint_series(msgs, path, trajectory_topic)
    if len(t) < 2:
        raise CompareError(f"{trajectory_topic} has {len(t)} sample(s); a motion needs 2 or "
                           "more", source=path)
    warnings = []
    summary = None
    if result_topic in topics and topics[result_topic][1]:
        try:
            summary = PredictionSummary.from_yaml(topics[result_topic][1][-1][1].data,
                                                  source=result_topic)
        except RecordError as exc:
            warnings.append(f"{exc}; the summary is ignored")
    else:
        warnings.append(f"no {result_topic}: problem (so task) and final time from the "
                        "trajectory alone")
    controls, cnames = None, []
    if controls_topic in topics and topics[controls_topic][1]:
        rows = []
        for _, m in topics[controls_topic][1]:
            rows.append(np.asarray(m.data, dtype=float))
            if not cnames and len(m.layout.dim) >= 2:
                cnames = _labels(m.layout.dim[1])
        sizes = {r.size for r in rows}
        if len(sizes) != 1:
            warnings.append(f"{controls_topic}: control vectors of different lengths; ignored")
        elif len(rows) != len(t):
            warnings.append(f"{controls_topic}: {len(rows)} control samples for {len(t)} "
                            "trajectory samples; ignored")
        else:
            controls = np.vstack(rows)
            if len(cnames) != controls.shape[1]:
                cnames = (summary.controls if summary is not None else None) or \
                    [f"u{i + 1}" for i in range(controls.shape[1])]
                cnames = [str(c) for c in cnames][:controls.shape[1]]
    else:
        warnings.append(f"no {controls_topic}: controls are not compared with EMG")
    feedback = None
    if feedback_topic in topics and topics[feedback_topic][1]:
        fields, rows = [], []
        for _, m in topics[feedback_topic][1]:
            if not fields and len(m.layout.dim) >= 2:
                fields = _labels(m.layout.dim[1])
            rows.append(np.asarray(m.data, dtype=float))
        if fields and all(r.size == len(fields) for r in rows):
            arr = np.vstack(rows)
            feedback = {f: arr[:, i] for i, f in enumerate(fields)}
        else:
            warnings.append(f"{feedback_topic}: unlabelled or ragged rows; ignored")
    if summary is not None and summary.coordinates and list(summary.coordinates) != names:
        warnings.append(f"summary coordinates {summary.coordinates} differ from the "
                        f"trajectory's joint names {names}")
    identification = None
    if T_.IDENTIFY_RESULT in topics and topics[T_.IDENTIFY_RESULT][1]:
        from arm_records.identification import IdentificationSummary

        try:
            identification = IdentificationSummary.from_yaml(
                topics[T_.IDENTIFY_RESULT][1][-1][1].data, source=T_.IDENTIFY_RESULT).to_dict()
        except RecordError as exc:
            warnings.append(f"{exc}; the identification is ignored")
    t = t - t[0]
    try:
        return PredictedMotion(source=str(path), t=t, q=q, qd=qd, joint_names=names,
                               identification=identification,
                               controls=controls, control_names=cnames, feedback=feedback,
                               summary=summary,
                               problem=summary.problem if summary is not None else None,
                               task=summary.task if summary is not None else None,  # stated
                               warnings=warnings)
    except RecordError as exc:
        raise CompareError(f"{trajectory_topic}: {exc}", source=path) from None


def detect_movement(t, q, fraction=0.05):
    """Movement start/end (in the time base of ``t``) from the joint angular speed |q'|, by
    the rule of section 5.6.2 (arm_mocap.trials.movement_from_speed: ``fraction`` of the
    peak, runs of more than five frames; a movement still going at the end of the recording
    ends at its last frame); None when nothing moves."""
    if len(t) < 3:
        return None
    speed = np.linalg.norm(np.gradient(q, t, axis=0), axis=1)
    rate = 1.0 / float(np.median(np.diff(t)))
    mv = movement_from_speed(speed, rate, fraction=fraction)
    if mv is None or mv.end <= mv.start:
        return None
    return float(t[mv.start]), float(t[mv.end])


def fill_gaps(t, q, source, topic):
    """Interpolate NaN angles (a hidden marker, section 5.6.1; arm_mocap.trials.fill_gaps);
    a joint undefined in more than half the frames is an error."""
    q = np.asarray(q, dtype=float)
    for j in range(q.shape[1]):
        good = np.isfinite(q[:, j])
        if good.sum() < max(2, 0.5 * len(good)):
            raise CompareError(f"{topic}: joint {j + 1} is undefined (NaN) in "
                               f"{100 * (1 - good.mean()):.0f}% of the frames", source=source)
    return mocap_fill_gaps(q, t)


def envelope_series(msgs, path, topic, emg_rate=None):
    """(times (K,), envelope (K, C), channel names) from per-frame Float64MultiArray
    messages of ``samples x channels``; sample j of a frame at log time t_k is at
    t_k + j / emg_rate (the frame rate times the samples per frame when not given)."""
    first = msgs[0][1]
    dims = first.layout.dim
    if len(dims) < 2:
        raise CompareError(f"{topic}: layout has {len(dims)} dimension(s), expected "
                           "samples x channels", source=path)
    per, C = int(dims[0].size), int(dims[1].size)
    channels = _labels(dims[1])
    if len(channels) != C:
        channels = [f"channel{i + 1}" for i in range(C)]
    log_t = np.array([ns * 1e-9 for ns, _ in msgs])
    if emg_rate is None or not emg_rate:
        dt = np.median(np.diff(log_t)) if len(log_t) > 1 else 1.0 / 80.0
        emg_rate = per / dt
    blocks = []
    for _, m in msgs:
        d = np.asarray(m.data, dtype=float)
        if d.size != per * C:
            raise CompareError(f"{topic}: a message has {d.size} values for {per} x {C}",
                               source=path)
        blocks.append(d.reshape(per, C))
    env = np.concatenate(blocks, axis=0)
    times = (log_t[:, None] + np.arange(per)[None, :] / float(emg_rate)).ravel()
    return times, env, channels


def read_observed(path, angles_topic=T_.MOCAP_PLANAR, envelope_topic=T_.MOCAP_EMG_ENVELOPE,
                  session_topic=T_.MOCAP_SESSION):
    """Read an arm_mocap trial bag into an :class:`ObservedTrial` (movement start/end from
    the session summary; detected from the angles, with a warning, when it has none)."""
    p = Path(path)
    bag, by_topic = _read_bag(p, "observed")
    return observed_from_topics(p, by_topic, bag.custom_data, p.name, angles_topic,
                                envelope_topic, session_topic)


def observed_from_topics(p, topics, custom=None, bag_name=None, angles_topic=T_.MOCAP_PLANAR,
                         envelope_topic=T_.MOCAP_EMG_ENVELOPE, session_topic=T_.MOCAP_SESSION,
                         kind="observed"):
    """:class:`ObservedTrial` from ``{topic: (msgtype, [(log_ns, msg), ...])}``;
    ``custom``/``bag_name`` identify the trial in the session summary."""
    hint = ""
    if angles_topic not in topics and T_.OPTIMIZER_TRAJECTORY in topics:
        hint = "(this looks like an optimizer result bag, not an observed trial)"
    elif angles_topic not in topics and T_.MOCAP_MARKERS in topics:
        hint = "(a standalone recording without reconstruction has no planar angles)"
    msgs = _require(topics, angles_topic, JS, p, kind, hint)
    session_msgs = _require(topics, session_topic, STR, p, kind,
                            "(needed for the trial's task and movement start/end)")
    t, q, _, names = joint_series(msgs, p, angles_topic)
    q = fill_gaps(t, q, p, angles_topic)
    warnings = []
    try:
        summary = SessionSummary.from_yaml(session_msgs[-1][1].data, source=session_topic)
    except RecordError as exc:
        raise CompareError(str(exc), source=p) from None
    custom = custom or {}
    entry = summary.trial(bag_name=bag_name, trial_name=custom.get("arm_mocap.trial"),
                          frames=len(t))
    if entry is None:
        raise CompareError(f"{session_topic}: the session summary has no entry for this "
                           f"trial (looked for '{custom.get('arm_mocap.trial') or bag_name}' "
                           f"or a trial of {len(t)} frames in its trials)", source=p)
    if entry.kind in ("calibration", "functional"):
        raise CompareError(f"{entry.name} is a {entry.kind} trial (for the joint-centre fit: "
                           "no task, no movement); compare a prediction with the trials of "
                           "its task", source=p)
    task = entry.task
    mv = entry.movement.interval() if entry.movement is not None else None
    source = "session"
    if mv is None:
        mv = detect_movement(t, q)
        source = "detected"
        if mv is None:
            raise CompareError(f"{session_topic} gives no movement start/end for this trial "
                               f"and no movement is detectable in {angles_topic}", source=p)
        warnings.append(f"{Path(str(p)).name}: movement start/end not in the session summary; detected "
                        f"from the angular speed ({mv[0]:.3f}-{mv[1]:.3f} s)")
    start, end = mv
    if start < t[0] - 1e-6 or end > t[-1] + 1e-6:
        raise CompareError(f"movement {start:.3f}-{end:.3f} s lies outside the recorded "
                           f"{angles_topic} ({t[0]:.3f}-{t[-1]:.3f} s)", source=p)
    emg_t = emg = None
    channels = []
    if envelope_topic in topics and topics[envelope_topic][1]:
        emg_t, emg, channels = envelope_series(topics[envelope_topic][1], p, envelope_topic,
                                               summary.emg_rate)
        labels = summary.emg_channels
        if channels[0].startswith("channel") and labels and len(labels) == len(channels):
            channels = list(labels)
    else:
        warnings.append(f"{Path(str(p)).name}: no {envelope_topic}; no EMG from this trial")
    lengths = summary.segment_lengths or {}
    seg = ({"humerus": float(lengths["humerus"]), "forearm": float(lengths["forearm"])}
           if "humerus" in lengths and "forearm" in lengths else None)
    try:
        return ObservedTrial(source=str(p), name=entry.name, t=t, q=q, joint_names=names,
                             start=start, end=end, task=task,
                             task_name=entry.task_name or task_name(task), emg_t=emg_t,
                             emg=emg, emg_channels=channels, segment_lengths=seg,
                             movement_source=source, warnings=warnings)
    except RecordError as exc:
        raise CompareError(str(exc), source=p) from None


def path_state(p):
    """arm_records.bagio.path_state with this package's error."""
    return bagio.path_state(p, CompareError)


def find_bags(path):
    """A bag directory, or the bag directories directly inside a folder (sorted)."""
    p = Path(path)
    state = path_state(p)
    if state == "bag":
        return [p]
    if state == "dir":
        found = bagio.find_bags(p, CompareError)
        if found:
            return found
        raise CompareError("folder holds no bags (no */metadata.yaml)", source=p)
    return [p]  # read_observed reports it


# ----------------------------------------------------------------------------- writing
def _quat_z(angle):
    return (0.0, 0.0, math.sin(angle / 2.0), math.cos(angle / 2.0))


def planar_points(q, l1, l2):
    """Shoulder, elbow and wrist (3, 2) in the plane (x anterior, y up) for q = (q1, q2):
    q1 the humerus angle from +x, q2 the elbow flexion (bio_arm's convention)."""
    q1, q2 = float(q[0]), float(q[1])
    elbow = np.array([l1 * math.cos(q1), l1 * math.sin(q1)])
    wrist = elbow + np.array([l2 * math.cos(q1 + q2), l2 * math.sin(q1 + q2)])
    return np.vstack([[0.0, 0.0], elbow, wrist])


def _BagWriter(path):
    """The comparison's bags: arm_records' writer, replacing an earlier comparison's."""
    return BagWriter(path, existing="replace")


ARM_COLOURS = {"predicted": (0.85, 0.2, 0.15, 1.0), "observed": (0.15, 0.35, 0.85, 1.0)}
FRAME_WORLD = "world"
FRAME_PLANE = "motion_plane"


def _arm_markers(ts, stamp, who, pts, path_pts, colour):
    T = ts.types
    Marker, Point = T["visualization_msgs/msg/Marker"], T["geometry_msgs/msg/Point"]
    Header, Color = T["std_msgs/msg/Header"], T["std_msgs/msg/ColorRGBA"]
    Pose, Vec, Quat = (T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Vector3"],
                       T["geometry_msgs/msg/Quaternion"])
    Dur = T["builtin_interfaces/msg/Duration"]

    def mk(mid, mtype, scale, points, c, text=""):
        return Marker(
            header=Header(stamp=stamp, frame_id=FRAME_PLANE), ns=who, id=mid, type=mtype,
            action=0, pose=Pose(position=Point(x=0.0, y=0.0, z=0.0),
                                orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)),
            scale=Vec(x=scale, y=scale, z=scale), color=Color(r=c[0], g=c[1], b=c[2], a=c[3]),
            lifetime=Dur(sec=0, nanosec=0), frame_locked=False,
            points=[Point(x=float(p[0]), y=float(p[1]), z=0.0) for p in points], colors=[],
            texture_resource="", texture=T["sensor_msgs/msg/CompressedImage"](
                header=Header(stamp=stamp, frame_id=""), format="", data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text=text, mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)

    faded = (colour[0], colour[1], colour[2], 0.5)
    markers = [mk(0, Marker.LINE_STRIP, 0.02, pts, colour),
               mk(1, Marker.SPHERE_LIST, 0.04, pts, colour),
               mk(2, Marker.LINE_STRIP, 0.006, path_pts if len(path_pts) > 1 else
                  [path_pts[0], path_pts[0]], faded)]
    lab = mk(3, Marker.TEXT_VIEW_FACING, 0.05, [], colour, text=who)
    lab.pose.position.x, lab.pose.position.y = float(pts[2][0]), float(pts[2][1]) + 0.06
    markers.append(lab)
    return T[T_.MARKER_ARRAY](markers=markers)


def _tf(ts, stamp, parent, child, x, y, angle):
    T = ts.types
    qx, qy, qz, qw = _quat_z(angle)
    return T["geometry_msgs/msg/TransformStamped"](
        header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)))


def write_comparison_bag(path, tau, arms, duration, joint_names, result_msg=None,
                         report_text=None, rate=60.0, t0=1.0):
    """Write both motions for Foxglove Studio.

    ``arms``: {"predicted": (q (P, 2) on ``tau``, (l1, l2)), "observed": (q_mean, (l1, l2),
    q_sd)}. The animation runs in normalised time scaled to ``duration`` (the observed mean
    performance time, section 5.6.2) from ``t0`` s. Topics: ``/tf_static`` (world ->
    motion_plane: the plane x anterior, y up, shown upright), ``/tf`` (per arm
    ``<arm>/humerus``, ``<arm>/forearm``, ``<arm>/hand``), ``/compare/<arm>/arm``
    (MarkerArray: links, joints, hand path, label), ``/compare/<arm>/joint_states``,
    ``/compare/observed/joint_states_sd``, ``/compare/result`` (MotionComparison) and
    ``/compare/report`` (String, the Markdown report).
    """
    ts = typestore()
    T = ts.types
    Header = T["std_msgs/msg/Header"]
    duration = float(duration) if duration and duration > 0 else 1.0
    n = max(2, int(round(duration * rate)) + 1)
    grid = np.linspace(0.0, 1.0, n)
    series = {}
    for who, spec in arms.items():
        q = np.asarray(spec[0], dtype=float)
        qi = np.column_stack([np.interp(grid, tau, q[:, j]) for j in range(q.shape[1])])
        sd = None
        if len(spec) > 2 and spec[2] is not None:
            sdv = np.asarray(spec[2], dtype=float)
            sd = np.column_stack([np.interp(grid, tau, sdv[:, j]) for j in range(sdv.shape[1])])
        series[who] = (qi, spec[1], sd)
    with _BagWriter(path) as bw:
        ns0 = seconds_to_ns(t0)
        st0 = time_msg(ns0)
        # the plane (x anterior, y up) upright in a z-up viewer: +90 deg about world x
        s = math.sin(math.pi / 4)
        tf_static = T["geometry_msgs/msg/TransformStamped"](
            header=Header(stamp=st0, frame_id=FRAME_WORLD), child_frame_id=FRAME_PLANE,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=1.5),
                rotation=T["geometry_msgs/msg/Quaternion"](x=s, y=0.0, z=0.0, w=s)))
        bw.write(T_.TF_STATIC, T_.TF_MESSAGE, ns0,
                 T[T_.TF_MESSAGE](transforms=[tf_static]))
        paths = {who: [] for who in series}
        for k in range(n):
            t = ns0 + seconds_to_ns(grid[k] * duration)      # integer ns
            stamp = time_msg(t)
            tfs = []
            for who, (qi, (l1, l2), sd) in series.items():
                q = qi[k]
                pts = planar_points(q, l1, l2)
                paths[who].append(pts[2])
                tfs += [_tf(ts, stamp, FRAME_PLANE, f"{who}/humerus", 0.0, 0.0, q[0]),
                        _tf(ts, stamp, f"{who}/humerus", f"{who}/forearm", l1, 0.0, q[1]),
                        _tf(ts, stamp, f"{who}/forearm", f"{who}/hand", l2, 0.0, 0.0)]
                bw.write(T_.compare_arm(who), T_.MARKER_ARRAY, t,
                         _arm_markers(ts, stamp, who, pts, paths[who],
                                      ARM_COLOURS.get(who, (0.2, 0.2, 0.2, 1.0))))
                hdr = Header(stamp=stamp, frame_id=FRAME_PLANE)
                bw.write(T_.compare_joint_states(who), JS, t, T[JS](
                    header=hdr, name=list(joint_names), position=q.copy(),
                    velocity=np.zeros(0), effort=np.zeros(0)))
                if sd is not None:
                    bw.write(T_.compare_joint_states(who, sd=True), JS, t, T[JS](
                        header=hdr, name=list(joint_names), position=sd[k].copy(),
                        velocity=np.zeros(0), effort=np.zeros(0)))
            bw.write(T_.TF, T_.TF_MESSAGE, t, T[T_.TF_MESSAGE](
                transforms=tfs))
        t_end = ns0 + seconds_to_ns(duration)
        if result_msg is not None:
            bw.write(T_.COMPARE_RESULT, T_.MOTION_COMPARISON, t_end, result_msg)
        if report_text is not None:
            bw.write(T_.COMPARE_REPORT, STR, t_end, T[STR](data=report_text))
    return Path(path)


def write_raw_bag(path, messages):
    """Record received messages as they came: ``messages`` = [(topic, msgtype, t_ns,
    cdr bytes or a rosbags message object)]."""
    with _BagWriter(path) as bw:
        for topic, typ, t_ns, payload in sorted(messages, key=lambda m: m[2]):
            if isinstance(payload, (bytes, bytearray, memoryview)):
                bw.write_raw(topic, typ, t_ns, payload)
            else:
                bw.write(topic, typ, t_ns, payload)
    return Path(path)
