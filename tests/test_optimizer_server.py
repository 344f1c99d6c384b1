"""The optimizer action server, started as its installed executable: a client process sends
goals, receives feedback and results, cancels, and reads the recorded bag."""
import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.action import ActionClient

from arm_interfaces.action import OptimizeMotion
from ros_harness import wait_for

ACTION = "/optimizer_server/optimize"


@pytest.fixture
def server(start_node, tmp_path):
    node = start_node("arm_optimizer", "optimizer_server",
                      ros_args=["-p", f"output_dir:={tmp_path / 'results'}"])
    node.wait_for_output("optimizer server ready", timeout=60)
    return node


def _goal(problem="planar_min_time", **kw):
    g = OptimizeMotion.Goal()
    g.problem = problem
    g.seed = kw.pop("seed", 3)
    g.population = kw.pop("population", 8)
    g.nodes = kw.pop("nodes", 6)
    settings = kw.pop("settings", {"max_generations": 3, "n_sqp": 2, "final_iterations": 20})
    g.setting_names = list(settings)
    g.setting_values = [float(v) for v in settings.values()]
    g.load = kw.pop("load", -1.0)
    for k, v in kw.items():
        setattr(g, k, v)
    return g


def _send(ros_node, goal, feedback=None, timeout=240):
    client = ActionClient(ros_node.node, OptimizeMotion, ACTION)
    assert client.wait_for_server(timeout_sec=30), "optimizer action server not available"
    # from the spin thread: rclpy's ActionClient can drop a response otherwise
    # (ros_harness.RosTestNode.in_spin_thread)
    fut = ros_node.in_spin_thread(lambda: client.send_goal_async(goal, feedback_callback=(
        (lambda msg: feedback.append(msg.feedback)) if feedback is not None else None)))
    handle = ros_node.wait_for_future(fut, timeout=30)
    return client, handle


def _subscribe_to_the_prediction(ros_node):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String

    from arm_records import topics as names
    stream = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got = {names.OPTIMIZER_TRAJECTORY: ros_node.subscribe(JointState,
                                                          names.OPTIMIZER_TRAJECTORY, stream),
           names.OPTIMIZER_CONTROLS: ros_node.subscribe(Float64MultiArray,
                                                        names.OPTIMIZER_CONTROLS, stream),
           names.OPTIMIZER_FEEDBACK: ros_node.subscribe(Float64MultiArray,
                                                        names.OPTIMIZER_FEEDBACK, stream),
           names.OPTIMIZER_RESULT: ros_node.subscribe(String, names.OPTIMIZER_RESULT, latched)}
    return got


