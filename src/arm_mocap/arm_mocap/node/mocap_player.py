"""Bag player node: replays a bag's topics at the recorded timing.

    ros2 run arm_mocap mocap_player [--ros-args -p bag:=BAG -p rate:=1.0 -p loop:=false
                                     -p start_offset:=0.0 -p publish_clock:=false]

Parameters (declared at start):
  bag (string, "")            a bag to play at start; "" waits for ~/play requests
  rate (double, 1.0)          playback rate factor (2.0: twice as fast)
  loop (bool, false)          replay passes until stopped or replaced
  start_offset (double, 0.0)  seconds into the bag to start from
  publish_clock (bool, false) also publish rosgraph_msgs/Clock on /clock (the recorded time)
  wait_for_subscribers (double, 0.0)
                              before a pass, wait up to this long (s) until every replayed
                              topic has a subscriber (so that none of the first messages is
                              published before discovery has matched them)
  realtime_priority (int, 10) the playback thread asks for SCHED_RR at this priority (0: no)
                              so that CPU-bound neighbours do not delay it by a scheduler
                              slice (~5 ms); best effort: without the privilege, or when it
                              falls 50 ms behind (e.g. a huge rate), it runs normally

Services:
  ~/play  arm_interfaces/srv/PlayBag  play a bag (replaces the current playback). rate <= 0
          takes the parameter; start_offset <= 0 takes the parameter; loop and
          publish_clock are on if set in the request or as parameters. The response gives
          the number of messages and the duration (s) of a pass and the topics, or
          success=false with what is wrong with the bag; the node keeps serving.
  ~/stop  std_srvs/srv/Trigger        stop playing.
Topics:
  the bag's own topics, republished as the raw CDR bytes read from the bag; a topic the
  bag offers transient-local (its recorded QoS, as rosbag2 records it; or one of
  arm_records.topics.LATCHED, for bags that recorded none) is republished latched
  (transient-local, the last message kept), every other reliable and volatile;
  ~/done  std_msgs/String             the bag path, each time a pass finishes;
  /clock  rosgraph_msgs/Clock         with publish_clock.

Concurrency: rclpy.spin's single-threaded executor serves the two services; a playback
runs on its own thread (started by ~/play, joined by ~/stop or the next ~/play under one
lock), so the services answer during a replay.

Timing: one thread per playback sends message i at start + (t_i - t_0) / rate on
time.monotonic (no timers), so the spacing follows the recording to well under a
millisecond of scheduling error (see realtime_priority for a loaded machine).
"""
from __future__ import annotations

import importlib
import math
import os
import sys
import threading
import time
import traceback

import rclpy
import rclpy.executors
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import Trigger

from arm_interfaces.srv import PlayBag

from arm_records import topics as names
from arm_records.bagio import read_bag

from ..errors import MocapError

STREAM_DEPTH = 10_000   # messages per topic a publisher keeps for its subscribers


