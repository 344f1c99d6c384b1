"""Readers and writers against the shared real recordings (../shared/data/README.md) and
against files that disagree with their own header."""
import struct
import warnings

import numpy as np
import pytest

from arm_mocap.errors import MocapFormatError, MocapFormatWarning
from arm_mocap.io import parse_name, read_c3d, read_ndi, read_recording, trial_filename
from arm_mocap.io.ndi import BAD_FLOAT, ndi_bytes, parse_ndi, write_ndi, write_recording

from mocap_testutil import C3D, OPTOTRAK

# ../shared/data/README.md: markers, frames, rate, missing values
NDI_SAMPLES = {
    "kinematics_sample_optotrak.n3d": (41, 140, 70.0, 4242),
    "kinematics_racing_probing_acromion_R.n3d": (41, 140, 70.0, 6),
    "kinematics_racing_static.n3d": (41, 700, 70.0, 17649),
}


@pytest.mark.parametrize("name", sorted(NDI_SAMPLES))
def test_mocap_shared_ndi_files_read_with_the_documented_counts(name):
    markers, frames, rate, missing = NDI_SAMPLES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error", MocapFormatWarning)   # these files agree with their header
        rec = read_ndi(OPTOTRAK / name)
    assert rec.kind == "3d"
    assert rec.markers.shape == (frames, markers, 3)
    assert rec.rate == rate
    assert rec.missing_count == missing
    assert rec.header.system_comment == "Data File" and rec.header.item_size == 12
    finite = rec.markers[np.isfinite(rec.markers)]
    assert np.abs(finite).max() < 1e4          # mm, nothing of BAD_FLOAT left


@pytest.mark.parametrize("name", sorted(NDI_SAMPLES))
def test_mocap_ndi_writer_round_trip_is_byte_exact(name, tmp_path):
    src = OPTOTRAK / name
    rec = read_ndi(src)
    out = write_recording(tmp_path / name, rec)
    assert out.read_bytes() == src.read_bytes()
    # and through the plain writer, from arrays and the header
    assert ndi_bytes(rec.data, header=rec.header) == src.read_bytes()


def test_mocap_ndi_writer_new_files_read_back(tmp_path):
    rng = np.random.default_rng(0)
    x = rng.normal(0, 300, (50, 18, 3))
    x[3, 4] = np.nan
    p = write_ndi(tmp_path / "c#001.tsk", x, 80.0, kind="3d", description="task 1 trial 1",
                  time="09:35:00", date="07/11/98")
    raw = p.read_bytes()
    assert len(raw) == 256 + 50 * 18 * 3 * 4
    assert raw[256 + (3 * 18 + 4) * 12: 256 + (3 * 18 + 4) * 12 + 4] == b"\xee\xee\xee\xee"
    back = read_recording(p)                     # c# -> 3D
    assert back.header.description == "task 1 trial 1" and back.rate == 80.0
    np.testing.assert_array_equal(np.isnan(back.markers), np.isnan(x))
    np.testing.assert_allclose(back.markers[np.isfinite(x)], x[np.isfinite(x)].astype("f4"))
    emg = rng.normal(0, 0.1, (1500, 8))
    q = write_ndi(tmp_path / "o#001.tsk", emg, 2400.0, kind="analog")
    a = read_recording(q)
    assert a.kind == "analog" and a.analog.shape == (1500, 8) and a.rate == 2400.0
    with pytest.raises(ValueError, match="below"):
        ndi_bytes(np.full((2, 1, 3), -5e28), 80.0)
    assert float(BAD_FLOAT) == pytest.approx(-3.697314e28, rel=1e-6)


def _blob(name="kinematics_sample_optotrak.n3d"):
    return bytearray((OPTOTRAK / name).read_bytes())


def test_mocap_ndi_rejects_files_that_disagree_with_their_header(tmp_path):
    blob = _blob()
    cases = {
        "truncated.n3d": (bytes(blob[:100]), "header", "truncated header"),
        "type.n3d": (bytes([12]) + bytes(blob[1:]), "file type", "is 12"),
        "itemsize.n3d": (bytes(blob[:197]) + struct.pack("<h", 16) + bytes(blob[199:]),
                         "item size", "is 16 bytes, but 3 float32 subitems make 12"),
        "noframe.n3d": (bytes(blob[:256 + 100]), "frames", "not one complete frame"),
        "rate.n3d": (bytes(blob[:9]) + struct.pack("<f", 0.0) + bytes(blob[13:]), "frequency",
                     "a positive rate"),
        "negative.n3d": (bytes(blob[:5]) + struct.pack("<i", -4) + bytes(blob[9:]), "frames",
                         "at least one complete frame"),
        # a header claiming no frames, with data after it, is no recording (it was
        # accepted, and convert failed later with an IndexError)
        "zero.n3d": (bytes(blob[:5]) + struct.pack("<i", 0) + bytes(blob[9:]), "frames",
                     "is 0; a recording has at least one complete frame"),
        "infrate.n3d": (bytes(blob[:9]) + struct.pack("<f", float("inf")) + bytes(blob[13:]),
                        "frequency", "a positive rate"),
    }
    for fname, (data, field, text) in cases.items():
        p = tmp_path / fname
        p.write_bytes(data)
        with pytest.raises(MocapFormatError) as exc:
            read_ndi(p)
        msg = str(exc.value)
        assert str(p) in msg and f"field {field!r}" in msg and text in msg, msg
    with pytest.raises(MocapFormatError, match="a 3D marker file has 3"):
        p = tmp_path / "c#009.tsk"
        write_ndi(p, np.zeros((10, 8)), 2400.0, kind="analog")
        read_recording(p)