def test_goal_gives_feedback_result_and_a_bag(server, ros_node):
    feedback = []
    live = _subscribe_to_the_prediction(ros_node)
    # lives and a finish long enough to converge: success means the motion meets its
    # terminal conditions on the grid and re-simulated
    client, handle = _send(ros_node, _goal(settings={"max_generations": 2, "n_sqp": 30,
                                                     "final_iterations": 200}), feedback)
    assert handle.accepted
    res = ros_node.wait_for_future(ros_node.in_spin_thread(handle.get_result_async),
                                   timeout=300).result
    assert res.success, res.message
    assert res.terminal_violation <= 1e-6 and "re-simulated" in res.message
    assert len(feedback) >= 1
    gens = [f.generation for f in feedback]
    assert gens == sorted(gens)
    assert all(math.isfinite(f.best_cost) for f in feedback)
    assert feedback[-1].evaluations > 0 and 0.0 <= feedback[-1].dominance <= 1.0
    assert 0.5 <= res.final_time <= 2.0 and res.cost > 0
    assert res.objective_evaluations > 0 and res.gradient_evaluations > 0
    traj = res.trajectory
    assert list(traj.joint_names) == ["q1", "q2"] and len(traj.points) > 10
    end = traj.points[-1].time_from_start
    assert abs(end.sec + end.nanosec * 1e-9 - res.final_time) < 1e-6
    assert [d.size for d in res.controls.layout.dim][1] == 2
    # the recorded bag decodes with rosbags and with the mcap library
    bag = Path(res.bag_path)
    assert (bag / "metadata.yaml").is_file()
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        assert topics["/optimizer/trajectory"] == len(traj.points)
        assert topics["/optimizer/feedback"] >= 1 and topics["/optimizer/result"] == 1
        conn = [c for c in reader.connections if c.topic == "/optimizer/trajectory"]
        positions = [reader.deserialize(raw, c.msgtype).position
                     for c, _, raw in reader.messages(connections=conn)]
    np.testing.assert_allclose(positions[-1], traj.points[-1].positions, rtol=1e-12)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    files = list(bag.glob("*.mcap"))
    # one time base with the trial bags: the motion from 1 s, the bag its length plus 1 ms
    # per record before it (summary, feedback rows), not the solve's wall time
    import yaml
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    lead = (topics["/optimizer/feedback"] + 1) * 1_000_000
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 1_000_000_000 - lead
    assert meta["duration"]["nanoseconds"] == lead + round(res.final_time * 1e9)
    # the finished bag carries no temporary name, and nothing temporary is left beside it
    assert files == [bag / f"{bag.name}.mcap"]
    assert not [p for p in bag.parent.iterdir() if p.name.startswith(".partial")]
    with open(files[0], "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        n = sum(1 for _ in reader.iter_decoded_messages(topics=["/optimizer/trajectory"]))
    assert n == len(traj.points)
    # the prediction went out on the topics too, with the bag's stamps and layouts
    from arm_records import topics as names
    from arm_records.stamps import stamp_ns
    wait_for(lambda: len(live[names.OPTIMIZER_TRAJECTORY]) == len(traj.points)
             and len(live[names.OPTIMIZER_CONTROLS]) == len(traj.points)
             and live[names.OPTIMIZER_RESULT], timeout=30, message="the prediction's topics")
    with AnyReader([bag]) as reader:
        conn = [c for c in reader.connections if c.topic == names.OPTIMIZER_TRAJECTORY]
        bag_stamps = [stamp_ns(reader.deserialize(raw, c.msgtype).header.stamp)
                      for c, _, raw in reader.messages(connections=conn)]
    live_traj = live[names.OPTIMIZER_TRAJECTORY]
    assert [stamp_ns(m.header.stamp) for m in live_traj] == bag_stamps
    np.testing.assert_allclose(live_traj[-1].position, traj.points[-1].positions, rtol=1e-12)
    assert live[names.OPTIMIZER_CONTROLS][0].layout.dim[1].label == "control:T1,T2"
    assert "final_time" in live[names.OPTIMIZER_RESULT][0].data
    # the topic's feedback rows are the bag's (the GA generations); the action's feedback
    # also reports the finish's progress
    fb = live[names.OPTIMIZER_FEEDBACK]
    assert len(fb) == topics["/optimizer/feedback"] and fb[0].layout.dim[1].label.startswith(
        "field:generation,best_cost")
    assert len(feedback) >= len(fb) >= 1
    # and the node shuts down cleanly (it once shadowed rclpy's own Node._publishers)
    assert server.stop() == 0
    assert "Traceback" not in server.read_log(), server.read_log()


def test_cancel_stops_within_a_generation_and_returns_best(server, ros_node):
    feedback = []
    goal = _goal("bio_reach", population=12, nodes=11,
                 settings={"max_generations": 200, "n_sqp": 3, "i_max": 500,
                           "final_iterations": 10})
    client, handle = _send(ros_node, goal, feedback)
    assert handle.accepted
    wait_for(lambda: len(feedback) >= 2, timeout=240, message="two feedback messages")
    # a goal sent meanwhile is aborted at once with the reason, not queued: queued goals
    # would each hold an executor thread (five of them left the server deaf, cancels too)
    for _ in range(5):
        _, other = _send(ros_node, _goal("schaffer_f6"))
        late = ros_node.wait_for_future(ros_node.in_spin_thread(other.get_result_async),
                                        timeout=30)
        assert late.status == 6 and "busy: the optimizer is running goal bio_reach" \
            in late.result.message, late.result.message      # 6: STATUS_ABORTED
    n_before = len(feedback)
    cancel = ros_node.wait_for_future(ros_node.in_spin_thread(handle.cancel_goal_async),
                                      timeout=30)
    assert len(cancel.goals_canceling) == 1
    out = ros_node.wait_for_future(ros_node.in_spin_thread(handle.get_result_async),
                                   timeout=240)
    res = out.result
    assert out.status == 5   # GoalStatus.STATUS_CANCELED
    # the best so far is returned; success says whether it meets its constraints (a
    # cancelled run's best point need not)
    assert "cancelled" in res.message
    assert res.generations < 200
    assert len(feedback) <= n_before + 2
    assert math.isfinite(res.final_time) and len(res.trajectory.points) > 0


BAD_GOALS = [
    (_goal("tripod"), "unknown problem 'tripod'"),
    (_goal("", problem_yaml="model: [unclosed"), "bad problem YAML"),
    (_goal(population=1), "ga.population: must be >= 2, got 1"),
    (_goal(nodes=1), "nodes: must be >= 2"),
    (_goal("", problem_yaml="name: rev\nmodel: planar_manipulator\n"
                            "controls: {lower: 5, upper: -5}\n"
                            "terminal: {kind: end_effector, target: [0, 0.65]}\n"),
     "lower (5) must be below upper (-5)"),
]


def test_goals_it_cannot_run_are_aborted_with_the_reason(server, ros_node):
    for goal, reason in BAD_GOALS:
        _, handle = _send(ros_node, goal)
        out = ros_node.wait_for_future(ros_node.in_spin_thread(handle.get_result_async),
                                       timeout=120)
        assert out.status == 6, reason   # GoalStatus.STATUS_ABORTED
        assert not out.result.success and reason in out.result.message
    # and the server still serves
    _, handle = _send(ros_node, _goal(settings={"max_generations": 1, "n_sqp": 1,
                                                "final_iterations": 2}))
    ok = ros_node.wait_for_future(ros_node.in_spin_thread(handle.get_result_async), timeout=300)
    assert ok.status == 4, ok.result.message    # GoalStatus.STATUS_SUCCEEDED
    assert server.is_running()
