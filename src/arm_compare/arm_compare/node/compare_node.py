"""Comparison node: predicted against observed motion (thesis section 5.8), as a ROS 2 node.

    ros2 run arm_compare compare_node [--ros-args -p output_dir:=compare_results]

Services:
  ~/compare         arm_interfaces/srv/CompareMotion  compare bags named in the request (a
                    predicted bag, observed trial bags or folders of them); the response
                    carries the comparison, or success=false and which bag is at fault.
  ~/compare_topics  std_srvs/srv/Trigger  compare what was received on the topics (a replay
                    of a predicted bag and of trial bags by mocap_player, for example).
  ~/reset_topics    std_srvs/srv/Trigger  forget what was received.
  ~/topics_status   std_srvs/srv/Trigger  what was received (counts per topic and trial).
Topics:
  ~/result          arm_interfaces/msg/MotionComparison, each comparison.
  subscribed (parameters name them): predicted_topic (sensor_msgs/JointState, default
  /optimizer/trajectory), controls_topic, feedback_topic, result_topic (the optimizer's
  controls, per-generation feedback and YAML summary), observed_topic (JointState, default
  /mocap/planar_angles), emg_topic (/mocap/emg/envelope), session_topic (/mocap/session),
  done_topic (/mocap_player/done: names the bag a replay pass came from).
  Observed trials are told apart by header stamps going back (the next replay) or jumping
  ahead by more than 0.5 s (the next trial on the session's clock; arm_compare.segmentation);
  a trial is named by the player's done message, else matched in the session summary by
  its frame count.
Recording: every comparison writes report, figures, metrics.json and comparison_bag/ (both
arms as MarkerArray and /tf, the result) to a new folder under output_dir; topic mode also
records the received messages and the result to <folder>/inputs_bag/.
Parameters: output_dir, the topics above, mapping (string "u1=deltoid_anterior,..."),
grid_points, onset_fraction, task (0: from the prediction), figures.
A bad request gets success=false with the reason; the node keeps serving.

Concurrency: a MultiThreadedExecutor of 3 threads (main). The services share one reentrant
callback group, so ~/topics_status answers while a comparison runs; comparisons themselves
take turns on one lock. The subscriptions share one mutually exclusive group, so received
messages are kept in arrival order; their bookkeeping (arm_compare.segmentation, a plain
class) never blocks on a comparison.
"""
from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from collections import deque
from datetime import datetime
from pathlib import Path

import numpy as np
import rclpy
import rclpy.executors
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from arm_interfaces.msg import MotionComparison
from arm_interfaces.srv import CompareMotion

from arm_records import topics as names
from arm_records.stamps import stamp_ns
from arm_records.typestore import time_msg

from .. import bags as bagio
from ..compare import compare_bags, compare_motions
from ..errors import CompareError
from ..segmentation import TrialSegmenter

TYPES = {names.JOINT_STATE: JointState, names.FLOAT64_ARRAY: Float64MultiArray,
         names.STRING: String}


def to_msg(fields, stamp=None, frame_id="motion_plane"):
    """arm_interfaces/msg/MotionComparison from the core's message fields."""
    msg = MotionComparison()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    for k, v in fields.items():
        if isinstance(v, np.ndarray):
            v = [float(x) for x in v]
        elif isinstance(v, list):
            v = [x if isinstance(x, str) else float(x) for x in v]
        setattr(msg, k, v)
    return msg


class _Received:
    """What topic mode has collected: raw messages with their receive times (the inputs
    bag), the predicted topics, and the observed trials (segmentation.TrialSegmenter).

    Bounded, so that a player looping for hours does not exhaust memory: the newest
    ``MAX_MESSAGES`` raw messages (and per predicted topic), at most ``MAX_SEGMENTS``
    trials and ``MAX_MESSAGES`` frames (see TrialSegmenter). Found by bench/fuzz.py
    --target requests: 330 MB after 3 minutes of fast replays. ``~/reset_topics`` clears
    everything."""

    MAX_MESSAGES = 200_000
    MAX_SEGMENTS = 1000

    def __init__(self):
        self.lock = threading.Lock()
        self.clear()

    def clear(self):
        self.raw = deque(maxlen=self.MAX_MESSAGES)   # (topic, msgtype, t_ns, bytes): inputs bag
        self.pred = {}           # topic -> deque of (t_ns, bytes)
        self.trials = TrialSegmenter(self.MAX_MESSAGES, self.MAX_SEGMENTS)

    def predicted(self, topic):
        if topic not in self.pred:
            self.pred[topic] = deque(maxlen=self.MAX_MESSAGES)
        return self.pred[topic]


