"""The comparison node, started as its installed executable (what `ros2 run arm_compare
compare_node` runs): bags named in a ~/compare request, bad bags answered with a clear error
while the node keeps serving, and topic mode (a replay of the bags' raw messages on their
topics, then ~/compare_topics)."""
import time
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from arm_compare import synthetic as syn
from arm_interfaces.msg import MotionComparison
from arm_interfaces.srv import CompareMotion
from arm_records import topics as T
from ros_harness import wait_for

NODE = "/compare_node"


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("node_bags")
    b = {"pred": syn.write_predicted_bag(d / "pred_reach", final_time=0.328),
         "lift": syn.write_predicted_bag(d / "pred_lift", final_time=0.715, problem="bio_lift")}
    b["trials"] = [syn.write_observed_bag(d / "task1", f"task1_trial{i}", task=1,
                                          performance_time=1.1 + 0.04 * i, seed=i, noise=0.002)
                   for i in range(2)]
    b["no_angles"] = syn.write_observed_bag(d / "bad", "no_angles", with_angles=False)
    b["joints"] = syn.write_observed_bag(d / "bad", "other_joints",
                                         joint_names=("shoulder", "elbow"))
    return b


@pytest.fixture
def node(start_node, tmp_path):
    proc = start_node("arm_compare", "compare_node",
                      ros_args=["-p", f"output_dir:={tmp_path / 'results'}"])
    proc.wait_for_output("compare node ready", timeout=60)
    return proc


def _request(pred, observed, out=""):
    req = CompareMotion.Request()
    req.predicted_bag = str(pred)
    req.observed_bags = [str(o) for o in observed]
    req.output_dir = str(out)
    return req


def test_compare_bags_then_bad_bags(node, ros_node, bags, tmp_path):
    results = ros_node.subscribe(MotionComparison, f"{NODE}/result")
    wait_for(lambda: ros_node.node.count_publishers(f"{NODE}/result") > 0, 20,
             message="the node's ~/result publisher")
    res = ros_node.call(CompareMotion, f"{NODE}/compare",
                        _request(bags["pred"], bags["trials"], tmp_path / "good"), timeout=90)
    assert res.success, res.message
    c = res.comparison
    assert c.task == 1 and c.task_name == "vertical_reach" and c.trials == 2
    assert list(c.joint_names) == ["q1", "q2"] and len(c.rms_error) == 2
    assert 0.25 < c.time_ratio < 0.33 and c.predicted_time == pytest.approx(0.328)
    assert c.predicted_counter_movement and c.observed_counter_movement
    assert list(c.actuators) == ["u1", "u2", "u3", "u4", "u5"]
    assert list(c.emg_channels)[:2] == ["deltoid_anterior", "biceps_brachii"]
    report = Path(res.report_path)
    assert report.is_file() and report.parent == tmp_path / "good"
    assert (report.parent / "figures" / "angle_trajectories.png").is_file()
    assert (Path(c.bag_path) / "metadata.yaml").is_file()
    wait_for(lambda: results, 10, message="a MotionComparison on ~/result")
    assert results[0].report_path == res.report_path

    bad = [(_request(bags["lift"], bags["trials"]), ["different tasks", "task 7", "task 1"]),
           (_request(bags["pred"], [bags["no_angles"]]),
            [str(bags["no_angles"]), "/mocap/planar_angles"]),
           (_request(bags["pred"], [bags["joints"]]), ["joint names do not match", "shoulder"]),
           (_request(tmp_path / "missing", bags["trials"]), ["no such predicted bag"]),
           (_request("", []), ["predicted_bag is empty"])]
    for req, words in bad:
        r = ros_node.call(CompareMotion, f"{NODE}/compare", req, timeout=60)
        assert not r.success
        for w in words:
            assert w in r.message, (w, r.message)
        assert node.is_running()
    # still serving: a good request after the bad ones (into the node's own output_dir)
    res = ros_node.call(CompareMotion, f"{NODE}/compare",
                        _request(bags["pred"], [bags["trials"][0].parent]), timeout=90)
    assert res.success, res.message
    assert Path(res.report_path).parent.parent == tmp_path / "results"


