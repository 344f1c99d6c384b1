"""compare_bags end to end on constructed bags: exact numbers, bad input with clear errors,
tolerant reading, the comparison bag (MarkerArray, /tf, MotionComparison) and the CLI."""
import json
import math
import zlib

import numpy as np
import pytest
from compare_cases import OFFSETS, T_OBS, f

from arm_compare import bags as bagio
from arm_compare import compare_bags
from arm_compare import synthetic as syn
from arm_compare.cli import main as cli_main
from arm_compare.errors import CompareError


def test_prediction_equal_to_observed_mean(exact, tmp_path):
    r = compare_bags(exact["equal"], exact["observed"], tmp_path / "out", figures=False)
    m = r.metrics
    assert m["task"] == 1 and m["task_name"] == "vertical_reach"
    for name in ("q1", "q2"):
        j = m["joints"][name]
        assert j["rms_error"] < 1e-9 and j["max_error"] < 1e-9
        assert j["correlation"] == pytest.approx(1.0, abs=1e-9)
        assert j["fraction_in_band"] == 1.0
    assert m["performance_time"]["ratio"] == pytest.approx(1.0, abs=1e-9)
    assert m["performance_time"]["observed_mean"] == pytest.approx(T_OBS, abs=1e-9)
    cm = m["counter_movement"]
    assert cm["predicted"]["present"] and cm["observed_present"]
    assert cm["predicted"]["amplitude"] == pytest.approx(0.08, abs=1e-9)
    assert cm["observed_amplitude_mean"] == pytest.approx(0.08, abs=1e-9)
    assert cm["predicted"]["time"] == pytest.approx(0.12, abs=1e-9)
    assert cm["observed_time_mean"] == pytest.approx(0.12, abs=1e-9)
    assert abs(cm["amplitude_difference"]) < 1e-9 and abs(cm["time_difference"]) < 1e-9


def test_known_offset(exact, tmp_path):
    m = compare_bags(exact["offset"], exact["observed"], tmp_path / "out", figures=False,
                     write_bag=False).metrics
    q1, q2 = m["joints"]["q1"], m["joints"]["q2"]
    assert q1["rms_error"] == pytest.approx(0.1, abs=1e-9)
    assert q1["max_error"] == pytest.approx(0.1, abs=1e-9)
    assert q1["mean_error"] == pytest.approx(0.1, abs=1e-9)
    assert q1["correlation"] == pytest.approx(1.0, abs=1e-9)
    # the band is +/- OFFSETS * sqrt(2) (sample SD of two trials): 0.0707 < 0.1 on q1
    assert OFFSETS[0] * math.sqrt(2) < 0.1
    assert q1["fraction_in_band"] == 0.0
    assert q2["rms_error"] < 1e-9 and q2["fraction_in_band"] == 1.0


def test_time_scaling(exact, tmp_path):
    m = compare_bags(exact["fast"], exact["observed"], tmp_path / "out", figures=False,
                     write_bag=False).metrics
    assert m["performance_time"]["ratio"] == pytest.approx(0.5, abs=1e-9)
    assert m["performance_time"]["predicted"] == pytest.approx(T_OBS / 2)
    for j in m["joints"].values():
        assert j["rms_error"] < 1e-9


def test_emg_timing_against_known_shift(bagdir, tmp_path):
    # trials whose EMG bursts come 0.05 later than EMG_BURSTS; controls shaped as the bursts
    obs = [syn.write_observed_bag(bagdir / "emg_shift", f"t{i}", performance_time=T_OBS,
                                  angles=f, emg_shift=0.05) for i in range(2)]

    def controls(tau):
        cols = []
        for ch in ("deltoid_anterior", "biceps_brachii", "brachioradialis", "triceps_brachii",
                   "teres_major"):
            c, w, a = syn.EMG_BURSTS[ch]
            cols.append(a * np.exp(-0.5 * ((tau - c) / w) ** 2))
        return np.column_stack(cols)
    pred = syn.write_predicted_bag(bagdir / "pred_emg", final_time=T_OBS, angles=f,
                                   controls=controls)
    m = compare_bags(pred, obs, tmp_path / "out", figures=False, write_bag=False).metrics
    acts = m["emg"]["actuators"]
    assert m["emg"]["mapping"]["u2"] == "biceps_brachii"
    for a in ("u1", "u2", "u4"):
        e = acts[a]
        assert e["trials"] == 2
        assert e["peak_difference"] == pytest.approx(-0.05, abs=2e-3), a
        assert e["xcorr_lag"] == pytest.approx(-0.05, abs=4e-3), a
        assert e["xcorr_peak"] > 0.95 and e["xcorr_peak"] >= e["correlation"]
    # the onset of a burst sits at the same place on its shape: differences -0.05 too
    assert acts["u4"]["onset_difference"] == pytest.approx(-0.05, abs=5e-3)


