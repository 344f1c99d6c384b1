"""The synthetic subject and session: protocol, formats, determinism, ground truth."""
import json
from collections import Counter

import numpy as np
import yaml

from arm_mocap.io import read_recording
from arm_mocap.protocol import EMG_CHANNELS, TABLE_5_1, TASKS
from arm_mocap.reconstruction.planar import best_plane
from arm_mocap.synth import generate_session

from mocap_testutil import session, written_session


def test_mocap_synth_session_follows_the_protocol():
    s = session(1)
    kinds = Counter(t.kind for t in s.trials)
    assert kinds == {"calibration": 1, "task": 45, "end_calibration": 1}
    assert s.trials[0].kind == "calibration" and s.trials[-1].kind == "end_calibration"
    assert Counter(s.order) == {k: 5 for k in TASKS}
    assert s.order != TABLE_5_1                                   # drawn from the seed
    assert [t.task for t in s.task_trials] == s.order
    for t in s.trials:
        assert t.observed.shape[1:] == (18, 3) and t.emg.shape == (t.n_frames * 30, 8)
    cal = s.trials[0]
    assert np.isfinite(cal.observed).all()                       # all markers in view
    hidden = sum(np.isnan(t.observed).any(axis=2).sum() for t in s.task_trials)
    assert hidden > 1000                                          # occlusions in the tasks
    # the order of Table 5.1 on request
    assert generate_session(7, order="thesis").order == TABLE_5_1

    d = written_session(1)
    names = sorted(p.name for p in d.iterdir())
    assert "c#001.cal" in names and "o#001.cal" in names and "o#001.0mg" in names
    assert "c#045.tsk" in names and "o#045.tsk" in names and "c#001.end" in names
    assert len([n for n in names if n.startswith("c#")]) == 47
    rec = read_recording(d / "c#004.tsk")
    assert rec.rate == 80.0 and rec.markers.shape == s.trial("trial_004").observed.shape
    assert rec.header.description == f"task {s.order[3]} trial " \
        f"{s.trial('trial_004').repetition}"
    emg = read_recording(d / "o#004.tsk")
    assert emg.rate == 2400.0 and emg.analog.shape == (rec.n_frames * 30, 8)
    np.testing.assert_allclose(emg.analog, s.trial("trial_004").emg.astype("f4"))
    tl = yaml.safe_load((d / "trial_list.yaml").read_text())
    assert [tl["trials"][i] for i in range(1, 46)] == s.order
    truth = json.loads((d / "truth.json").read_text())
    assert truth["seed"] == 1 and truth["emg_channels"] == EMG_CHANNELS
    assert len(truth["trials"]) == 47
    t4 = next(t for t in truth["trials"] if t["name"] == "trial_004")
    assert t4["timing"]["onset_s"] == s.trial("trial_004").motion.onset
    assert t4["timing"]["onset_s"] < t4["timing"]["threshold_start_s"] < \
        t4["timing"]["threshold_end_s"] < t4["timing"]["offset_s"]
    assert len(t4["joint_centres_mm"]["elbow"]) == rec.n_frames
    summary = yaml.safe_load((d / "truth.yaml").read_text())
    assert "joint_centres_mm" not in summary["trials"][1]
    assert summary["subject"]["segment_lengths"]["humerus"] > 250


def test_mocap_synth_is_deterministic_per_seed(tmp_path):
    a = generate_session(11, tasks=[1, 6], trials_per_task=2)
    b = generate_session(11, tasks=[1, 6], trials_per_task=2)
    c = generate_session(12, tasks=[1, 6], trials_per_task=2)
    for ta, tb in zip(a.trials, b.trials):
        np.testing.assert_array_equal(ta.observed, tb.observed)
        np.testing.assert_array_equal(ta.emg, tb.emg)
    assert not np.array_equal(np.nan_to_num(a.trials[1].observed),
                              np.nan_to_num(c.trials[1].observed))


def test_mocap_synth_soft_tissue_artefact_is_worst_on_the_humerus():
    """Figure 5.5: the inter-marker distances of the humerus (13-12) vary most."""
    s = session(1)

    def sd(m1, m2):
        d = np.concatenate([np.linalg.norm(t.observed[:, m1 - 1] - t.observed[:, m2 - 1], axis=1)
                            for t in s.task_trials])
        return np.nanstd(d)

    humerus = sd(13, 12)
    others = [sd(10, 5), sd(5, 4), sd(16, 14), sd(1, 3), sd(18, 17)]
    assert humerus > 2.0
    assert humerus > 1.5 * max(others), (humerus, others)


def test_mocap_synth_planar_truth_is_the_plane_of_the_true_rotations():
    """The generator's plane normal for planar tasks agrees with section 5.8.1's best plane
    of the noise-free humerus and forearm rotations, and q1 starts hanging (~ -pi/2)."""
    s = session(2)
    planar = [t for t in s.task_trials if t.planar is not None]
    assert {t.task for t in planar} == {1, 2, 7}
    for t in planar:
        bp = best_plane([t.pose.G["humerus"], t.pose.G["forearm"]])
        assert np.degrees(np.arccos(min(1.0, abs(bp.normal @ t.plane_normal)))) < 2.5
        if t.task in (1, 7):
            assert abs(t.planar[0, 0] + np.pi / 2) < np.radians(15)    # arm down
            assert t.planar[-1, 0] > np.radians(55)                    # reached up
            assert t.planar[:, 1].max() > np.radians(40)               # elbow flexed midway


def test_mocap_synth_emg_follows_the_motion():
    s = session(1)
    i = EMG_CHANNELS.index("deltoid_anterior")
    peaks = {}
    for task in (1, 7):
        t = next(t for t in s.task_trials if t.task == task)
        act = t.activation
        a, b = int(t.timing.onset * s.rate), int(np.ceil(t.timing.offset * s.rate))
        peaks[task] = act[a:b + 1, i].max()
        assert peaks[task] > 2.0 * act[:10, i].mean()          # rises with the reach
        assert act[-5:, i].mean() < peaks[task]
        assert act.max() <= 1.0 and act.min() >= 0.03
        # the raw signal's power follows the activation (gain x activation x carrier)
        raw = t.emg[:, i] - s.amplifier.offset[i]
        power = np.sqrt(np.mean(raw.reshape(-1, 30) ** 2, axis=1))
        assert np.corrcoef(power, act[:, i])[0, 1] > 0.6
    assert peaks[7] > peaks[1]                                     # the 5 kg load
    rest = next(x for x in s.trials if x.kind == "calibration")
    assert rest.activation[:, i].max() < peaks[1]


def test_mocap_synth_counter_movement_reverses_the_shoulder():
    """The reach and the lift pull the humerus back before it swings forward (section
    5.8.2), more so in the loaded lift: the generator's true q1 falls below its value at
    the movement's onset before it rises, in every trial of tasks 1 and 7."""
    s = session(1)
    dips = {1: [], 7: []}
    for tr in s.task_trials:
        if tr.task not in dips:
            continue
        t = np.arange(len(tr.planar)) / s.rate
        q1 = tr.planar[:, 0]
        onset = int(np.searchsorted(t, tr.motion.onset))
        peak = int(np.argmax(q1))
        dips[tr.task].append(np.degrees(q1[onset] - q1[onset:peak].min()))
    for task, d in dips.items():
        # by more than arm_compare's counter-movement amplitude (0.5 deg): a reversal the
        # comparison can see, not noise
        assert len(d) == 5 and min(d) >= 0.5, (task, d)
    assert np.mean(dips[7]) > np.mean(dips[1])