def test_mocap_ndi_short_or_long_data_is_read_with_a_warning(tmp_path):
    blob = _blob()
    frame = 41 * 3 * 4
    short = tmp_path / "short.n3d"
    short.write_bytes(bytes(blob[:256 + 100 * frame + 7]))      # 100 frames and a bit
    with pytest.warns(MocapFormatWarning) as rec_w:
        rec = read_ndi(short)
    msg = str(rec_w[0].message)
    assert rec.n_frames == 100 and str(short) in msg and "field 'frames'" in msg
    assert "claims 140 frames" in msg and "7 bytes of a partial frame" in msg
    assert rec.warnings == [msg]
    full = read_ndi(OPTOTRAK / "kinematics_sample_optotrak.n3d")
    np.testing.assert_array_equal(np.nan_to_num(rec.data), np.nan_to_num(full.data[:100]))
    with pytest.raises(MocapFormatError, match="claims 140 frames"):
        read_ndi(short, strict=True)
    long = tmp_path / "long.n3d"
    long.write_bytes(bytes(blob) + b"\0" * frame)
    with pytest.warns(MocapFormatWarning, match="more bytes after them"):
        rec = read_ndi(long)
    assert rec.n_frames == 140


def test_mocap_lab_naming_scheme():
    n = parse_name("c#004.tsk")
    assert (n.prefix, n.number, n.kind, n.signal) == ("c", 4, "task", "markers")
    assert parse_name("O#001.0MG").kind == "background"
    assert parse_name("c#001.cal").kind == "calibration"
    assert parse_name("o#012.end").kind == "end_calibration"
    assert parse_name("c#001.end").signal == "markers"
    assert parse_name("c001.tsk") is None and parse_name("x#001.tsk") is None
    assert parse_name("c#001.dat") is None
    assert trial_filename("o", 7, "tsk") == "o#007.tsk"
    # Table B.3's '*' is any stem (issue 10): empty, a word, a number of any digits
    cal, rom = parse_name("c#.cal"), parse_name("C#ROM.tsk")
    assert (cal.kind, cal.number, cal.trial_id) == ("calibration", None, "calibration")
    assert (rom.kind, rom.number, rom.trial_id, rom.signal) == \
        ("functional", None, "functional_rom", "markers")
    assert parse_name("o#rom.tsk").key == rom.key != parse_name("c#rom.cal").key
    assert parse_name("o#1.tsk").key == parse_name("c#001.tsk").key == ("task", 1)
    assert parse_name("o#.0mg").kind == "background"
    assert parse_name("c#a.b.tsk") is None
    assert trial_filename("c", "rom", "tsk") == "c#rom.tsk"
    assert trial_filename("c", "", "cal") == "c#.cal"
    with pytest.raises(ValueError, match="no dot"):
        trial_filename("c", "a.b", "tsk")


def test_mocap_vicon_c3d_markers_and_38_analog_channels():
    with warnings.catch_warnings():
        warnings.simplefilter("error", MocapFormatWarning)
        rec = read_c3d(C3D / "Vicon.c3d")
    assert rec.markers.shape == (580, 51, 3) and rec.rate == 100.0
    assert rec.missing_marker_frames == 305
    assert rec.analog.shape == (11600, 38) and rec.analog_rate == 2000.0
    assert len(rec.analog_labels) == 38 and rec.analog_labels[6] == "Delt_ant.EMG1"
    assert {"Biceps.EMG4", "Triceps.EMG5", "Delt_med.EMG2", "Delt_post.EMG3"} <= set(
        rec.analog_labels)
    assert rec.analog_per_frame == 20
    assert rec.labels[15] == "Daphnee:XIPH" and rec.point_units == "mm"


