"""arm_records.bagio: the one atomic bag writer, its CRCs and the integrity check."""
from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer

from arm_records import topics
from arm_records.bagio import BagWriter, integrity, verify_crcs
from arm_records.typestore import types, typestore


def _write(path, text, count=50, existing="refuse", fail_at=None):
    T = types()
    with BagWriter(path, existing=existing) as bag:
        bag.set_custom_data("arm_records.test", text)
        for k in range(count):
            if fail_at is not None and k == fail_at:
                raise RuntimeError("simulated failure")
            bag.write(topics.MOCAP_SESSION, topics.STRING, 1_000_000 * k,
                      T[topics.STRING](data=f"{text} {k}"))
    return path


def _texts(path):
    with AnyReader([path]) as reader:
        return [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]


def test_finished_bag_has_its_own_names_and_valid_crcs(tmp_path):
    bag = _write(tmp_path / "trial", "a")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial"]
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "trial.mcap"]
    assert _texts(bag) == [f"a {k}" for k in range(50)]
    assert verify_crcs(bag / "trial.mcap") >= 1
    assert integrity(bag) == {"crc": "valid", "files": {"trial.mcap": 1}, "error": None}
    with open(bag / "trial.mcap", "rb") as fh:       # the mcap library reads it, CRCs checked
        reader = make_reader(fh, validate_crcs=True)
        assert sum(1 for _ in reader.iter_messages()) == 50
        assert reader.get_header().profile == "ros2"


def test_existing_target_refused_or_replaced_only_when_complete(tmp_path):
    bag = _write(tmp_path / "b", "first")
    with pytest.raises(FileExistsError, match="exists"):
        _write(tmp_path / "b", "second")
    assert _texts(bag)[0] == "first 0"
    with pytest.raises(RuntimeError, match="simulated"):
        _write(tmp_path / "b", "second", existing="replace", fail_at=20)
    assert _texts(bag)[0] == "first 0"                      # the old bag untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]      # nothing temporary left
    _write(tmp_path / "b", "second", existing="replace")
    assert _texts(bag)[0] == "second 0" and sorted(p.name for p in tmp_path.iterdir()) == ["b"]
    with pytest.raises(ValueError, match="existing must be one of refuse, replace"):
        BagWriter(tmp_path / "c", existing="overwrite")


def test_integrity_finds_a_flipped_byte_and_tells_absent_crcs(tmp_path):
    rng = np.random.default_rng(5)
    bag = _write(tmp_path / "b", "payload", count=400)
    data = (bag / "b.mcap").read_bytes()
    start = data.find(b"payload 0")
    for trial in range(5):
        corrupt = bytearray(data)
        i = int(rng.integers(start, data.find(b"payload 399") + 8))
        corrupt[i] ^= 1 << int(rng.integers(0, 8))
        copy = tmp_path / f"copy{trial}"
        copy.mkdir()
        (copy / "metadata.yaml").write_bytes((bag / "metadata.yaml").read_bytes())
        (copy / "b.mcap").write_bytes(bytes(corrupt))
        state = integrity(copy)
        assert state["crc"] == "invalid" and "fails its CRC" in state["error"], (i, state)
    # a bag of rosbags alone (CRC 0 in every chunk) reads as "absent", not as corrupt
    plain = tmp_path / "plain"
    with Writer(plain, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(topics.MOCAP_SESSION, topics.STRING, typestore=typestore())
        w.write(c, 0, typestore().serialize_cdr(types()[topics.STRING](data="x"),
                                                topics.STRING))
    assert integrity(plain)["crc"] == "absent"


def test_find_bags_and_paths_the_system_cannot_look_at(tmp_path):
    from arm_records.bagio import RecordError, find_bags, path_state
    a = _write(tmp_path / "b_trial", "a", count=1)
    _write(tmp_path / "a_trial", "a", count=1)
    (tmp_path / ".partial-1-c").mkdir()
    (tmp_path / ".partial-1-c" / "metadata.yaml").write_text("{}")
    (tmp_path / "notes.txt").write_text("x")
    assert find_bags(tmp_path) == [tmp_path / "a_trial", a]
    assert find_bags(a) == [a] and find_bags(tmp_path / "notes.txt") == []
    assert find_bags(tmp_path / "missing") == []
    assert [path_state(p) for p in (a, tmp_path, tmp_path / "notes.txt", tmp_path / "x")] \
        == ["bag", "dir", "file", None]
    long = tmp_path / ("n" * 300)                       # longer than NAME_MAX
    with pytest.raises(RecordError, match=r"cannot look at the path: File name too long") as e:
        find_bags(long)
    assert e.value.source.endswith("(%d characters)" % len(str(long)))


def test_crcs_of_compressed_chunks_written_by_other_tools(tmp_path):
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter
    for codec in (CompressionType.ZSTD, CompressionType.LZ4):
        f = tmp_path / f"{codec.name}.mcap"
        with open(f, "wb") as fh:
            w = McapWriter(fh, compression=codec, enable_crcs=True)
            w.start(profile="ros2", library="test")
            ch = w.register_channel("/x", "cdr", w.register_schema("S", "ros2msg", b""))
            for k in range(300):
                w.add_message(ch, k, f"record {k} ".encode() * 8, k)
            w.finish()
        assert verify_crcs(f) >= 1, codec
        from mcap.records import Chunk
        from mcap.stream_reader import StreamReader
        with open(f, "rb") as fh:
            chunk = next(r for r in StreamReader(fh, emit_chunks=True).records
                         if isinstance(r, Chunk))
        data = bytearray(f.read_bytes())
        at = data.find(chunk.data) + len(chunk.data) // 2      # inside the compressed chunk
        data[at] ^= 0x04
        f.write_bytes(bytes(data))
        with pytest.raises(ValueError, match="CRC|decompress"):
            verify_crcs(f)
