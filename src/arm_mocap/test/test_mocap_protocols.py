"""Marker protocols as data (issue 10): the built-in thesis18 is today's reconstruction, a
user's own protocol file works the same way, bad protocol files are refused naming file,
line and item before anything is written."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from arm_mocap.convert import convert
from arm_mocap.errors import MocapError
from arm_mocap.io import read_ndi, write_ndi
from arm_mocap.protocol import JOINTS, SEGMENTS
from arm_mocap.protocols import ProtocolError, load_protocol
from arm_mocap.session import process_c3d_recordings, process_session

from mocap_testutil import processed, written_session

THESIS18 = load_protocol("thesis18").source


def _protocol_text(name="thesis18"):
    from importlib.resources import files
    return (files("arm_mocap.protocols") / f"{name}.yaml").read_text()


def _refused(tmp_path, text, edit, needle, named):
    """``text`` with ``edit`` made, written to tmp_path/bad.yaml: load_protocol refuses it
    with ``named``, naming the file and the line of ``needle``. Returns the file."""
    assert edit[0] in text
    text = text.replace(edit[0], edit[1])
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ProtocolError, match=named) as ei:
        load_protocol(bad)
    assert f"{bad}, line {_line_of(text, needle)}" in str(ei.value)
    return bad


def _session_with_markers(tmp_path, change):
    """Synthetic session 1 copied to ``tmp_path/session`` with every 3D file's markers
    (F, 18, 3) replaced by ``change(markers)``."""
    d = tmp_path / "session"
    d.mkdir()
    for p in written_session(1).iterdir():
        if p.name.startswith("c#"):
            rec = read_ndi(p)
            write_ndi(d / p.name, change(rec.markers), rec.rate, kind="3d", header=rec.header)
        else:
            (d / p.name).write_bytes(p.read_bytes())
    return d


def test_thesis18_is_the_thesis_protocol():
    p = load_protocol("thesis18")
    assert p.segments == SEGMENTS and p.hand_marker == 1
    assert [(j.name, j.proximal, j.distal) for j in p.joints] == \
        [(j.name, j.proximal, j.distal) for j in JOINTS]
    assert processed(1).protocol.name == "thesis18"


def test_a_users_own_protocol_with_another_marker_numbering(tmp_path):
    """The same session with its markers stored in another order (another lab's numbering),
    converted with a protocol file that says so: the same joint centres and angles."""
    rng = np.random.default_rng(5)
    perm = rng.permutation(18)                 # new item j holds the thesis's marker perm[j]+1
    d = _session_with_markers(tmp_path, lambda X: X[:, perm])
    index = {int(m) + 1: j + 1 for j, m in enumerate(perm)}     # thesis number -> new item
    text = _protocol_text()
    for m in range(18, 0, -1):                 # relabel M1.. as the other lab's names
        text = text.replace(f"M{m}: {{index: {m},", f"L{m}: {{index: {index[m]},")
        text = text.replace(f"M{m}", f"L{m}")
    text = text.replace("name: thesis18", "name: other_lab")
    proto = tmp_path / "other_lab.yaml"
    proto.write_text(text)
    mine, ref = process_session(d, protocol=str(proto)), processed(1)
    assert mine.protocol.name == "other_lab" and mine.protocol.hand_marker == index[1]
    for a, b in zip(mine.trials, ref.trials):
        assert a.name == b.name
        for j in b.kin.joint_positions:
            np.testing.assert_allclose(a.kin.joint_positions[j], b.kin.joint_positions[j],
                                       atol=1e-9, equal_nan=True)
        np.testing.assert_allclose(a.kin.planar, b.kin.planar, atol=1e-12, equal_nan=True)
        assert (a.movement is None) == (b.movement is None)
        if a.movement is not None:
            assert (a.movement.start, a.movement.end) == (b.movement.start, b.movement.end)
    summary, _ = convert([d], tmp_path / "bags", protocol=str(proto))
    assert summary["protocol"] == {"name": "other_lab", "file": str(proto)}
    assert summary["markers"][index[1] - 1] == "L1"


def _line_of(text, needle):
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


@pytest.mark.parametrize("edit, needle, named", [
    (("  hand: {frame: thesis, markers: [M1, M3, M2]}",
      "  hand: {frame: thesis, markers: [M1, M3, M99]}"), "  hand: ",
     "segments hand markers: marker 'M99' is not in the protocol's markers"),
    (("  hand: {frame: thesis, markers: [M1, M3, M2]}",
      "  hand: {frame: thesis, markers: [M1, M3]}"), "  hand: ",
     "has 2 marker\\(s\\); a segment frame needs three or more"),
    (("elbow: {between: [humerus, forearm]", "elbow: {between: [humerus, femur]"),
     "  elbow: ", "unknown segment 'femur'"),
    (("elbow: {between: [humerus, forearm]", "elbow: {between: [clavicle, forearm]"),
     "  elbow: ", "joins clavicle and forearm, which are not neighbours in the chain"),
    (("  hand: {frame: thesis, markers: [M1, M3, M2]}",
      "  hand: {frame: thesis, markers: [M1, M3, M10]}"), "  hand: ",
     "marker M10 is also on segment forearm"),
    (("format: arm_mocap.protocol/1", "format: arm_mocap.protocol/9"), "format:",
     "format must be 'arm_mocap.protocol/1'"),
    (("  M7: {index: 7,", "  M7: {index: 3,"), "  M7: ", "index 3 is also marker M3's"),
    (("  M7: {index: 7,", "  M7: {index: 1000000000,"), "  M7: ", "index must be a marker "
     "number 1 ... 32767"),
    (("wrist: {between: [forearm, hand]", "wrist: {between: [forearm, [hand, 2]]"),
     "  wrist: ", "unknown segment \\['hand', 2\\]"),             # found by bench/fuzz.py
])
def test_bad_protocol_files_are_refused_naming_file_line_and_item(tmp_path, edit, needle,
                                                                   named):
    bad = _refused(tmp_path, _protocol_text(), edit, needle, named)
    out = tmp_path / "out"
    with pytest.raises(ProtocolError):
        convert([written_session(1)], out, protocol=str(bad))
    assert not out.exists()                     # nothing written


def test_collinear_frame_markers_are_named_with_the_protocol_line(tmp_path):
    """Markers that cannot make a frame show in the calibration trial: the error names the
    segment and its line in the protocol; nothing is written."""
    def collinear(X):
        X = X.copy()
        X[:, 0] = 0.5 * (X[:, 2] + X[:, 1])          # marker 1 between 3 and 2: collinear
        return X
    d = _session_with_markers(tmp_path, collinear)
    text = _protocol_text()
    out = tmp_path / "out"
    with pytest.raises(MocapError, match="segment hand: frame markers \\[1, 3, 2\\] are "
                                         "collinear") as ei:
        convert([d], out)
    assert f"line {_line_of(text, '  hand: ')})" in str(ei.value)
    assert not out.exists()


def test_unknown_builtin_or_missing_file():
    with pytest.raises(ProtocolError, match="no such protocol file.*thesis18"):
        load_protocol("vicon99")
    with pytest.raises(ProtocolError, match="not YAML"):
        load_protocol(__file__)


def test_landmark_joint_centres(tmp_path):
    """Joint method landmarks: the elbow between the epicondyle markers (11, 12), the wrist
    between the styloid markers (4-7). Checked against the generator's own landmark
    midpoints (its markers without noise): the centre is fixed in the segment frames from
    the calibration trial, so soft-tissue artefact on the humerus markers is what remains.
    (Against the true joint centres it is off by the markers' placement, 5-10 mm on this
    subject: the functional fit of thesis18 is the better method for these markers.)"""
    from arm_mocap.synth import generate_session
    text = _protocol_text()
    text = text.replace("elbow: {between: [humerus, forearm], method: functional}",
                        "elbow: {between: [humerus, forearm], method: landmarks, "
                        "markers: [M11, M12]}")
    text = text.replace("wrist: {between: [forearm, hand], method: functional}",
                        "wrist: {between: [forearm, hand], method: landmarks, "
                        "markers: [M4, M5, M6, M7]}")
    proto = tmp_path / "landmarks.yaml"
    proto.write_text(text)
    res = process_session(written_session(1), protocol=str(proto))
    assert res.model.joints["elbow"].method == "landmarks"
    assert res.model.joints["shoulder"].method == "functional"
    truth = {t.name: t for t in generate_session(1).trials}
    for joint, markers, limit in (("elbow", [11, 12], 6.0), ("wrist", [4, 5, 6, 7], 3.0)):
        err = np.concatenate([np.linalg.norm(
            tr.kin.joint_positions[joint]
            - truth[tr.file_id].pose.markers[:, [m - 1 for m in markers]].mean(axis=1), axis=1)
            for tr in res.trials])
        assert np.sqrt(np.nanmean(err ** 2)) < limit, (joint, np.sqrt(np.nanmean(err ** 2)))
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("markers: [M11, M12]", "markers: [M11, M77]"))
    with pytest.raises(ProtocolError, match="joints elbow markers: marker 'M77'"):
        load_protocol(bad)


def test_vicon_c3d_converts_with_the_builtin_protocol(tmp_path):
    """Issue 10: another lab's C3D recording (Vicon.c3d, 51 labelled markers, 38 analog
    channels) is reconstructed with vicon_upper into the same topics as an NDI session, the
    summary with joint centres and residuals. Plausibility against what the reconstruction
    did not produce (bench/vicon_plausibility.py draws it): the elbow flexion of the
    reconstructed joint centres follows the raw markers' acromion-epicondyle-styloid angle,
    the angles are continuous, the lengths adult."""
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "bench"))
    from vicon_plausibility import VICON, evaluate

    r = evaluate(VICON)
    assert r["corr"] > 0.99 and abs(r["offset"]) < 15.0 and r["isb_corr"] > 0.98
    assert max(r["isb_jumps"].values()) < 10.0       # (the thesis's sternum angles gimbal)
    assert 0.0 <= np.nanmin(r["model"]) and np.nanmax(r["model"]) <= 160.0
    assert 25 <= r["lengths"]["humerus"] <= 38 and 20 <= r["lengths"]["forearm"] <= 32
    assert min(r["defined"].values()) > 0.95
    summary, bags = convert([VICON], tmp_path / "bags", protocol="vicon_upper")
    from arm_mocap.bags import bag_info
    info = bag_info(bags[0])
    assert {"/mocap/markers", "/mocap/planar_angles", "/mocap/joint_angles",
            "/mocap/emg/raw", "/mocap/emg/envelope", "/mocap/session"} == set(info["topics"])
    assert info["layouts"]["/mocap/emg/envelope"][1]["size"] == 16     # the surface EMG
    assert info["layouts"]["/mocap/emg/envelope"][1]["label"].startswith(
        "channel:Delt_ant.EMG1,Delt_med.EMG2")
    assert summary["protocol"]["name"] == "vicon_upper"
    jc = summary["joint_centres"]
    assert jc["elbow"]["method"] == "landmarks" and jc["shoulder"]["method"] == "functional"
    assert all(0 < jc[j]["residual_rms"] < 0.03 for j in jc)            # metres
    # ISB angles (Wu et al. frames from the landmarks, the lab turned Y up): plausible
    flex = r["isb_flexion"]
    assert 0.0 <= np.nanmin(flex) and np.nanmax(flex) <= 160.0
    lo, hi = r["isb_ranges"]["thorax_flexion"]
    assert -30.0 < lo < hi < 45.0                          # an upright, seated subject
    assert set(r["res"].model.alignment) >= {"sternum", "humerus", "forearm"}
    # an NDI protocol for a C3D file, or a C3D protocol for an NDI session: refused
    with pytest.raises(MocapError, match="reconstructs C3D recordings"):
        convert([written_session(1)], tmp_path / "x", protocol="vicon_upper")
    assert not (tmp_path / "x").exists()


def test_synthetic_c3d_session_against_truth(tmp_path):
    """Issue 10: the synthetic subject written as C3D (technical markers and ISB landmarks)
    goes through `arm-mocap convert *.c3d --protocol thesis18_isb --static ...`; against the
    generator's truth: functional GH centre within 15 mm, the landmark elbow and wrist
    within 5 mm, the planar angles and the ISB elbow flexion within 3 deg RMS in every
    trial (bench/mocap_accuracy.py --runs c3d_isb measures several seeds)."""
    import subprocess
    import sys

    from arm_mocap.synth import generate_session

    d = tmp_path / "c3d"
    r = subprocess.run([sys.executable, "-m", "arm_mocap.cli", "synth", "--seed", "2", "-o",
                        str(d), "--format", "c3d"], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    files = sorted(d.glob("*.c3d"))
    assert len(files) == 47
    r = subprocess.run([sys.executable, "-m", "arm_mocap.cli", "convert", *map(str, files),
                        "--protocol", "thesis18_isb", "--static",
                        str(d / "calibration_001.c3d"), "-o", str(tmp_path / "bags"), "-q"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    res = process_c3d_recordings(files, "thesis18_isb", static=d / "calibration_001.c3d")
    truth = {t.name: t for t in generate_session(2).trials}
    for joint, limit in (("shoulder", 15.0), ("elbow", 5.0), ("wrist", 5.0)):
        err = np.concatenate([np.linalg.norm(tr.kin.joint_positions[joint]
                                             - truth[tr.file_id].pose.joints[joint], axis=1)
                              for tr in res.trials])
        assert np.sqrt(np.nanmean(err ** 2)) < limit, (joint, np.sqrt(np.nanmean(err ** 2)))
    for tr in res.trials:
        t = truth[tr.file_id]
        if t.planar is not None:
            rms = np.sqrt(np.nanmean(np.degrees(tr.kin.planar - t.planar) ** 2, axis=0))
            assert (rms < 3.0).all(), (tr.name, rms)
    # ISB elbow flexion (Wu et al. 2005 frames from the landmarks) against the ISB flexion of
    # the generator's own landmarks (arm_mocap.synth.c3d.isb_elbow_flexion)
    from arm_mocap.synth.c3d import isb_elbow_flexion
    res = process_c3d_recordings(files, "thesis18_isb", static=d / "calibration_001.c3d",
                                 sequences="isb")
    for tr in res.trials:
        i = tr.kin.angle_names.index("elbow_flexion")
        err = np.degrees(tr.kin.angles[:, i] - isb_elbow_flexion(truth[tr.file_id]))
        assert np.sqrt(np.nanmean(err ** 2)) < 3.0, (tr.name, np.sqrt(np.nanmean(err ** 2)))
    summary = yaml.safe_load((tmp_path / "bags" / "session.yaml").read_text())
    assert summary["protocol"]["name"] == "thesis18_isb" and len(summary["trials"]) == 47
    assert summary["joint_centres"]["elbow"]["method"] == "landmarks"


def test_functional_joint_centre_from_chosen_trials(tmp_path):
    """A functional joint fitted over named trials only (here the range-of-motion trial of a
    session in the thesis's full naming): still within 15 mm of the true GH centre; a trial
    the session does not have is refused naming the joint's protocol line."""
    from arm_mocap.synth import generate_session, write_session

    s = generate_session(1, naming="thesis")
    d = tmp_path / "session"
    write_session(s, d)
    text = _protocol_text().replace(
        "shoulder: {between: [clavicle, humerus], method: functional}",
        "shoulder: {between: [clavicle, humerus], method: functional, "
        "trials: [functional_rom]}")
    proto = tmp_path / "rom_only.yaml"
    proto.write_text(text)
    res = process_session(d, protocol=str(proto))
    assert res.model.joints["shoulder"].frames == next(
        t.n_frames for t in res.trials if t.name == "functional_rom")
    truth = {t.name: t for t in s.trials}
    err = np.concatenate([np.linalg.norm(tr.kin.joint_positions["shoulder"]
                                         - truth[tr.file_id].pose.joints["shoulder"], axis=1)
                          for tr in res.trials])
    assert np.sqrt(np.nanmean(err ** 2)) < 15.0
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("trials: [functional_rom]", "trials: [warmup]"))
    with pytest.raises(MocapError, match="joint shoulder: none of its trials warmup") as ei:
        process_session(d, protocol=str(bad))
    assert f"line {_line_of(text, '  shoulder: ')})" in str(ei.value)


@pytest.mark.parametrize("name, edit, needle, named", [
    # a list where a name belongs (found by structured mutation, bench/fuzz.py)
    ("vicon_upper", ("laboratory: {forward: -X, up: +Z}", "laboratory: {forward: [1], up: +Z}"),
     "laboratory:", "laboratory forward: must be one of \\+X, -X"),
    ("vicon_upper_meskers", ("regression: meskers1998", "regression: [1]"), "regression:",
     "joints shoulder regression: must be one of meskers1998, got \\[1\\]"),
    ("vicon_upper_meskers", ("method: regression", "method: {a: 1}"), "method:",
     "joints shoulder method: must be one of functional"),
])
def test_a_list_where_a_name_belongs_is_refused_naming_the_item(tmp_path, name, edit, needle,
                                                                named):
    _refused(tmp_path, _protocol_text(name), edit, needle, named)


def test_an_extends_name_too_long_for_a_path_is_refused(tmp_path):
    """Found by bench/fuzz.py --target protocol: an OSError from the file system."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: " + "x" * 300 + "\n")
    with pytest.raises(ProtocolError, match="not a protocol file name"):
        load_protocol(bad)