class CompareNode(Node):
    def __init__(self):
        super().__init__(names.COMPARE_NODE)
        d = self.declare_parameter
        d("output_dir", "compare_results")
        d("predicted_topic", names.OPTIMIZER_TRAJECTORY)
        d("controls_topic", names.OPTIMIZER_CONTROLS)
        d("feedback_topic", names.OPTIMIZER_FEEDBACK)
        d("result_topic", names.OPTIMIZER_RESULT)
        d("observed_topic", names.MOCAP_PLANAR)
        d("emg_topic", names.MOCAP_EMG_ENVELOPE)
        d("session_topic", names.MOCAP_SESSION)
        d("done_topic", names.PLAYER_DONE)
        d("mapping", "")
        d("grid_points", 101)
        d("onset_fraction", 0.25)
        d("task", 0)
        d("figures", True)
        self._work = threading.Lock()
        self._count = 0
        self._rx = _Received()
        own = lambda name: names.relative(name, names.COMPARE_NODE)  # noqa: E731
        self._pub = self.create_publisher(MotionComparison, own(names.COMPARE_NODE_RESULT), 10)
        srv_group = ReentrantCallbackGroup()
        self.create_service(CompareMotion, own(names.COMPARE_SERVICE), self._on_compare,
                            callback_group=srv_group)
        self.create_service(Trigger, own(names.COMPARE_TOPICS_SERVICE), self._on_compare_topics,
                            callback_group=srv_group)
        self.create_service(Trigger, own(names.COMPARE_RESET_SERVICE), self._on_reset,
                            callback_group=srv_group)
        self.create_service(Trigger, own(names.COMPARE_STATUS_SERVICE), self._on_status,
                            callback_group=srv_group)
        sub_group = MutuallyExclusiveCallbackGroup()
        stream = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        p = lambda n: self.get_parameter(n).value  # noqa: E731
        self._topics = {k: p(k) for k in ("predicted_topic", "controls_topic", "feedback_topic",
                                          "result_topic", "observed_topic", "emg_topic",
                                          "session_topic", "done_topic")}
        subs = [("predicted_topic", JointState, stream, self._on_pred),
                ("controls_topic", Float64MultiArray, stream, self._on_pred),
                ("feedback_topic", Float64MultiArray, stream, self._on_pred),
                ("result_topic", String, latched, self._on_pred),
                ("observed_topic", JointState, stream, self._on_angles),
                ("emg_topic", Float64MultiArray, stream, self._on_emg),
                ("session_topic", String, latched, self._on_session),
                ("done_topic", String, stream, self._on_done)]
        self._subs = []
        for key, cls, qos, cb in subs:
            topic = self._topics[key]
            if not topic:
                continue
            typ = next(k for k, v in TYPES.items() if v is cls)
            self._subs.append(self.create_subscription(
                cls, topic, (lambda raw, t=topic, ty=typ, f=cb: f(t, ty, raw)), qos,
                raw=True, callback_group=sub_group))
        self.get_logger().info(f"compare node ready (services ~/compare, ~/compare_topics; "
                               f"output_dir {p('output_dir')})")

    # ------------------------------------------------------------------ topic mode
    def _now_ns(self):
        return time.time_ns()

    def _keep(self, topic, typ, raw):
        t = self._now_ns()
        self._rx.raw.append((topic, typ, t, bytes(raw)))
        return t

    def _on_pred(self, topic, typ, raw):
        with self._rx.lock:
            t = self._keep(topic, typ, raw)
            self._rx.predicted(topic).append((t, bytes(raw)))

    def _on_angles(self, topic, typ, raw):
        with self._rx.lock:
            t = self._keep(topic, typ, raw)
            msg = deserialize_message(bytes(raw), JointState)
            self._rx.trials.frame(t, stamp_ns(msg.header.stamp), msg)

    def _on_emg(self, topic, typ, raw):
        with self._rx.lock:
            t = self._keep(topic, typ, raw)
            self._rx.trials.envelope(t, deserialize_message(bytes(raw), Float64MultiArray))

    def _on_session(self, topic, typ, raw):
        with self._rx.lock:
            t = self._keep(topic, typ, raw)
            self._rx.trials.session(t, deserialize_message(bytes(raw), String).data)

    def _on_done(self, topic, typ, raw):
        with self._rx.lock:
            t = self._keep(topic, typ, raw)
            self._rx.trials.done(t, deserialize_message(bytes(raw), String).data)

    def _on_status(self, request, response):
        with self._rx.lock:
            pred = {k: len(v) for k, v in self._rx.pred.items()}
            segs = self._rx.trials.status()
        traj = pred.get(self._topics["predicted_topic"], 0)
        response.success = traj > 0 and any(n for n, _, _, _ in segs)
        response.message = (f"predicted: {traj} trajectory samples, "
                            f"{pred.get(self._topics['controls_topic'], 0)} controls, "
                            f"{pred.get(self._topics['feedback_topic'], 0)} feedback, "
                            f"{pred.get(self._topics['result_topic'], 0)} result; observed: "
                            + ("; ".join(f"trial {i + 1} {n} frames {e} emg session "
                                         f"{'yes' if ss else 'no'} {lab or ''}".rstrip()
                                         for i, (n, e, ss, lab) in enumerate(segs))
                               or "nothing"))
        return response

    def _on_reset(self, request, response):
        with self._rx.lock:
            self._rx.clear()
        response.success, response.message = True, "topic buffers cleared"
        return response

    def _topic_inputs(self):
        """(PredictedMotion, [ObservedTrial], raw messages) from what was received."""
        with self._rx.lock:
            pred = {k: list(v) for k, v in self._rx.pred.items()}
            segments = [{"angles": [(t, m, stamp * 1e-9) for t, m, stamp in tr.frames],
                         "emg": tr.emg, "session": tr.session, "label": tr.label}
                        for tr in self._rx.trials.trials()]
            raw = list(self._rx.raw)
        tp = self._topics
        types = {tp["predicted_topic"]: names.JOINT_STATE,
                 tp["controls_topic"]: names.FLOAT64_ARRAY,
                 tp["feedback_topic"]: names.FLOAT64_ARRAY,
                 tp["result_topic"]: names.STRING}
        topics = {}
        traj = pred.get(tp["predicted_topic"], [])
        # the last pass only: stamps going back start a new pass
        if traj:
            msgs = [(t, deserialize_message(b, JointState)) for t, b in traj]
            st = [stamp_ns(m.header.stamp) for _, m in msgs]
            cut = 0
            for i in range(1, len(st)):
                if st[i] <= st[i - 1]:
                    cut = i
            t_cut = msgs[cut][0]
            topics[tp["predicted_topic"]] = (types[tp["predicted_topic"]], msgs[cut:])
        else:
            t_cut = 0
        for key in ("controls_topic", "result_topic", "feedback_topic"):
            lst = pred.get(tp[key], [])
            if key == "controls_topic":
                lst = [x for x in lst if x[0] >= t_cut - 50_000_000]
            if lst:
                cls = TYPES[types[tp[key]]]
                topics[tp[key]] = (types[tp[key]], [(t, deserialize_message(b, cls))
                                                    for t, b in lst])
        predicted = bagio.predicted_from_topics(f"topic {tp['predicted_topic']}", topics,
                                                tp["predicted_topic"], tp["controls_topic"],
                                                tp["feedback_topic"], tp["result_topic"],
                                                kind="received (topic mode)")
        if not segments:
            raise CompareError(f"nothing received on {tp['observed_topic']} (JointState): "
                               "replay the observed trials first")
        trials = []
        for i, seg in enumerate(segments):
            ang = [(t, m) for t, m, _ in seg["angles"]]
            o = {tp["observed_topic"]: (names.JOINT_STATE, ang)}
            if seg["session"] is not None:
                o[tp["session_topic"]] = (names.STRING,
                                          [(ang[0][0], String(data=seg["session"]))])
            if seg["emg"]:
                if len(seg["emg"]) == len(seg["angles"]):
                    # one envelope message per marker frame: frame k's stamp (exact, as
                    # the bag's log time of that envelope)
                    times = [stamp_ns(m.header.stamp) for _, m, _ in seg["angles"]]
                else:
                    # receive times -> the angles' stamp time base
                    off = np.median([s - t * 1e-9 for t, _, s in seg["angles"]])
                    times = [int(round((t * 1e-9 + off) * 1e9)) for t, _ in seg["emg"]]
                o[tp["emg_topic"]] = (names.FLOAT64_ARRAY,
                                      [(tt, m) for tt, (_, m) in zip(times, seg["emg"])])
            label = Path(seg["label"]).name if seg["label"] else None
            name = label or f"received trial {i + 1}"
            custom = {"arm_mocap.trial": label} if label else {}
            trials.append(bagio.observed_from_topics(name, o, custom, label,
                                                     tp["observed_topic"], tp["emg_topic"],
                                                     tp["session_topic"],
                                                     kind="received (topic mode)"))
        return predicted, trials, raw

    # ------------------------------------------------------------------ services
    def _out_dir(self, requested=""):
        if requested:
            return Path(requested)
        self._count += 1
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        return Path(self.get_parameter("output_dir").value) / \
            f"comparison-{stamp}-{os.getpid()}-{self._count}"

    def _options(self):
        p = lambda n: self.get_parameter(n).value  # noqa: E731
        task = int(p("task"))
        return {"mapping": p("mapping"), "grid_points": int(p("grid_points")),
                "onset_fraction": float(p("onset_fraction")), "task": task or None,
                "figures": bool(p("figures"))}

    def _publish(self, result):
        msg = to_msg(result.message_fields(), self.get_clock().now().to_msg())
        self._pub.publish(msg)
        return msg

    def _on_compare(self, request, response):
        with self._work:
            try:
                if not request.predicted_bag:
                    raise CompareError("predicted_bag is empty")
                if not request.observed_bags:
                    raise CompareError("observed_bags is empty")
                out = self._out_dir(request.output_dir)
                self.get_logger().info(f"comparing {request.predicted_bag} with "
                                       f"{len(request.observed_bags)} observed input(s)")
                result = compare_bags(request.predicted_bag, list(request.observed_bags), out,
                                      **self._options())
            except CompareError as exc:
                self.get_logger().warn(f"compare failed: {exc}")
                response.success, response.message = False, str(exc)
                return response
            except Exception as exc:  # noqa: BLE001 - the node keeps serving
                self.get_logger().error(traceback.format_exc())
                response.success, response.message = False, f"internal error: {exc}"
                return response
            response.comparison = self._publish(result)
            response.success = True
            response.report_path = str(result.report_path)
            pt = result.metrics["performance_time"]
            response.message = (f"compared with {len(result.metrics['observed']['trials'])} "
                                f"trial(s) of task {result.metrics['task'] or '?'}; time "
                                f"ratio {pt['ratio']:.3f}; report {result.report_path}")
            self.get_logger().info(response.message)
            return response

    def _on_compare_topics(self, request, response):
        with self._work:
            try:
                predicted, trials, raw = self._topic_inputs()
                out = self._out_dir()
                result = compare_motions(predicted, trials, out, **self._options())
                msg = self._publish(result)
                ts = bagio.typestore()
                fields = result.message_fields()
                rb = ts.types[names.MOTION_COMPARISON](
                    header=ts.types["std_msgs/msg/Header"](
                        stamp=time_msg(stamp_ns(msg.header.stamp)),
                        frame_id=msg.header.frame_id), **fields)
                bagio.write_raw_bag(out / "inputs_bag", raw + [
                    (self.get_fully_qualified_name() + "/result",
                     names.MOTION_COMPARISON, time.time_ns(), rb)])
            except CompareError as exc:
                self.get_logger().warn(f"compare_topics failed: {exc}")
                response.success, response.message = False, str(exc)
                return response
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(traceback.format_exc())
                response.success, response.message = False, f"internal error: {exc}"
                return response
            pt = result.metrics["performance_time"]
            response.success = True
            response.message = (f"compared the received prediction with {len(trials)} "
                                f"trial(s) of task {result.metrics['task'] or '?'}; time ratio "
                                f"{pt['ratio']:.3f}; report {result.report_path}")
            self.get_logger().info(response.message)
            return response


def main(args=None):
    rclpy.init(args=args)
    node = CompareNode()
    executor = rclpy.executors.MultiThreadedExecutor(num_threads=3)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
