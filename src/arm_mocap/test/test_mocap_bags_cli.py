"""Bags (rosbag2 v9, MCAP) of converted sessions and recordings, read back with rosbags'
AnyReader and with the mcap library; the session summary; the arm-mocap command line;
interrupted conversions."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from arm_records.session import SessionSummary
from rosbags.highlevel import AnyReader

from arm_mocap.bags import (ANGLES_TOPIC, EMG_ENV_TOPIC, EMG_RAW_TOPIC, MARKERS_TOPIC,
                            PLANAR_TOPIC, SESSION_TOPIC, bag_info, open_bag_messages,
                            write_trial_bag)
from arm_mocap.convert import convert
from arm_mocap.errors import MocapError, MocapFormatWarning
from arm_mocap.io import read_ndi
from arm_mocap.protocol import EMG_CHANNELS, MARKER_LABELS

from mocap_testutil import C3D, OPTOTRAK, converted, processed, session, written_session

TOPICS = {SESSION_TOPIC, MARKERS_TOPIC, PLANAR_TOPIC, ANGLES_TOPIC, EMG_RAW_TOPIC, EMG_ENV_TOPIC}


def _read(bag):
    out = {}
    with AnyReader([Path(bag)]) as r:
        for c, t, raw in r.messages():
            out.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype)))
    return out


def test_mocap_convert_writes_one_decodable_bag_per_trial():
    summary, bags, out = converted(1)
    res = processed(1)
    assert len(bags) == 47 and (out / "session.yaml").is_file()
    assert (out / "task_stats.npz").is_file()
    assert sorted(b.name for b in bags) == sorted(t.name for t in res.trials)
    assert not list(out.glob(".partial-*"))
    d = written_session(1)
    s = session(1)
    entries = {t["name"]: t for t in summary["trials"]}
    for bag in bags[:3] + bags[-2:]:
        tr = res.trial(bag.name)
        # the session's one time base (issue 10): the calibration's first frame at 1 s,
        # every trial as many seconds later as the generator's clock recorded it
        truth = s.trial(tr.file_id)
        first = 1.0 + (truth.start_time - s.trials[0].start_time).total_seconds()
        assert entries[bag.name]["first_stamp"] == first
        msgs = _read(bag)
        assert set(msgs) == TOPICS
        F = tr.n_frames
        for topic in TOPICS - {SESSION_TOPIC}:
            assert len(msgs[topic]) == F
        # frame k at first_stamp + k / 80 s, the session message 1 ms before
        times = np.array([t for t, _ in msgs[MARKERS_TOPIC]])
        first_ns = int(round(first * 1e9))
        np.testing.assert_array_equal(times, first_ns + np.round(np.arange(F) * 12.5e6))
        assert msgs[SESSION_TOPIC][0][0] == first_ns - 1_000_000
        js = [m for _, m in msgs[PLANAR_TOPIC]]
        assert list(js[0].name) == ["q1", "q2"] and js[0].header.frame_id == "best_plane"
        stamps = np.array([m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in js])
        np.testing.assert_array_equal(stamps, times)
        np.testing.assert_array_equal(np.array([m.position for m in js]), tr.kin.planar)
        np.testing.assert_array_equal(np.array([m.velocity for m in js]), tr.kin.planar_velocity)
        ang = [m for _, m in msgs[ANGLES_TOPIC]]
        assert list(ang[0].name) == tr.kin.angle_names and len(ang[0].name) == 15
        # markers in metres, NaN where hidden, labelled in the layout
        mk = [m for _, m in msgs[MARKERS_TOPIC]]
        dims = mk[0].layout.dim
        assert dims[0].label == "marker:" + ",".join(MARKER_LABELS) and dims[0].size == 18
        assert dims[1].label == "xyz" and dims[0].stride == 54 and dims[1].stride == 3
        ndi = read_ndi(d / Path(tr.source).name).markers
        got = np.array([m.data for m in mk]).reshape(F, 18, 3)
        np.testing.assert_array_equal(np.isnan(got), np.isnan(ndi))
        np.testing.assert_allclose(got[np.isfinite(got)], ndi[np.isfinite(ndi)] * 1e-3,
                                   rtol=1e-15)
        # EMG: 30 samples x 8 channels per marker frame
        raw = [m for _, m in msgs[EMG_RAW_TOPIC]]
        assert raw[0].layout.dim[0].label == "sample" and raw[0].layout.dim[0].size == 30
        assert raw[0].layout.dim[1].label == "channel:" + ",".join(EMG_CHANNELS)
        emg = read_ndi(d / Path(tr.emg_source).name).analog
        np.testing.assert_array_equal(np.array([m.data for m in raw]).reshape(-1, 8), emg)
        env = [m for _, m in msgs[EMG_ENV_TOPIC]]
        np.testing.assert_array_equal(np.array([m.data for m in env]).reshape(-1, 8),
                                      tr.emg_envelope)
        assert msgs[SESSION_TOPIC][0][1].data == (out / "session.yaml").read_text()


def test_mocap_bags_decode_with_the_mcap_library():
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    _, bags, _ = converted(1)
    bag = next(b for b in bags if b.name.startswith("trial_"))
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1
    counts, first = {}, {}
    with open(files[0], "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            first.setdefault(channel.topic, (message, msg))
    info = bag_info(bag)
    assert counts == {k: v["count"] for k, v in info["topics"].items()}
    js = first[PLANAR_TOPIC][1]
    assert list(js.name) == ["q1", "q2"] and len(js.position) == 2
    assert first[MARKERS_TOPIC][1].layout.dim[0].size == 18
    entry = next(t for t in converted(1)[0]["trials"] if t["name"] == bag.name)
    assert first[SESSION_TOPIC][0].log_time == round(entry["first_stamp"] * 1e9) - 1_000_000


def test_mocap_session_summary():
    summary, _, out = converted(1)
    s = session(1)
    text = (out / "session.yaml").read_text()
    on_disk = yaml.safe_load(text)
    assert on_disk["format"] == "arm_mocap.session/1" and on_disk["stamp_offset"] == 1.0
    # the file is the record (arm_records.session), read back to the same text
    record = SessionSummary.from_yaml(text, source="session.yaml")
    assert record.to_dict() == on_disk and record.to_yaml() == text
    assert len(record.trials) == 47 and record.trial(trial_name="trial_001_task1").task == 1
    assert on_disk["units"]["length"] == "m"
    assert set(on_disk["joint_centres"]) == {"sternoclavicular", "shoulder", "elbow", "wrist"}
    for seg, true in s.subject.lengths.items():
        assert abs(on_disk["segment_lengths"][seg] - true * 1e-3) < 0.01
    tasks = {t["name"]: t["task"] for t in on_disk["trials"] if t["kind"] == "task"}
    assert len(tasks) == 45
    for t in s.task_trials:
        name = f"trial_{t.number:03d}_task{t.task}"
        assert tasks[name] == t.task
        entry = next(x for x in on_disk["trials"] if x["name"] == name)
        assert abs(entry["movement"]["start_frame"] - 80.0 * t.timing.threshold_start) <= 3
        assert entry["movement"]["start_stamp"] == pytest.approx(
            entry["first_stamp"] + entry["movement"]["start_frame"] / 80.0)
    assert sorted(on_disk["tasks"][1]["trials"]) == sorted(
        n for n, k in tasks.items() if k == 1)
    assert on_disk["tasks"][1]["name"] == "vertical_reach"
    assert 0.5 < on_disk["tasks"][1]["mean_performance_time"] < 1.5
    st = np.load(out / "task_stats.npz")
    assert st["task1_emg_envelope_mean"].shape == (1000, 8)
    assert list(st["task1_planar_angles_labels"]) == ["q1", "q2"]


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "arm_mocap.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=240, **kw)


def test_mocap_cli_synth_convert_info(tmp_path):
    r = _cli("synth", "--seed", 1, "-o", tmp_path / "s")
    assert r.returncode == 0, r.stderr
    # the same seed in another process gives the same files
    assert (tmp_path / "s" / "c#007.tsk").read_bytes() == (
        written_session(1) / "c#007.tsk").read_bytes()
    assert json.loads((tmp_path / "s" / "truth.json").read_text())["seed"] == 1
    # convert only two trials of the session (its calibration is in the directory)
    r = _cli("convert", tmp_path / "s" / "c#003.tsk", tmp_path / "s" / "c#005.tsk",
             "-o", tmp_path / "b", "-q", "--sequences", "isb")
    assert r.returncode == 0, r.stderr
    bags = sorted(p.name for p in (tmp_path / "b").iterdir() if p.is_dir())
    assert len(bags) == 2 and bags[0].startswith("trial_003_task")
    r = _cli("info", tmp_path / "b" / bags[0], "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert set(info["topics"]) == TOPICS and info["storage"] == "mcap" and info["version"] == 9
    assert info["trial"]["number"] == 3 and info["custom_data"]["arm_mocap.trial"] == bags[0]
    assert info["layouts"][ANGLES_TOPIC]["names"][9] == "elbow_flexion"
    assert info["layouts"][PLANAR_TOPIC]["names"] == ["q1", "q2"]
    r = _cli("info", tmp_path / "b")
    assert r.returncode == 0 and r.stdout.count("/mocap/planar_angles") == 2


def test_mocap_cli_errors_are_one_line_and_exit_2(tmp_path):
    r = _cli("convert", tmp_path / "nothing", "-o", tmp_path / "o")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "nothing" in r.stderr and "no such" in r.stderr
    (tmp_path / "sess").mkdir()
    (tmp_path / "sess" / "c#001.tsk").write_bytes((written_session(1) / "c#001.tsk").read_bytes())
    r = _cli("convert", tmp_path / "sess", "-o", tmp_path / "o")
    assert r.returncode == 2 and "no calibration trial" in r.stderr
    r = _cli("info", tmp_path / "sess", "--json")
    assert r.returncode == 2 and "no rosbag2 bag" in r.stderr
    r = _cli("info", tmp_path / ("b" * 5000))          # stat itself fails (ENAMETOOLONG)
    assert r.returncode == 2 and "cannot look at the path" in r.stderr \
        and "characters): cannot" in r.stderr and "Traceback" not in r.stderr, r.stderr
    # never a silently dropped detection (the refusals of arm_records.values.fraction)
    for bad_fraction, why in (("nan", "must be a finite number"), ("-1", "must be > 0.0"),
                              ("1", "must be < 1.0"), ("inf", "must be a finite number")):
        r = _cli("convert", tmp_path / "sess", "-o", tmp_path / "o", "--threshold-fraction",
                 bad_fraction)
        assert r.returncode == 2 and f"--threshold-fraction: {why}" in r.stderr, \
            (bad_fraction, r.stderr)
    assert not (tmp_path / "o").exists()
    bad = tmp_path / "bad.n3d"
    bad.write_bytes(b"\x20" + b"\0" * 50)
    r = _cli("read", bad)
    assert r.returncode == 2 and "truncated header" in r.stderr and str(bad) in r.stderr
    r = _cli("read", C3D / "Optotrak.c3d", "--json")
    assert r.returncode == 0 and "warning" in r.stderr and "1149" in r.stderr
    assert json.loads(r.stdout)["frames"] == 29


def test_mocap_real_recordings_convert_to_bags(tmp_path):
    with pytest.warns(MocapFormatWarning, match="1149"):
        summary, bags = convert([C3D / "Vicon.c3d", C3D / "Optotrak.c3d",
                                 OPTOTRAK / "kinematics_racing_static.n3d"], tmp_path)
    names = {b.name for b in bags}
    assert names == {"Vicon_c3d", "Optotrak_c3d", "kinematics_racing_static_n3d"}
    vic = _read(tmp_path / "Vicon_c3d")
    assert set(vic) == {SESSION_TOPIC, MARKERS_TOPIC, EMG_RAW_TOPIC, EMG_ENV_TOPIC}
    assert len(vic[MARKERS_TOPIC]) == 580
    raw = vic[EMG_RAW_TOPIC][0][1]
    assert raw.layout.dim[0].size == 20 and raw.layout.dim[1].size == 38
    assert "Delt_ant.EMG1" in raw.layout.dim[1].label
    assert vic[EMG_ENV_TOPIC][0][1].layout.dim[1].size == 32
    dt = np.diff([t for t, _ in vic[MARKERS_TOPIC]])
    assert (dt == 10_000_000).all()                                # 100 Hz
    opt = next(t for t in summary["trials"] if t["name"] == "Optotrak_c3d")
    assert opt["frames"] == 29 and any("1149" in w for w in opt["warnings"])
    n3d = _read(tmp_path / "kinematics_racing_static_n3d")
    assert len(n3d[MARKERS_TOPIC]) == 700
    assert np.isnan(np.array([m.data for _, m in n3d[MARKERS_TOPIC]])).sum() == 17649


def test_mocap_failed_bag_write_leaves_no_half_bag(tmp_path):
    res = processed(1)
    tr = res.trials[1]
    with pytest.raises(RuntimeError, match="simulated failure"):
        write_trial_bag(tmp_path, tr, "x", _fail_after=100)
    assert not (tmp_path / tr.name).exists() and not list(tmp_path.iterdir())
    good = write_trial_bag(tmp_path, tr, "first")
    before = sorted((p.name, p.stat().st_size) for p in good.iterdir())
    with pytest.raises(RuntimeError):
        write_trial_bag(tmp_path, tr, "second", _fail_after=300)
    assert sorted((p.name, p.stat().st_size) for p in good.iterdir()) == before
    assert _read(good)[SESSION_TOPIC][0][1].data == "first"
    assert [p.name for p in tmp_path.iterdir()] == [tr.name]
    # chunk CRCs written, checked by `arm-mocap info` and by the reader of the player
    assert bag_info(good)["integrity"]["crc"] == "valid"
    mcap = good / f"{tr.name}.mcap"
    data = bytearray(mcap.read_bytes())
    data[data.find(b"first") + 2] ^= 0x10
    mcap.write_bytes(bytes(data))
    for read in (open_bag_messages, bag_info):
        with pytest.raises(MocapError, match="the bag is corrupt: .*fails its CRC"):
            read(good)


def test_mocap_killed_conversion_never_leaves_a_half_bag_under_the_final_name(tmp_path):
    src = written_session(2)
    out = tmp_path / "bags"
    proc = subprocess.Popen([sys.executable, "-m", "arm_mocap.cli", "convert", str(src), "-o",
                             str(out), "-q"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            done = [p for p in out.iterdir() if not p.name.startswith(".")] if out.exists() else []
            if len(done) >= 3:
                break
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(30)
    assert not (out / "session.yaml").exists()           # written last
    finals = [p for p in out.iterdir() if not p.name.startswith(".")]
    assert 3 <= len(finals) < 47
    for p in finals:
        info = bag_info(p)                                # complete and readable
        assert info["messages"] == sum(v["count"] for v in info["topics"].values()) > 100
        assert info["topics"][MARKERS_TOPIC]["count"] == info["trial"]["frames"]
    # the next conversion removes the leftovers
    convert([src / "c#001.tsk"], out)
    assert not list(out.glob(".partial-*"))


def test_mocap_a_directory_of_recordings_converts_each(tmp_path):
    summary, bags = convert([OPTOTRAK], tmp_path)
    assert sorted(b.name for b in bags) == [
        "kinematics_racing_probing_acromion_R_n3d", "kinematics_racing_static_c3d",
        "kinematics_racing_static_n3d", "kinematics_sample_optotrak_n3d"]
    info = bag_info(tmp_path / "kinematics_racing_static_c3d")
    assert info["topics"][MARKERS_TOPIC]["count"] == 700
    assert info["layouts"][MARKERS_TOPIC][0]["label"].startswith("marker:Probe1,Probe2")
    assert info["trial"]["rate"] == pytest.approx(69.9, abs=1e-4)
    with pytest.raises(Exception, match="neither a session"):
        convert([tmp_path / "kinematics_racing_static_c3d"], tmp_path / "o")


def test_mocap_session_in_the_thesis_full_naming_converts(tmp_path):
    """Table B.3 in full (issue 10): ``c#.cal``, ``c#rom.tsk`` (a range-of-motion trial,
    no task), ``c#001.tsk``.., ``c#.end``, ``o#.0mg``. The functional trial is converted and
    enters the joint-centre fit, never a task's statistics; the joint centres are as good as
    the numbered session's (bench/mocap_accuracy.py measures both)."""
    from arm_mocap.synth import generate_session, write_session

    s = generate_session(1, naming="thesis")
    d = tmp_path / "session"
    write_session(s, d)
    names = {p.name for p in d.iterdir()}
    assert {"c#.cal", "o#.cal", "c#rom.tsk", "o#rom.tsk", "c#.end", "o#.0mg",
            "c#001.tsk", "c#045.tsk"} <= names
    summary, bags = convert([d], tmp_path / "bags")
    record = SessionSummary.from_dict(summary)
    by_name = {t.name: t for t in record.trials}
    assert len(bags) == 48 and {"calibration", "functional_rom", "end_calibration"} <= \
        set(by_name)
    rom = by_name["functional_rom"]
    assert rom.kind == "functional" and rom.task is None and rom.movement is None
    assert rom.marker_file == "c#rom.tsk" and rom.emg_file == "o#rom.tsk"
    assert all("functional_rom" not in t["trials"] for t in summary["tasks"].values())
    assert sum(len(t["trials"]) for t in summary["tasks"].values()) == 45
    assert summary["emg_offset"]["source"] == "o#.0mg"
    # the joint centres against the generator's truth, as the numbered session's
    res_rom = bag_info(tmp_path / "bags" / "functional_rom")
    assert res_rom["trial"]["kind"] == "functional" and res_rom["integrity"]["crc"] == "valid"
    numbered = processed(1)
    from arm_mocap.session import process_session
    thesis = process_session(d)
    for res, sess in ((numbered, session(1)), (thesis, s)):
        truth = {t.name: t for t in sess.trials}
        errs = []
        for tr in res.trials:
            for j, p in tr.kin.joint_positions.items():
                e = np.linalg.norm(p - truth[tr.file_id].pose.joints[j], axis=1)
                errs.append(e[np.isfinite(e)])
        res.rms = float(np.sqrt(np.mean(np.concatenate(errs) ** 2)))
    assert thesis.rms < 10.0 and thesis.rms <= 1.05 * numbered.rms, (thesis.rms, numbered.rms)


