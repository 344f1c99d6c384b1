"""The optimizer's result bag (recording.write_result_bag), read back with rosbags."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from arm_optimizer.recording import FEEDBACK_FIELDS, write_result_bag
from arm_records import topics
from arm_records.prediction import PredictionSummary
from arm_records.stamps import stamp_ns


def _result(final_time=0.4637, samples=21):
    tau = np.linspace(0.0, 1.0, samples)
    x = np.column_stack([np.sin(tau), tau ** 2, np.cos(tau), 2 * tau])
    u = np.column_stack([tau, 1 - tau])
    history = [{"generation": g, "best_cost": 1.0 / (g + 1), "elapsed": 0.25 * g}
               for g in range(4)]
    return SimpleNamespace(evaluation=SimpleNamespace(tau=tau, final_time=final_time, x=x,
                                                      u=u),
                           history=history,
                           summary=PredictionSummary(problem="bio_reach", task=1).to_dict)


def _read(bag):
    out = {}
    with AnyReader([bag]) as reader:
        for c, t, raw in reader.messages():
            out.setdefault(c.topic, []).append((t, reader.deserialize(raw, c.msgtype)))
    return out


def test_result_bag_stamps_are_exact_integer_ns_on_a_wall_clock(tmp_path):
    start = 1_797_000_000_123_456_789          # a 2026 clock: float seconds lose ~200 ns
    res = _result()
    bag = write_result_bag(tmp_path / "prediction", res, ["q1", "q2"], ["u1", "u2"],
                           t_start_ns=start)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "prediction.mcap"]
    assert [p.name for p in tmp_path.iterdir()] == ["prediction"]     # nothing temporary
    msgs = _read(bag)
    assert set(msgs) == set(topics.OPTIMIZER_TOPICS)
    traj = msgs[topics.OPTIMIZER_TRAJECTORY]
    expect = [start + int(round(t * 1e9)) for t in res.evaluation.tau * 0.4637]
    assert [t for t, _ in traj] == expect
    assert [stamp_ns(m.header.stamp) for _, m in traj] == expect
    assert [t for t, _ in msgs[topics.OPTIMIZER_CONTROLS]] == expect
    fb = msgs[topics.OPTIMIZER_FEEDBACK]
    # before the motion, 1 ms apart (the bag is the motion plus 5 ms), elapsed in the row
    assert [t for t, _ in fb] == [start - 1_000_000 * (4 - g) for g in range(4)]
    assert [t for t, _ in msgs[topics.OPTIMIZER_RESULT]] == [start - 5_000_000]
    assert [float(m.data[7]) for _, m in fb] == [0.0, 0.25, 0.5, 0.75]
    assert fb[0][1].layout.dim[1].label == "field:" + ",".join(FEEDBACK_FIELDS)
    assert msgs[topics.OPTIMIZER_CONTROLS][0][1].layout.dim[1].label == "control:u1,u2"
    np.testing.assert_array_equal(traj[-1][1].position, res.evaluation.x[-1, :2])


def test_existing_target_is_refused_and_a_failed_write_leaves_nothing(tmp_path):
    res = _result()
    bag = write_result_bag(tmp_path / "a", res, ["q1", "q2"], ["u1", "u2"])
    before = (bag / "a.mcap").read_bytes()
    with pytest.raises(FileExistsError, match="exists"):
        write_result_bag(tmp_path / "a", res, ["q1", "q2"], ["u1", "u2"])
    assert (bag / "a.mcap").read_bytes() == before          # nothing already written lost
    broken = _result()
    broken.evaluation.x = broken.evaluation.x[:5]           # fewer states than samples
    with pytest.raises(IndexError):
        write_result_bag(tmp_path / "b", broken, ["q1", "q2"], ["u1", "u2"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]


def test_default_time_base_is_the_trial_bags():
    from arm_records.stamps import MOTION_ORIGIN_NS
    from arm_optimizer.recording import result_records
    recs = result_records(_result(), ["q1", "q2"], ["u1", "u2"])
    traj = [t for topic, t, _ in recs if topic == topics.OPTIMIZER_TRAJECTORY]
    assert traj[0] == MOTION_ORIGIN_NS == 1_000_000_000
    assert recs[0][1] == MOTION_ORIGIN_NS - 5_000_000 and all(t > 0 for _, t, _ in recs)
    # many generations: the lead stays within the first second, in order
    res = _result()
    res.history = [{"generation": g, "elapsed": 0.1 * g} for g in range(5000)]
    recs = result_records(res, ["q1", "q2"], ["u1", "u2"])
    fb = [t for topic, t, _ in recs if topic == topics.OPTIMIZER_FEEDBACK]
    assert fb == sorted(fb) and len(set(fb)) == 5000 and 0 < recs[0][1] < fb[0]
