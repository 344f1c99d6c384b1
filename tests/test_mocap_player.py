"""mocap_player, started as its installed executable, replays converted trials: another
process receives every message in order, byte for byte, with the recorded spacing (to 50 ms:
a player that ignores the recorded timing is off by seconds; the 5 ms target, which depends
on the machine, is ``bench/player_timing.py``'s); bad bags get error responses and the node
keeps playing the next request."""
import pickle
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from arm_interfaces.srv import PlayBag
from arm_mocap.bags import open_bag_messages
from arm_mocap.convert import convert
from arm_mocap.synth import generate_session, write_session
from ros_harness import wait_for

TYPES = {"std_msgs/msg/String": String, "std_msgs/msg/Float64MultiArray": Float64MultiArray,
         "sensor_msgs/msg/JointState": JointState}
TIMING_TOLERANCE = 0.05         # s: spacing kept (the 5 ms target: bench/player_timing.py)
RECEIVER = Path(__file__).with_name("timing_receiver.py")


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """A small synthetic session (calibration, two vertical reaches, end calibration) as bags."""
    base = tmp_path_factory.mktemp("mocap_player")
    write_session(generate_session(1, tasks=[1], trials_per_task=2), base / "session")
    summary, paths = convert([base / "session"], base / "bags")
    return {p.name: p for p in paths}


def _unpad(received, n):
    assert len(received) - n in (0, 1, 2, 3) and not any(received[n:])
    return received[:n]


def _task_bag(bags):
    return next(p for n, p in bags.items() if n.startswith("trial_"))


class Recorder:
    """Raw subscriptions on a bag's topics: (topic, arrival time, bytes) in arrival order."""

    def __init__(self, ros_node, topics):
        self.lock = threading.Lock()
        self.got = []
        for topic, typ in topics.items():
            ros_node.node.create_subscription(TYPES[typ], topic, self._cb(topic), 1000,
                                              raw=True)
        self.done = ros_node.subscribe(String, "/mocap_player/done")

    def _cb(self, topic):
        def cb(raw, info):
            # the middleware's reception time: free of this process's executor delays
            t = info["received_timestamp"] * 1e-9
            with self.lock:
                self.got.append((topic, t, bytes(raw), info["source_timestamp"] * 1e-9))
        return cb


@pytest.fixture
def player(start_node):
    node = start_node("arm_mocap", "mocap_player",
                      ros_args=["-p", "wait_for_subscribers:=15.0"])
    node.wait_for_output("mocap player ready", timeout=60)
    return node


def test_mocap_player_replays_every_message_in_order_at_the_recorded_timing(
        player, ros_node, bags, start_process, tmp_path):
    bag = _task_bag(bags)
    msgs = open_bag_messages(bag)
    topics = {m[0]: m[1] for m in msgs}
    # the receiving side is another process (timing_receiver.py: middleware threads at
    # real-time priority where allowed, like the player's playback thread)
    out = tmp_path / "received.pickle"
    receiver = start_process([sys.executable, str(RECEIVER), str(out), "/mocap_player/done",
                              *(f"{t}={typ}" for t, typ in topics.items())],
                             name="timing_receiver")
    receiver.wait_for_output("receiver ready", timeout=60)
    r = ros_node.call(PlayBag, "/mocap_player/play", PlayBag.Request(bag_path=str(bag)),
                      timeout=30)
    assert r.success, r.message
    assert r.messages == len(msgs) and sorted(r.topics) == sorted(topics)
    assert r.duration == pytest.approx((msgs[-1][2] - msgs[0][2]) * 1e-9)
    wait_for(lambda: out.exists(), timeout=60, message="the receiver's record")
    wait_for(lambda: receiver.returncode is not None, timeout=10, message="receiver exit")
    assert receiver.returncode == 0, receiver.read_output()
    got = [(topic, t_rx, raw, t_src) for topic, t_rx, t_src, raw in
           pickle.loads(out.read_bytes())]
    # every message, per topic in order, byte for byte (the middleware pads a serialized
    # message to a multiple of 4 bytes)
    for topic in topics:
        sent = [m[3] for m in msgs if m[0] == topic]
        received = [g[2] for g in got if g[0] == topic]
        assert len(received) == len(sent), topic
        assert [_unpad(r, len(s)) for r, s in zip(received, sent)] == sent, topic
    # timing: arrival (the middleware's reception time in this process) minus recorded time
    # is constant within TIMING_TOLERANCE (the k-th message of a topic is the k-th recorded one)
    lag = []
    for topic in topics:
        sent_t = [m[2] for m in msgs if m[0] == topic]
        arrivals = [g[1] for g in got if g[0] == topic]
        lag += [a - t * 1e-9 for a, t in zip(arrivals, sent_t)]
    lag = np.array(lag)
    src = []       # when the player published (the middleware's source timestamps)
    for topic in topics:
        sent_t = [m[2] for m in msgs if m[0] == topic]
        src += [g[3] - t * 1e-9 for g, t in zip([g for g in got if g[0] == topic], sent_t)]
    src = np.array(src)
    assert np.abs(src - np.median(src)).max() <= TIMING_TOLERANCE
    dev = np.abs(lag - np.median(lag))
    assert dev.max() <= TIMING_TOLERANCE, (dev.max(), np.percentile(dev, 99))
    spread = (max(g[1] for g in got) - min(g[1] for g in got))
    assert spread == pytest.approx(r.duration, abs=TIMING_TOLERANCE)