def message_class(msgtype):
    """rclpy class of 'pkg/msg/Name'."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise MocapError(f"message type {msgtype!r} is not available to this node") from None


class Playback:
    """One playback: messages, options, its thread and stop flag."""

    def __init__(self, path, messages, rate, loop, clock):
        self.path = path
        self.messages = messages
        self.rate = rate
        self.loop = loop
        self.clock = clock
        self.stop = threading.Event()
        self.thread = None
        self.passes = 0


class MocapPlayer(Node):
    """Replays bags (see the module docstring)."""

    def __init__(self):
        super().__init__(names.PLAYER_NODE)
        self.declare_parameter("bag", "")
        self.declare_parameter("rate", 1.0)
        self.declare_parameter("loop", False)
        self.declare_parameter("start_offset", 0.0)
        self.declare_parameter("publish_clock", False)
        self.declare_parameter("wait_for_subscribers", 0.0)
        self.declare_parameter("realtime_priority", 10)
        self._bag_publishers = {}
        self._play_lock = threading.Lock()
        self._playback = None
        own = lambda name: names.relative(name, names.PLAYER_NODE)  # noqa: E731
        self._done_pub = self.create_publisher(String, own(names.PLAYER_DONE), 10)
        self._clock_pub = self.create_publisher(Clock, names.CLOCK, 10)
        self.create_service(PlayBag, own(names.PLAYER_PLAY), self._play_srv)
        self.create_service(Trigger, own(names.PLAYER_STOP), self._stop_srv)
        self.get_logger().info("mocap player ready")
        bag = self.get_parameter("bag").value
        if bag:
            try:
                n, dur, topics = self.play(bag)
                self.get_logger().info(f"playing {bag}: {n} messages, {dur:.3f} s per pass")
            except MocapError as exc:
                self.get_logger().error(f"cannot play {bag}: {exc}")

    # ------------------------------------------------------------------ publishers
    def _publisher(self, topic, msgtype, latched):
        key = (topic, msgtype, latched)
        pub = self._bag_publishers.get(key)
        if pub is None:
            cls = message_class(msgtype)
            if latched:   # once per bag (a session, a result): late subscribers get it too
                qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            else:
                # deep enough for a whole trial at any rate: a reliable writer overwrites
                # samples a slow subscriber has not acknowledged once its history is full
                qos = QoSProfile(depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
            pub = self.create_publisher(cls, topic, qos)
            self._bag_publishers[key] = pub
        return pub

    # ------------------------------------------------------------------ playing
    def play(self, path, rate=None, start_offset=None, loop=None, publish_clock=None):
        """Start playing ``path``; returns (messages per pass, duration, topics)."""
        for name, value in (("rate", rate), ("start_offset", start_offset)):
            if value is not None and not math.isfinite(value):
                raise MocapError(f"{name} must be a finite number, got {value}")
        rate = float(rate) if rate and rate > 0 else float(self.get_parameter("rate").value)
        if not rate > 0:
            raise MocapError(f"rate must be positive, got {rate}")
        off = float(start_offset) if start_offset and start_offset > 0 else float(
            self.get_parameter("start_offset").value)
        if off < 0:
            raise MocapError(f"start_offset must not be negative, got {off}")
        loop = bool(loop) or bool(self.get_parameter("loop").value)
        clock = bool(publish_clock) or bool(self.get_parameter("publish_clock").value)
        bag = read_bag(path, MocapError)
        msgs = bag.messages
        if not msgs:
            raise MocapError("the bag holds no messages", source=path)
        t0 = msgs[0][2]
        msgs = [m for m in msgs if m[2] - t0 >= off * 1e9 - 1]
        if not msgs:
            raise MocapError(f"start_offset {off} s is past the bag's end", source=path)
        latched = bag.latched | names.LATCHED
        pubs = [(self._publisher(topic, typ, topic in latched), t, raw)
                for topic, typ, t, raw in msgs]
        topics = sorted({m[0] for m in msgs})
        pb = Playback(path, pubs, rate, loop, clock)
        with self._play_lock:
            self._stop_current()
            self._playback = pb
            pb.thread = threading.Thread(target=self._run, args=(pb,), daemon=True,
                                         name="mocap_player")
            pb.thread.start()
        duration = (msgs[-1][2] - msgs[0][2]) * 1e-9
        return len(msgs), duration, topics

    def _stop_current(self):
        pb = self._playback
        if pb is not None:
            pb.stop.set()
            if pb.thread is not None and pb.thread is not threading.current_thread():
                pb.thread.join(5.0)
            self._playback = None

    def _wait_subscribers(self, pb):
        limit = float(self.get_parameter("wait_for_subscribers").value)
        if limit <= 0:
            return
        pubs = {id(p): p for p, _, _ in pb.messages}.values()
        deadline = time.monotonic() + limit
        while not pb.stop.is_set() and time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in pubs):
                # matched on our side; give the readers' side the same moment
                pb.stop.wait(0.2)
                return
            pb.stop.wait(0.02)
        if not pb.stop.is_set():
            missing = [p.topic_name for p in pubs if p.get_subscription_count() == 0]
            self.get_logger().warning(f"no subscriber after {limit} s on {', '.join(missing)}; "
                                      "playing anyway")

    def _realtime(self, on):
        """SCHED_RR for the calling (playback) thread, or back to normal; best effort."""
        prio = int(self.get_parameter("realtime_priority").value)
        if prio <= 0 or not hasattr(os, "sched_setscheduler"):
            return False
        try:
            if on:
                os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(min(prio, 99)))
            else:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            return on
        except (PermissionError, OSError) as exc:
            if on and not getattr(self, "_rt_warned", False):
                self._rt_warned = True
                self.get_logger().info(f"no real-time scheduling for playback ({exc}); "
                                       "timing may suffer on a loaded machine")
            return False

    def _run(self, pb):
        rt = self._realtime(True)
        try:
            self._wait_subscribers(pb)
            while not pb.stop.is_set():
                t_first = pb.messages[0][1]
                start = time.monotonic()
                for pub, t, raw in pb.messages:
                    target = start + (t - t_first) * 1e-9 / pb.rate
                    delay = target - time.monotonic()
                    if delay > 0 and pb.stop.wait(delay):
                        return
                    if rt and delay < -0.05:     # cannot keep up: do not hog a CPU
                        rt = self._realtime(False)
                        self.get_logger().warning("playback is more than 50 ms behind; "
                                                  "real-time scheduling dropped")
                    if pb.stop.is_set():
                        return
                    pub.publish(raw)
                    if pb.clock:
                        c = Clock()
                        c.clock.sec = int(t // 1_000_000_000)
                        c.clock.nanosec = int(t % 1_000_000_000)
                        self._clock_pub.publish(c)
                pb.passes += 1
                self._done_pub.publish(String(data=str(pb.path)))
                self.get_logger().info(f"done: {pb.path} (pass {pb.passes}, "
                                       f"{len(pb.messages)} messages)")
                if not pb.loop:
                    return
        except Exception:  # noqa: BLE001 - a failing pass must not kill the node
            if not pb.stop.is_set():
                self.get_logger().error("playback failed:\n" + traceback.format_exc())

    # ------------------------------------------------------------------ services
    def _play_srv(self, request, response):
        try:
            if not request.bag_path:
                raise MocapError("bag_path is empty")
            n, dur, topics = self.play(request.bag_path, request.rate, request.start_offset,
                                       request.loop, request.publish_clock)
            response.success = True
            response.message = f"playing {request.bag_path}"
            response.messages = n
            response.duration = dur
            response.topics = topics
            self.get_logger().info(f"playing {request.bag_path}: {n} messages, {dur:.3f} s")
        except Exception as exc:  # noqa: BLE001 - every failure becomes a response
            msg = str(exc) if isinstance(exc, MocapError) else \
                f"internal error: {exc.__class__.__name__}: {exc}"
            if not isinstance(exc, MocapError):
                self.get_logger().error(traceback.format_exc())
            self.get_logger().error(f"play failed: {msg}")
            response.success = False
            response.message = msg
        return response

    def _stop_srv(self, request, response):
        with self._play_lock:
            was = self._playback is not None
            self._stop_current()
        response.success = True
        response.message = "stopped" if was else "nothing was playing"
        return response

    def shutdown(self):
        with self._play_lock:
            self._stop_current()


def main(args=None):
    # the playback thread must get the GIL back promptly when its next message is due
    # (Python's default hand-over interval, 5 ms, would be the timing error)
    sys.setswitchinterval(0.0005)
    rclpy.init(args=args)
    node = None
    try:
        node = MocapPlayer()
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