def test_mocap_c3d_and_ndi_of_the_same_trial_agree():
    a = read_ndi(OPTOTRAK / "kinematics_racing_static.n3d").markers
    rec = read_c3d(OPTOTRAK / "kinematics_racing_static.c3d")
    b = rec.markers                                   # the C3D is in metres: read as mm
    assert rec.point_units == "m" and len(rec.labels) == 41 and rec.labels[0] == "Probe1"
    np.testing.assert_array_equal(np.isnan(a).any(axis=2), np.isnan(b).any(axis=2))
    assert rec.missing_marker_frames * 3 == 17649
    ok = np.isfinite(a) & np.isfinite(b)
    np.testing.assert_allclose(b[ok], a[ok], atol=1e-3)


def test_mocap_optotrak_c3d_is_the_header_data_mismatch_it_is():
    path = C3D / "Optotrak.c3d"
    with pytest.warns(MocapFormatWarning) as w:
        rec = read_c3d(path)
    msg = str(w[0].message)
    assert str(path) in msg and "field 'header last frame'" in msg
    assert "1149 frames" in msg and "holds 29 complete frames" in msg
    assert rec.header_frames == 1149 and rec.parameter_frames == 29
    assert rec.markers.shape == (29, 54, 3) and rec.rate == 30.0
    with pytest.raises(MocapFormatError, match="1149"):
        read_c3d(path, strict=True)


