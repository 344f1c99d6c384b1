"""Drift test: arm_compare reads the bags the other packages write, as they write them
(no re-implemented layout): a session converted by arm_mocap (its own synthetic subject,
its own writer) and a result bag written by arm_optimizer's recorder."""
import numpy as np
import pytest
import yaml

from arm_compare import bags as bagio
from arm_compare import compare_bags
from arm_compare import synthetic as syn


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    from arm_mocap.convert import convert
    from arm_mocap.synth import generate_session, write_session
    d = tmp_path_factory.mktemp("drift")
    write_session(generate_session(4), d / "session")
    summary, bags = convert([d / "session"], d / "bags")
    return summary, bags, d


def test_compare_reads_arm_mocap_bags_and_the_optimizer_recorder(converted, tmp_path):
    summary, bags, d = converted
    session = yaml.safe_load((d / "bags" / "session.yaml").read_text())
    task1 = [t for t in session["trials"] if t.get("task") == 1]
    assert len(task1) == 5
    for entry in task1:
        obs = bagio.read_observed(d / "bags" / entry["bag"])
        # what arm_mocap wrote, read as arm_mocap wrote it: the movement of its summary
        assert obs.task == 1 and obs.joint_names == ["q1", "q2"]
        mv = entry["movement"]
        assert obs.start == pytest.approx(mv["start_stamp"], abs=1e-9)
        assert obs.end == pytest.approx(mv["end_stamp"], abs=1e-9)
        assert obs.emg_channels and len(obs.emg_channels) == len(session["emg_channels"])
        assert np.isfinite(obs.q).all()
    pred = syn.write_predicted_bag(tmp_path / "pred", final_time=0.5, problem="bio_reach")
    p = bagio.read_predicted(pred)
    assert p.task == 1 and p.problem == "bio_reach" and p.final_time == pytest.approx(0.5)
    res = compare_bags(pred, [d / "bags" / e["bag"] for e in task1], tmp_path / "cmp",
                       figures=False)
    times = [e["movement"]["performance_time"] for e in task1]
    assert res.metrics["performance_time"]["observed_mean"] == pytest.approx(np.mean(times),
                                                                             rel=1e-9)