def test_compare_a_prediction_in_arm26_coordinates(node, ros_node, bags, tmp_path):
    """A prediction of OpenSim's arm26 (joints r_shoulder_elev, r_elbow_flex) against trials
    in q1, q2: the node measures it as planar q1, q2 from arm26's kinematics (the model
    from the run's cache) and compares; the angles are near the offset ones (arm26's axes
    are tilted by a few degrees)."""
    import json

    import numpy as np

    def reach26(s):
        q = syn.reach_angles(s)
        return np.column_stack([q[:, 0] + np.pi / 2, q[:, 1]])

    pred = syn.write_predicted_bag(tmp_path / "pred26", final_time=0.5, problem="arm26_reach",
                                   coordinates=("r_shoulder_elev", "r_elbow_flex"),
                                   control_names=("TRIlong", "TRIlat", "TRImed", "BIClong",
                                                  "BICshort"), angles=reach26)
    bio = syn.write_predicted_bag(tmp_path / "pred_bio", final_time=0.5)
    res = ros_node.call(CompareMotion, f"{NODE}/compare",
                        _request(pred, bags["trials"], tmp_path / "arm26"), timeout=300)
    assert res.success, res.message
    assert list(res.comparison.joint_names) == ["q1", "q2"]
    m = json.loads(res.comparison.metrics_json)
    assert "arm26" in m["predicted"]["joints_measured"]
    ref = ros_node.call(CompareMotion, f"{NODE}/compare",
                        _request(bio, bags["trials"], tmp_path / "bio"), timeout=90)
    for got, want in zip(res.comparison.rms_error, ref.comparison.rms_error):
        assert abs(got - want) < np.deg2rad(4.0)
    assert node.is_running()


def _raw_messages(bag):
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag)]) as reader:
        return [(c.topic, c.msgtype, bytes(raw))
                for c, _, raw in reader.messages(connections=reader.connections)]


# what compare_node takes in (a trial bag also holds markers, joint angles and raw EMG,
# which the comparison does not use: not replayed here)
CONSUMED = (set(T.OPTIMIZER_TOPICS) |
            {T.MOCAP_SESSION, T.MOCAP_PLANAR, T.MOCAP_EMG_ENVELOPE})


def _same_as_the_bags(ros_node, bags, out, tmp_path):
    """The comparison written to ``out`` from what arrived on the topics has the joints'
    RMS errors and the performance-time ratio of the node's comparison of the bags
    themselves; returns (that response, its metrics, the received metrics)."""
    import json

    res = ros_node.call(CompareMotion, f"{NODE}/compare",
                        _request(bags["pred"], bags["trials"], tmp_path / "direct"), timeout=90)
    direct = json.loads(res.comparison.metrics_json)
    received = json.loads((out / "metrics.json").read_text())
    for j in ("q1", "q2"):
        assert received["joints"][j]["rms_error"] == pytest.approx(
            direct["joints"][j]["rms_error"], rel=1e-9)
    assert received["performance_time"]["ratio"] == pytest.approx(
        direct["performance_time"]["ratio"], rel=1e-9)
    return res, direct, received