def test_mocap_truncated_and_broken_c3d(tmp_path):
    blob = (C3D / "Vicon.c3d").read_bytes()
    half = tmp_path / "half.c3d"
    half.write_bytes(blob[:len(blob) // 2])
    with pytest.warns(MocapFormatWarning) as w:
        rec = read_c3d(half)
    msg = str(w[0].message)
    assert "POINT:FRAMES" in msg and "580" in msg and str(half) in msg
    full = read_c3d(C3D / "Vicon.c3d")
    n = rec.n_frames
    assert 0 < n < 580
    np.testing.assert_array_equal(np.nan_to_num(rec.markers), np.nan_to_num(full.markers[:n]))
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"hello world" * 100)
    with pytest.raises(MocapFormatError) as exc:
        read_c3d(bad)
    assert str(bad) in str(exc.value)
    tiny = tmp_path / "tiny.c3d"
    tiny.write_bytes(blob[:100])
    with pytest.raises(MocapFormatError, match="truncated header"):
        read_c3d(tiny)


def test_mocap_parse_ndi_on_bytes_matches_file():
    blob = bytes(_blob("kinematics_racing_probing_acromion_R.n3d"))
    rec = parse_ndi(blob, source="probe")
    assert rec.missing_count == 6 and rec.path == "probe"


def test_mocap_c3d_with_an_infinite_rate_is_refused(tmp_path):
    """POINT:RATE must be a positive finite rate (an infinite one used to be accepted and
    overflowed later). The file is written by ezc3d itself (which aborts the process when
    asked to write a zero rate)."""
    import ezc3d

    for rate, name in ((float("inf"), "inf.c3d"),):
        c = ezc3d.c3d()
        c["parameters"]["POINT"]["RATE"]["value"] = [rate]
        c["parameters"]["POINT"]["LABELS"]["value"] = ["m1", "m2"]
        c["data"]["points"] = np.random.default_rng(0).uniform(0, 1, (4, 2, 5))
        c["data"]["points"][3] = 1.0
        path = tmp_path / name
        c.write(str(path))
        with pytest.raises(MocapFormatError, match="POINT:RATE") as exc:
            read_c3d(path)
        assert "a positive finite rate expected" in str(exc.value) and str(path) in str(exc.value)


def _parameter_record(blob, name):
    """(start of the name, index of the dimension-count byte) of parameter ``name``."""
    i = blob.index(name.encode(), (blob[0] - 1) * 512)
    return i, i + len(name) + 2 + 1


def test_mocap_c3d_parameter_section_is_checked_before_ezc3d(tmp_path):
    """One changed byte in POINT:UNITS of the shared Optotrak.c3d used to make ezc3d segfault
    (its dimension count) or loop for more than 12 s (its dimensions): both are refused,
    naming the parameter, before ezc3d sees the file."""
    blob = (C3D / "Optotrak.c3d").read_bytes()
    name, ndims = _parameter_record(blob, "UNITS")
    assert blob[ndims] == 2 and blob[ndims + 1:ndims + 3] == bytes([4, 54])
    cases = [
        (ndims, 255, "255 dimensions"),             # ezc3d: segfault
        (ndims, 3, "dimensions"),                   # the data would overrun the record
        (ndims + 2, 255, "need"),                   # 4 x 255 characters: ezc3d looped
        (ndims + 1, 200, "need"),
    ]
    for k, (i, value, message) in enumerate(cases):
        bad = bytearray(blob)
        bad[i] = value
        path = tmp_path / f"units_{k}.c3d"
        path.write_bytes(bytes(bad))
        with pytest.raises(MocapFormatError, match=message) as exc:
            read_c3d(path)
        assert "UNITS" in str(exc.value) and str(path) in str(exc.value)
    # a description length of 128-255 (ezc3d reads it as negative: a hang or a segfault)
    frames = blob.index(b"FRAMES", (blob[0] - 1) * 512)
    desc = frames + len("FRAMES") + 2 + 2 + 2       # offset, type, ndims (0), 2 data bytes
    assert blob[desc] == 0
    bad = bytearray(blob)
    bad[desc] = 200
    path = tmp_path / "desc.c3d"
    path.write_bytes(bytes(bad))
    with pytest.raises(MocapFormatError, match="description length 200"):
        read_c3d(path)
    # 49 bytes cut from the middle of POINT:USED (found by bench/fuzz.py): what is left is
    # well formed but POINT:USED has no value, and ezc3d segfaulted reading its first one
    used = blob.index(b"USED", (blob[0] - 1) * 512)
    path = tmp_path / "cut.c3d"
    path.write_bytes(blob[:used + 7] + blob[used + 56:])
    with pytest.raises(MocapFormatError, match="'POINT:USED': has no value"):
        read_c3d(path)


def test_mocap_c3d_reader_survives_ezc3d_crashing_or_hanging(tmp_path, monkeypatch):
    """What the section check cannot foresee: ezc3d runs in a child process, so a crash or a
    hang becomes a MocapFormatError and this process goes on (the child really dies of
    SIGSEGV here, and really loops)."""
    import os
    import signal
    import time

    from arm_mocap.io import c3d as c3d_module

    path = C3D / "Optotrak.c3d"
    monkeypatch.setattr(c3d_module, "_ezc3d_contents",
                        lambda src: os.kill(os.getpid(), signal.SIGSEGV))
    with pytest.raises(MocapFormatError, match="ezc3d crashed reading it .signal SIGSEGV"):
        read_c3d(path)
    monkeypatch.setattr(c3d_module, "_ezc3d_contents", lambda src: time.sleep(60))
    monkeypatch.setenv("ARM_MOCAP_C3D_TIMEOUT", "1")
    t0 = time.monotonic()
    with pytest.raises(MocapFormatError, match="did not finish reading it within 1 s"):
        read_c3d(path)
    assert time.monotonic() - t0 < 10
    monkeypatch.undo()
    assert read_c3d(path).n_frames == 29                # and the next file reads


def test_mocap_ndi_non_numbers_read_as_missing_and_write_back_as_bad_float(tmp_path):
    """+inf and NaN bit patterns in a data section (NDI software writes neither) are read as
    missing with a warning naming the field, so the recording can be written back; every
    missing value comes back as BAD_FLOAT (the documented round trip)."""
    data = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3)
    blob = bytearray(ndi_bytes(data, frequency=50.0, kind="3d"))
    header = len(blob) - data.size * 4
    values = np.frombuffer(blob, dtype="<f4", offset=header).copy()
    values[1], values[4], values[7] = np.inf, -np.inf, -3.5e28
    blob[header:] = values.tobytes()
    blob[header + 4 * 10:header + 4 * 11] = b"\x01\x00\xc0\x7f"   # a NaN bit pattern
    with pytest.warns(MocapFormatWarning, match="field 'data': 2 values are not numbers"):
        rec = parse_ndi(bytes(blob), source="odd.n3d")
    flat, odd = rec.data.ravel(), [1, 4, 7, 10]
    assert np.isnan(flat[odd]).all() and np.isfinite(np.delete(flat, odd)).all()
    with pytest.raises(MocapFormatError, match="field 'data'"):
        parse_ndi(bytes(blob), source="odd.n3d", strict=True)
    out = tmp_path / "back.n3d"
    write_recording(out, rec)
    back = np.frombuffer(out.read_bytes(), dtype="<f4", offset=header)
    assert (back.view("<u4")[odd] == 0xEEEEEEEE).all()
    np.testing.assert_array_equal(np.delete(back, odd), np.delete(values, odd))


def test_mocap_c3d_reads_the_same_where_it_cannot_fork():
    """In a process with other threads (a node, a test with rclpy) or in a daemonic worker,
    ezc3d runs in a fresh interpreter instead of a forked child: same recording."""
    import threading

    from arm_mocap.io import c3d as c3d_module

    forked = read_c3d(C3D / "Vicon.c3d")
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert threading.active_count() > 1
        fresh = read_c3d(C3D / "Vicon.c3d")
        status, payload = c3d_module._interpreter(str(C3D / "Vicon.c3d"), 30.0)
    finally:
        stop.set()
        other.join()
    assert status == "ok" and payload["data"]["points"].shape[1] == 51
    np.testing.assert_array_equal(fresh.markers, forked.markers)
    np.testing.assert_array_equal(fresh.analog, forked.analog)
    assert fresh.labels == forked.labels