def test_mocap_odau_alone_and_an_explicit_pair_of_another_labs_files(tmp_path):
    """Issue 10: an ODAU (analog) file alone converts (EMG only, no markers topic); a marker
    and an analog file of another lab's naming, paired on the command line, become one
    recording, the 1000 Hz analog resampled to the 80 Hz marker frames (13 per frame),
    which the summary entry states."""
    from scipy.signal import resample_poly

    from arm_mocap.io import write_ndi

    d = written_session(1)
    lone = tmp_path / "emg_only"
    lone.mkdir()
    for name in ("o#004.tsk", "o#001.0mg"):
        (lone / name).write_bytes((d / name).read_bytes())
    r = _cli("convert", lone, "-o", tmp_path / "b1", "-q")
    assert r.returncode == 0, r.stderr
    info = bag_info(tmp_path / "b1" / "trial_004")
    assert set(info["topics"]) == {SESSION_TOPIC, EMG_RAW_TOPIC, EMG_ENV_TOPIC}
    assert info["trial"].get("marker_file") is None and info["trial"]["emg_file"] == "o#004.tsk"
    assert (info["trial"]["emg_rate"], info["trial"]["emg_per_frame"]) == (2400.0, 30)
    rec = read_ndi(d / "o#004.tsk")
    raw = np.vstack([m.data for m in _messages(tmp_path / "b1" / "trial_004",
                                               EMG_RAW_TOPIC)]).reshape(-1, 8)
    np.testing.assert_allclose(raw[:rec.analog.shape[0]], rec.analog, rtol=0, atol=0)
    # another lab's pair: names of its own, analog at 1000 Hz
    other = tmp_path / "other_lab"
    other.mkdir()
    (other / "S01_reach_markers.n3d").write_bytes((d / "c#004.tsk").read_bytes())
    write_ndi(other / "S01_reach_emg.odau", resample_poly(rec.analog, 5, 12, axis=0), 1000.0,
              kind="analog")
    r = _cli("convert", "--markers", other / "S01_reach_markers.n3d", "--analog",
             other / "S01_reach_emg.odau", "-o", tmp_path / "b2", "-q")
    assert r.returncode == 0, r.stderr
    info = bag_info(tmp_path / "b2" / "S01_reach_markers_n3d")
    t = info["trial"]
    assert (t["emg_rate"], t["emg_per_frame"], t["emg_resampled"]["from_rate"]) == \
        (1040.0, 13, 1000.0)
    assert info["layouts"][EMG_RAW_TOPIC][0] == {"label": "sample", "size": 13,
                                                 "stride": 104}
    assert info["topics"][MARKERS_TOPIC]["count"] == info["topics"][EMG_RAW_TOPIC]["count"]
    r = _cli("convert", "--markers", other / "S01_reach_markers.n3d", "-o", tmp_path / "b3")
    assert r.returncode == 2 and "pair files one to one" in r.stderr
    assert not (tmp_path / "b3").exists()