def test_topic_mode(node, ros_node, bags, tmp_path):
    stream = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    types = {"sensor_msgs/msg/JointState": JointState,
             "std_msgs/msg/Float64MultiArray": Float64MultiArray, "std_msgs/msg/String": String}
    pubs = {}

    def pub(topic, typ):
        if topic not in pubs:
            latch = topic in ("/mocap/session", "/optimizer/result")
            pubs[topic] = ros_node.node.create_publisher(types[typ], topic,
                                                         latched if latch else stream)
        return pubs[topic]

    plan = [(bags["pred"], None)] + [(b, str(b)) for b in bags["trials"]]
    for bag, _ in plan:
        for topic, typ, _ in _raw_messages(bag):
            if topic in CONSUMED:
                pub(topic, typ)
    pub("/mocap_player/done", "std_msgs/msg/String")
    for topic in pubs:
        wait_for(lambda t=topic: pubs[t].get_subscription_count() > 0, 20,
                 message=f"the node subscribed to {topic}")
    # an empty buffer is a clear error, not a crash
    r = ros_node.call(Trigger, f"{NODE}/compare_topics", timeout=30)
    assert not r.success and "received" in r.message
    def status():
        return ros_node.call(Trigger, f"{NODE}/topics_status", timeout=10).message

    for k, (bag, label) in enumerate(plan):
        msgs = [m for m in _raw_messages(bag) if m[0] in CONSUMED]
        for topic, typ, raw in msgs:
            pubs[topic].publish(raw)          # raw CDR, as mocap_player replays
            time.sleep(0.0005)
        if label:
            frames = sum(1 for t, _, _ in msgs if t == "/mocap/planar_angles")
            # one pass after the other, as a replay does
            wait_for(lambda: f"trial {k} {frames} frames {frames} emg session yes"
                     in status(), 30, interval=0.3, message=f"the replay of {bag.name}")
            pubs["/mocap_player/done"].publish(String(data=label))
            wait_for(lambda: bag.name in status(), 10, interval=0.2,
                     message=f"the done message of {bag.name}")
    msg = status()
    assert "201 trajectory samples, 201 controls, 25 feedback, 1 result" in msg, msg
    r = ros_node.call(Trigger, f"{NODE}/compare_topics", timeout=90)
    assert r.success, r.message
    assert "2 trial(s) of task 1" in r.message
    out = Path(r.message.split("report ")[-1]).parent
    assert (out / "inputs_bag" / "metadata.yaml").is_file()
    from rosbags.highlevel import AnyReader
    with AnyReader([out / "inputs_bag"]) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    assert topics["/mocap/planar_angles"] == sum(
        1 for b in bags["trials"] for t, _, _ in _raw_messages(b) if t == "/mocap/planar_angles")
    assert topics[f"{NODE}/result"] == 1
    # same numbers as comparing the bags themselves
    res, direct, via_topics = _same_as_the_bags(ros_node, bags, out, tmp_path)
    assert via_topics["emg"]["actuators"]["u2"]["correlation"] == pytest.approx(
        direct["emg"]["actuators"]["u2"]["correlation"], rel=1e-9, abs=1e-12)
    assert "* path: received live on the ROS topics" in (out / "report.md").read_text()
    assert "* path: read from the bags" in Path(res.report_path).read_text()


def test_bags_replayed_by_mocap_player(node, start_node, ros_node, bags, tmp_path):
    """The trial bags and the optimizer bag replayed through mocap_player (as a user would,
    instead of `ros2 bag play`) into compare_node: the latched /mocap/session and
    /optimizer/result arrive (the bags record them transient-local, the player offers them
    so), a subscriber that joins after the replay still gets the result, and the comparison
    of what arrived equals the comparison of the bags themselves."""
    from arm_interfaces.srv import PlayBag
    from arm_records.bagio import read_bag

    assert T.OPTIMIZER_RESULT in read_bag(bags["pred"]).latched
    assert T.MOCAP_SESSION in read_bag(bags["trials"][0]).latched
    player = start_node("arm_mocap", "mocap_player",
                        ros_args=["-p", "wait_for_subscribers:=15.0"])
    player.wait_for_output("mocap player ready", timeout=60)

    def status():
        return ros_node.call(Trigger, f"{NODE}/topics_status", timeout=10).message

    # the trials first: each done message labels the next trial received (the optimizer
    # bag's own would label a trial that follows it)
    for k, bag in enumerate(bags["trials"] + [bags["pred"]]):
        r = ros_node.call(PlayBag, "/mocap_player/play",
                          PlayBag.Request(bag_path=str(bag), rate=4.0), timeout=30)
        assert r.success, r.message
        wait_for(lambda: player.read_output().count("done:") >= k + 1, 60, interval=0.3,
                 message=f"the replay of {bag.name}")
    # every message of the optimizer bag, its latched result included (the node may still
    # be taking the last samples in when the player reports the pass done)
    wait_for(lambda: "201 trajectory samples, 201 controls, 25 feedback, 1 result"
             in status(), 30, interval=0.3, message="every message of the optimizer bag")
    msg = status()
    for k, bag in enumerate(bags["trials"]):
        frames = sum(1 for t, _, _ in _raw_messages(bag) if t == T.MOCAP_PLANAR)
        assert f"trial {k + 1} {frames} frames {frames} emg session yes {bag}" in msg, msg
    # latched on replay: a subscriber that joins now still receives the result
    late = ros_node.subscribe(String, T.OPTIMIZER_RESULT, qos=QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    wait_for(lambda: late, 20, message="the replayed result for a late subscriber")
    assert "final_time" in late[0].data
    r = ros_node.call(Trigger, f"{NODE}/compare_topics", timeout=90)
    assert r.success, r.message
    out = Path(r.message.split("report ")[-1]).parent
    _same_as_the_bags(ros_node, bags, out, tmp_path)