def test_bad_input_different_tasks(exact, tmp_path):
    with pytest.raises(CompareError) as ei:
        compare_bags(exact["lift"], exact["observed"], tmp_path / "o")
    msg = str(ei.value)
    assert "different tasks" in msg and "task 7" in msg and "task 1" in msg
    assert "task1_trial_a" in msg or "task1_trial_b" in msg
    with pytest.raises(CompareError, match="different tasks"):
        compare_bags(exact["equal"], [exact["observed"][0], exact["observed7"][0]],
                     tmp_path / "o")
    # a prediction of the lift against the lift trials is fine
    r = compare_bags(exact["lift"], exact["observed7"], tmp_path / "ok", figures=False,
                     write_bag=False)
    assert r.metrics["task"] == 7


def test_bad_input_missing_topics(exact, bagdir, tmp_path):
    no_angles = syn.write_observed_bag(bagdir / "bad", "no_angles", with_angles=False)
    with pytest.raises(CompareError) as ei:
        compare_bags(exact["equal"], [no_angles], tmp_path / "o")
    assert str(no_angles) in str(ei.value) and "/mocap/planar_angles" in str(ei.value)
    no_session = syn.write_observed_bag(bagdir / "bad", "no_session", with_session=False)
    with pytest.raises(CompareError, match="/mocap/session"):
        compare_bags(exact["equal"], [no_session], tmp_path / "o")
    # bags swapped: each error says what the bag looks like
    with pytest.raises(CompareError, match="looks like an observed"):
        compare_bags(exact["observed"][0], [exact["observed"][1]], tmp_path / "o")
    with pytest.raises(CompareError, match="looks like an optimizer result"):
        compare_bags(exact["equal"], [exact["offset"]], tmp_path / "o")
    with pytest.raises(CompareError, match="no such predicted bag"):
        compare_bags(tmp_path / "nothing", exact["observed"], tmp_path / "o")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CompareError, match="holds no bags"):
        compare_bags(exact["equal"], [tmp_path / "empty"], tmp_path / "o")
    # paths the system cannot look at (found by bench/fuzz.py --target requests): a name
    # longer than NAME_MAX is an OSError on stat, now an error naming the path
    long = tmp_path / ("a" * 4096)
    with pytest.raises(CompareError, match=r"characters\): cannot look at the path"):
        compare_bags(long, exact["observed"], tmp_path / "o")
    with pytest.raises(CompareError, match="cannot look at the path"):
        compare_bags(exact["equal"], [long], tmp_path / "o")
    with pytest.raises(CompareError, match="cannot create the output folder"):
        compare_bags(exact["equal"], exact["observed"], long)
    # one trial twice (found by bench/fuzz.py --target requests: 100000 copies of one bag
    # kept the compare node busy for minutes) and more inputs than any session holds
    with pytest.raises(CompareError, match="given more than once"):
        compare_bags(exact["equal"], [exact["observed"][0]] * 2, tmp_path / "o")
    with pytest.raises(CompareError, match="at most 1000"):
        compare_bags(exact["equal"], [exact["observed"][0]] * 1001, tmp_path / "o")
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(CompareError, match="exists and is not a folder"):
        compare_bags(exact["equal"], exact["observed"], tmp_path / "a_file")