def test_mocap_player_survives_bad_bags_and_plays_the_next_request(player, ros_node, bags,
                                                                     tmp_path):
    missing = tmp_path / "no_such_bag"
    r = ros_node.call(PlayBag, "/mocap_player/play", PlayBag.Request(bag_path=str(missing)),
                      timeout=30)
    assert not r.success and str(missing) in r.message and "no such bag" in r.message
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("rosbag2_bagfile_information: [oops")
    r = ros_node.call(PlayBag, "/mocap_player/play", PlayBag.Request(bag_path=str(broken)),
                      timeout=30)
    assert not r.success and str(broken) in r.message
    good = _task_bag(bags)
    cut = tmp_path / good.name
    cut.mkdir()
    (cut / "metadata.yaml").write_text((good / "metadata.yaml").read_text())
    mcap = next(good.glob("*.mcap"))
    (cut / mcap.name).write_bytes(mcap.read_bytes()[:5000])       # truncated recording
    r = ros_node.call(PlayBag, "/mocap_player/play", PlayBag.Request(bag_path=str(cut)),
                      timeout=30)
    assert not r.success and str(cut) in r.message
    assert player.is_running()

    # still serving: a pass from 1.0 s at twice the speed, then looping until stopped
    msgs = open_bag_messages(good)
    t0 = msgs[0][2]
    rest = [m for m in msgs if m[2] - t0 >= 1.0e9 - 1]
    rec = Recorder(ros_node, {m[0]: m[1] for m in msgs})    # every topic: no waiting
    planar = ros_node.subscribe(JointState, "/mocap/planar_angles", qos=1000)
    done = rec.done
    r = ros_node.call(PlayBag, "/mocap_player/play", PlayBag.Request(
        bag_path=str(good), rate=2.0, start_offset=1.0, loop=True), timeout=30)
    assert r.success, r.message
    assert r.messages == len(rest)
    assert r.duration == pytest.approx((rest[-1][2] - rest[0][2]) * 1e-9)
    wait_for(lambda: len(done) >= 2, timeout=60, message="two passes of the loop")
    stop = ros_node.call(Trigger, "/mocap_player/stop", timeout=10)
    assert stop.success and stop.message == "stopped"
    n_planar = sum(1 for m in rest if m[0] == "/mocap/planar_angles")
    assert len(planar) >= 2 * n_planar - 1           # discovery may cost the first one
    first_stamp = min(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in planar)
    assert first_stamp >= 1.0 + 1.0 - 1e-9           # started 1 s into the recording
    assert player.is_running()


def test_mocap_player_plays_its_bag_parameter_with_clock(start_node, ros_node, bags):
    bag = bags["calibration_001"]
    clock = ros_node.subscribe(Clock, "/clock", qos=1000)
    rec = Recorder(ros_node, {m[0]: m[1] for m in open_bag_messages(bag)})
    done = rec.done
    markers = ros_node.subscribe(Float64MultiArray, "/mocap/markers", qos=1000)
    node = start_node("arm_mocap", "mocap_player", ros_args=[
        "-p", f"bag:={bag}", "-p", "publish_clock:=true", "-p", "rate:=4.0",
        "-p", "wait_for_subscribers:=15.0"])
    node.wait_for_output("mocap player ready", timeout=60)
    wait_for(lambda: done, timeout=60, message="the pass of the bag parameter")
    assert done[0].data == str(bag)
    n = sum(1 for m in open_bag_messages(bag) if m[0] == "/mocap/markers")
    last = 1.0 + (n - 1) / 80.0
    # /clock (depth 10, published with every message) may still be arriving after "done"
    wait_for(lambda: len(markers) == n and clock
             and clock[-1].clock.sec + clock[-1].clock.nanosec * 1e-9 == pytest.approx(last),
             timeout=10, message="every marker frame and the clock at the last frame")
    stamps = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clock]
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    assert "done:" in node.read_output()
