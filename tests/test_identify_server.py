"""The identification action server, started as its installed executable: trials generated
by a known criterion (the planar arm's forward solution at known weights, written as trial
bags by arm_mocap's writer) are sent as a goal; the weights come back within 0.1 (L1) of
the generator's, with feedback per outer iteration, a report and a bag that records the
identification, and leave-one-trial-out predictions of every trial. Bad goals are aborted
with the reason and the server keeps serving."""
import numpy as np
import pytest
from rclpy.action import ActionClient

from arm_interfaces.action import IdentifyCriterion
from arm_records import topics as names

CRITERIA = ["final_time", "effort", "torque_change"]
TRUE = np.array([0.5, 0.3, 0.2])


def _spec():
    """planar_min_time to a posture, its joints bounded (one motion per criterion, not one
    per number of turns of the elbow)."""
    from arm_optimizer.definitions import builtin_spec

    spec = builtin_spec("planar_min_time")
    spec["x0"] = [0.0, 0.0, 0.0, 0.0]
    spec["terminal"] = {"kind": "end_effector", "target_posture": [1.2, 0.6],
                        "weight": 1000.0, "rest": "joints"}
    spec["path_constraints"] = [{"coordinate": "q1", "lower": -0.5, "upper": 2.0},
                                {"coordinate": "q2", "lower": -2.5, "upper": 2.5}]
    return spec


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """Three trials of the criterion at TRUE (ground truth: the generator's weights)."""
    from arm_compare import synthetic as syn
    from arm_optimizer.identification import CriterionMotion

    motion = CriterionMotion(_spec(), CRITERIA, TRUE, steps_per_interval=2)
    r = motion(np.zeros(2), np.array([1.2, 0.6]))
    d = tmp_path_factory.mktemp("identify_trials")
    rng = np.random.default_rng(5)
    bags = []
    for k in range(3):
        noise = np.radians(0.1) * rng.standard_normal(2)

        def angles(tau, noise=noise):
            tau = np.asarray(tau, float)
            q = np.column_stack([np.interp(tau, r.tau, r.q[:, j]) for j in range(2)])
            return q + noise * np.sin(np.pi * tau)[:, None]
        bags.append(syn.write_observed_bag(d, f"gen_{k}", performance_time=r.final_time,
                                           angles=angles, emg=False, pre=0.3))
    return bags, r


def _send(ros_node, goal, feedback):
    client = ActionClient(ros_node.node, IdentifyCriterion, names.IDENTIFY_ACTION)
    assert client.wait_for_server(timeout_sec=30), "identify action server not available"
    fut = ros_node.in_spin_thread(lambda: client.send_goal_async(
        goal, feedback_callback=lambda msg: feedback.append(msg.feedback)))
    handle = ros_node.wait_for_future(fut, timeout=30)
    assert handle.accepted
    return ros_node.wait_for_future(ros_node.in_spin_thread(handle.get_result_async),
                                    timeout=600).result


def test_identify_server_recovers_known_weights(start_node, ros_node, tmp_path, generated):
    bags, truth = generated
    node = start_node("arm_compare", "identify_server",
                      ros_args=["-p", f"output_dir:={tmp_path / 'results'}"])
    node.wait_for_output("identify server ready", timeout=60)
    # a bad goal first: aborted with the reason, the server keeps serving
    import yaml

    bad = IdentifyCriterion.Goal(problem="planar_min_time",
                                 observed_bags=[str(tmp_path / "missing")])
    res = _send(ros_node, bad, [])
    assert not res.success and "no such bag" in res.message
    feedback = []
    goal = IdentifyCriterion.Goal(problem_yaml=yaml.safe_dump(_spec()),
                                  observed_bags=[str(b) for b in bags], criteria=CRITERIA,
                                  steps_per_interval=2, output_dir=str(tmp_path / "ident"),
                                  movement="whole",   # the bags' movements: rest to rest
                                  leave_one_out=True)
    res = _send(ros_node, goal, feedback)
    assert res.success, res.message
    assert list(res.criteria) == CRITERIA
    err = np.abs(np.array(res.weights) - TRUE).sum()
    assert err <= 0.1, (list(res.weights), TRUE)
    assert max(res.rms_deg) <= 1.0 and list(res.joint_names) == ["q1", "q2"]
    assert abs(res.duration - truth.final_time) / truth.final_time <= 0.02
    outer = [f for f in feedback if f.phase != "held-out"]
    assert outer and outer[-1].evaluations > 0
    assert {f.phase for f in outer} <= {"pattern", "gauss-newton"}
    assert [f.phase for f in feedback].count("held-out") == 3     # one per fold, as it ends
    from pathlib import Path

    report = Path(res.report_path).read_text()
    assert "identified criterion" in report and "final_time" in report
    # the bag: the identified prediction (/optimizer/*) and the identification's summary
    from arm_records.bagio import read_bag
    from arm_records.identification import IdentificationSummary

    topics = read_bag(res.bag_path).by_topic()
    assert topics[names.OPTIMIZER_TRAJECTORY][1]        # the identified motion
    text = topics[names.IDENTIFY_RESULT][1][0][1].data
    summary = IdentificationSummary.from_yaml(text)
    assert summary.weights == pytest.approx(list(res.weights))
    # leave-one-trial-out: each trial predicted, from its own start and end, by the weights
    # of the other two (started from their optima and their motions, never its own)
    assert [h["trial"] for h in summary.held_out] == ["gen_0", "gen_1", "gen_2"]
    for h in summary.held_out:
        assert h["solved"] and max(h["rms_deg"].values()) <= 1.0, h
        assert abs(h["duration"] / h["observed_duration"] - 1) <= 0.02, h
        assert np.abs(np.array(h["weights"]) - TRUE).sum() <= 0.15, h
    assert node.is_running()