def test_bad_input_corrupt_bags_are_refused_by_their_crcs(exact, bagdir, tmp_path):
    import shutil
    for kind, bag in (("observed", exact["observed"][0]), ("predicted", exact["equal"])):
        copy = bagdir / "corrupt" / f"{kind}_{bag.name}"
        shutil.copytree(bag, copy)
        mcap = copy / f"{bag.name}.mcap"
        (copy / f"{copy.name}.mcap").unlink(missing_ok=True)
        data = bytearray(mcap.read_bytes())
        data[len(data) // 2] ^= 0x01                     # one bit, inside a chunk
        mcap.write_bytes(bytes(data))
        args = ([exact["equal"], [copy]] if kind == "observed" else [copy, exact["observed"]])
        with pytest.raises(CompareError, match=f"the {kind} bag is corrupt: .*CRC"):
            compare_bags(*args, tmp_path / f"o_{kind}")


def test_bad_input_calibration_trial_and_output_onto_a_file(exact, bagdir, tmp_path):
    """A calibration trial has no task and no movement: refused (it used to be compared,
    with a warning); an output path that is a file is refused before anything is
    written."""
    cal = syn.write_observed_bag(bagdir / "bad", "calibration_000", session_trials=[
        syn.trial_entry("calibration_000", 200, kind="calibration")])
    with pytest.raises(CompareError, match="calibration_000 is a calibration trial") as ei:
        compare_bags(exact["equal"], [cal], tmp_path / "o")
    assert str(cal) in str(ei.value)
    target = tmp_path / "report.txt"
    target.write_text("keep me")
    with pytest.raises(CompareError, match="exists and is not a folder"):
        compare_bags(exact["equal"], exact["observed"], target)
    assert target.read_text() == "keep me"


def test_bad_input_joint_names(exact, bagdir, tmp_path):
    other = syn.write_observed_bag(bagdir / "bad", "other_joints",
                                   joint_names=("shoulder", "elbow"))
    with pytest.raises(CompareError) as ei:
        compare_bags(exact["equal"], [other], tmp_path / "o")
    assert "joint names do not match" in str(ei.value)
    assert "shoulder" in str(ei.value) and str(other) in str(ei.value)


def test_tolerant_reading(exact, bagdir, tmp_path):
    # no movement in the session: detected from the angles, with a warning; no EMG: warning
    t = syn.write_observed_bag(bagdir / "tolerant", "no_movement", performance_time=T_OBS,
                               angles=f, movement_in_session=False, emg=False)
    tr = bagio.read_observed(t)
    assert tr.movement_source == "detected"
    # 5 % of the peak angular speed: the slow ends of the movement are cut a little
    assert tr.start == pytest.approx(1.4, abs=0.03) and tr.end == pytest.approx(2.65, abs=0.08)
    r = compare_bags(exact["equal"], [t], tmp_path / "o", figures=False, write_bag=False)
    assert any("detected" in w for w in r.metrics["warnings"])
    assert any("EMG" in w for w in r.metrics["warnings"])
    assert r.metrics["joints"]["q1"]["rms_error"] < 0.2
    # a session listing several trials: found by the bag's custom data / name
    n = int(round((0.8 + T_OBS) * 80)) + 1
    entries = [syn.trial_entry(name, n, pre=0.3, performance_time=T_OBS) for name in "xy"]
    entries.append(syn.trial_entry("listed", n, pre=0.4, performance_time=T_OBS))
    t2 = syn.write_observed_bag(bagdir / "tolerant", "listed", performance_time=T_OBS,
                                angles=f, session_trials=entries)
    tr2 = bagio.read_observed(t2)
    assert tr2.start == pytest.approx(1.4) and tr2.end == pytest.approx(1.4 + T_OBS)


@pytest.mark.parametrize("text, named", [
    ("[1, 2]", "expected a mapping"),
    ("format: other/9\ncreated_by: x\nstamp_offset: 1.0\n", "format 'other/9'"),
    ("format: arm_mocap.session/1\ncreated_by: x\nstamp_offset: 1.0\ntrials:\n"
     "- {name: listed, kind: task, rate: 80.0, first_stamp: 1.0, last_stamp: 3.0}\n",
     "TrialEntry.frames: is missing"),
    ("format: arm_mocap.session/1\ncreated_by: x\nstamp_offset: 1.0\ntrials:\n"
     "- {name: listed, kind: task, frames: 10, rate: 80.0, first_stamp: 1.0, "
     "last_stamp: 3.0, movement: {start_stamp: 1.4, end_stamp: 2.65}}\n",
     "Movement.start_frame: is missing"),
    ("format: arm_mocap.session/1\ncreated_by: x\nstamp_offset: 1.0\nsegment_length: 3\n",
     "unknown field.*segment_length"),
    ("format: arm_mocap.session/1\ncreated_by: x\nstamp_offset: .nan\n",
     "stamp_offset: must be finite"),
    ("{{{", "not YAML"),
])
def test_bad_input_session_summary_is_refused_naming_the_field(bagdir, tmp_path, text,
                                                                named):
    """A session summary that is not the record (partial entries, foreign keys, another
    format) is refused with the field named; it used to be read through fallbacks."""
    bag = syn.write_observed_bag(bagdir / "bad_session", f"s{zlib.crc32(text.encode())}")
    syn.replace_session(bag, text)
    with pytest.raises(CompareError, match=named) as ei:
        bagio.read_observed(bag)
    assert str(bag) in str(ei.value) and "/mocap/session" in str(ei.value)


def test_comparison_bag_for_foxglove(exact, tmp_path):
    r = compare_bags(exact["offset"], exact["observed"], tmp_path / "out", figures=False)
    bag = r.bag_path
    assert (bag / "metadata.yaml").is_file() and (bag / "comparison_bag.mcap").is_file()
    from rosbags.highlevel import AnyReader
    ts = bagio.typestore()
    with AnyReader([bag], default_typestore=ts) as reader:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        assert topics["/compare/predicted/arm"][0] == "visualization_msgs/msg/MarkerArray"
        assert topics["/compare/observed/arm"][0] == "visualization_msgs/msg/MarkerArray"
        assert topics["/tf"][0] == "tf2_msgs/msg/TFMessage"
        assert topics["/tf_static"][1] == 1
        n = topics["/tf"][1]
        assert n == int(round(T_OBS * 60)) + 1
        res = None
        last_tf = None
        for c, _, raw in reader.messages(connections=reader.connections):
            if c.topic == "/compare/result":
                res = reader.deserialize(raw, c.msgtype)
            if c.topic == "/tf":
                last_tf = reader.deserialize(raw, c.msgtype)
            if c.topic == "/compare/predicted/arm":
                arm = reader.deserialize(raw, c.msgtype)
    assert res is not None and list(res.joint_names) == ["q1", "q2"]
    assert res.rms_error[0] == pytest.approx(0.1, abs=1e-9)
    assert res.task == 1 and res.time_ratio == pytest.approx(1.0)
    assert json.loads(res.metrics_json)["task"] == 1
    # the last frame: the predicted humerus at the end angle f(1) + 0.1
    tf = {t.child_frame_id: t for t in last_tf.transforms}
    q_end = f(np.array([1.0]))[0] + np.array([0.1, 0.0])
    rz = tf["predicted/humerus"].transform.rotation
    assert 2 * math.atan2(rz.z, rz.w) == pytest.approx(q_end[0], abs=1e-9)
    assert tf["predicted/forearm"].transform.translation.x == pytest.approx(0.33)
    # the arm markers: shoulder, elbow, wrist on the link strip
    strip = arm.markers[0]
    assert strip.type == 4 and len(strip.points) == 3 and strip.header.frame_id == "motion_plane"
    wrist = bagio.planar_points(q_end, 0.33, 0.28)[2]
    assert strip.points[2].x == pytest.approx(wrist[0]) and strip.points[2].y == pytest.approx(
        wrist[1])
    # the mcap library reads it as well (what Foxglove uses)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(bag / "comparison_bag.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        got = {ch.topic for _, ch, _, _ in reader.iter_decoded_messages(
            topics=["/compare/result", "/compare/observed/arm"])}
    assert got == {"/compare/result", "/compare/observed/arm"}


def test_metrics_json_and_report(exact, tmp_path):
    r = compare_bags(exact["offset"], exact["observed"], tmp_path / "out", figures=False,
                     write_bag=False)
    data = json.loads(r.metrics_path.read_text())   # strict JSON: NaN became null
    assert data["joints"]["q1"]["rms_error"] == pytest.approx(0.1)
    text = r.report_path.read_text()
    assert "| q1 | 5.7 | 5.7 |" in text      # 0.1 rad in degrees
    assert "task 1 (vertical_reach)" in text


def test_cli(exact, tmp_path, capsys):
    rc = cli_main([str(exact["equal"]), str(exact["observed"][0].parent), "-o",
                   str(tmp_path / "cli"), "--json", "--no-figures", "--no-bag"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["performance_time"]["ratio"] == pytest.approx(1.0)
    assert len(out["observed"]["trials"]) == 2
    rc = cli_main([str(exact["lift"]), str(exact["observed"][0]), "-o", str(tmp_path / "bad")])
    err = capsys.readouterr().err
    assert rc == 2 and "different tasks" in err and "arm-compare: error" in err