def _messages(bag, topic):
    from arm_records.bagio import read_bag
    return [m for t, (typ, msgs) in read_bag(bag).by_topic().items() if t == topic
            for _, m in msgs]


def test_mocap_trials_share_one_session_clock():
    """The rule of session.place_on_session_clock: header date/times keep the trials' order
    and spacing from stamp_offset; a trial without one, or whose time would overlap the one
    before, starts at the first whole second 1 s after the previous trial's last frame."""
    from arm_mocap.session import TrialResult, place_on_session_clock

    def trial(name, recorded, frames=81):
        return TrialResult(name=name, kind="recording", source=name, rate=80.0,
                           markers=np.zeros((frames, 0, 3)), labels=[], recorded=recorded)

    trials = [trial("a", "07/11/98 09:30:00"), trial("b", "07/11/98 09:35:00"),
              trial("c", ""),                                  # no header time
              trial("d", "07/11/98 09:35:01"),                 # overlaps b and c
              trial("e", "08/11/98 09:30:00")]                 # the next day
    warnings = place_on_session_clock(trials, stamp_offset=1.0)
    assert [t.stamp_offset for t in trials] == [1.0, 301.0, 303.0, 305.0, 86401.0]
    assert len(warnings) == 1 and "d: its header time" in warnings[0]
    ends = [t.stamp_offset + (t.n_frames - 1) / t.rate for t in trials]
    assert all(b.stamp_offset >= e + 1.0 for e, b in zip(ends, trials[1:]))   # no overlap
