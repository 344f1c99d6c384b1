"""The suite's one bag writer: rosbag2 (version 9) MCAP bags, atomic, with chunk CRCs.

    with BagWriter(path, existing="replace") as bag:          # or "refuse" (the default)
        bag.set_custom_data("arm_mocap.trial", "c#001")
        bag.write(topics.MOCAP_PLANAR, topics.JOINT_STATE, t_ns, msg)
        bag.write_raw(topic, msgtype, t_ns, cdr_bytes)

The bag is written as ``PARENT/.partial-<pid>-<name>/<name>`` and renamed to ``PARENT/<name>``
only when complete, so:

- a finished bag's files carry its own name (``<name>/<name>.mcap``), never a temporary one;
- an interrupted or failed write leaves nothing under the final name, and its temporary
  folder is removed; a bag already at the target is untouched until the new one is whole;
- ``existing="refuse"`` raises :class:`FileExistsError` before anything is written when the
  target exists; ``"replace"`` swaps the complete new bag in (the old one is moved aside
  first, then deleted: there is no moment without a bag at the target).

rosbags (0.11) writes every MCAP chunk CRC as 0, so a corrupted chunk reads as valid data.
On close the MCAP file is re-emitted record for record by the ``mcap`` library with chunk
and data CRCs (the messages, channels, schemas, metadata and the rosbag2 metadata.yaml are
unchanged); :func:`verify_crcs` checks them.
"""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .topics import LATCHED
from .typestore import typestore

EXISTING = ("refuse", "replace")


class RecordError(ValueError):
    """A record or path that cannot be used; ``source`` names it. The packages pass their
    own error class (``error(message, source=...)``) to the functions that raise."""

    def __init__(self, message, source=None):
        super().__init__(f"{source}: {message}" if source else message)
        self.source = source


# ---- finding bags -------------------------------------------------------------------------
def path_state(p, error=RecordError):
    """What ``p`` is: "bag" (a folder with metadata.yaml), "dir", "file", or None (missing).
    A path the system cannot look at (a name too long, no permission) raises ``error``
    naming it (shortened), not an OSError."""
    p = Path(p)
    try:
        if (p / "metadata.yaml").is_file():
            return "bag"
        if p.is_dir():
            return "dir"
        return "file" if p.exists() else None
    except OSError as exc:
        text = str(p)
        if len(text) > 200:
            text = f"{text[:200]}... ({len(text)} characters)"
        raise error(f"cannot look at the path: {exc.strerror or exc}", source=text) from None


def find_bags(path, error=RecordError):
    """Bag directories at or directly under ``path`` (sorted; hidden ones such as a
    ``.partial-*`` write in progress skipped); [] for a file or a missing path. ``error``
    as path_state's."""
    p = Path(path)
    state = path_state(p, error)
    if state == "bag":
        return [p]
    if state == "dir":
        try:
            entries = list(p.iterdir())
        except OSError as exc:
            raise error(f"cannot list the folder: {exc.strerror or exc}",
                        source=str(p)) from None
        return sorted(q for q in entries if path_state(q, error) == "bag"
                      and not q.name.startswith("."))
    return []


class BagWriter:
    """One atomic rosbag2 MCAP bag (see module docstring); a context manager."""

    def __init__(self, path, existing="refuse"):
        if existing not in EXISTING:
            raise ValueError(f"existing must be one of {', '.join(EXISTING)}, got {existing!r}")
        self.path = Path(path)
        self.existing = existing
        self.ts = typestore()
        self._conns = {}
        self._writer = None
        self._tmp_parent = self.path.parent / f".partial-{os.getpid()}-{self.path.name}"
        self._tmp = self._tmp_parent / self.path.name

    # ---- writing ----------------------------------------------------------------------
    def __enter__(self):
        from rosbags.rosbag2 import StoragePlugin, Writer

        if self.path.exists() and self.existing == "refuse":
            raise FileExistsError(f"bag {self.path} exists")
        if self._tmp_parent.exists():
            shutil.rmtree(self._tmp_parent)
        self._tmp_parent.mkdir(parents=True)
        try:
            self._writer = Writer(self._tmp, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except BaseException:
            shutil.rmtree(self._tmp_parent, ignore_errors=True)
            raise
        return self

    def set_custom_data(self, key, value):
        self._writer.set_custom_data(str(key), str(value))

    def connection(self, topic, msgtype, latched=None):
        """The bag's connection of ``topic`` (created at first use; ``latched``: offered
        with transient-local durability, as /tf_static is; default: whether the topic is
        one of :data:`topics.LATCHED`)."""
        if topic not in self._conns:
            if latched is None:
                latched = topic in LATCHED
            qos = _latched_qos() if latched else ()
            self._conns[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.ts, offered_qos_profiles=qos)
        return self._conns[topic]

    def write(self, topic, msgtype, t_ns, msg, latched=None):
        """``msg`` (a rosbags message of ``msgtype``) at log time ``t_ns`` (integer ns)."""
        self._writer.write(self.connection(topic, msgtype, latched), int(t_ns),
                           self.ts.serialize_cdr(msg, msgtype))

    def write_raw(self, topic, msgtype, t_ns, raw):
        """Already serialised CDR bytes."""
        self._writer.write(self.connection(topic, msgtype), int(t_ns), bytes(raw))

    def __exit__(self, exc_type, exc, tb):
        try:
            self._writer.close()
            if exc_type is None:
                for mcap_file in self._tmp.glob("*.mcap"):
                    rewrite_with_crcs(mcap_file)
                self._swap_in()
        finally:
            shutil.rmtree(self._tmp_parent, ignore_errors=True)
        return False

    def _swap_in(self):
        if self.path.exists():
            if self.existing == "refuse":          # appeared while writing
                raise FileExistsError(f"bag {self.path} exists")
            old = self._tmp_parent / ".old"
            os.rename(self.path, old)
        os.rename(self._tmp, self.path)


def _latched_qos():
    from rosbags.rosbag2.metadata import (Qos, QosDurability, QosHistory, QosLiveliness,
                                          QosReliability, QosTime)
    inf = QosTime(2147483647, 4294967295)
    return [Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE,
                QosDurability.TRANSIENT_LOCAL, inf, inf, QosLiveliness.AUTOMATIC, inf, False)]


# ---- CRCs -------------------------------------------------------------------------------
def rewrite_with_crcs(mcap_file):
    """Re-emit ``mcap_file`` with chunk and data CRCs (same records, same order)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    src = Path(mcap_file)
    out = src.with_name(src.name + ".crc")
    with open(src, "rb") as fin, open(out, "wb") as fout:
        reader = make_reader(fin)
        header = reader.get_header()
        summary = reader.get_summary()
        writer = Writer(fout, compression=CompressionType.NONE, enable_crcs=True,
                        enable_data_crcs=True)
        writer.start(profile=header.profile, library=header.library)
        schema_ids, channel_ids = {}, {}
        for sid, schema in sorted(summary.schemas.items()):
            schema_ids[sid] = writer.register_schema(schema.name, schema.encoding, schema.data)
        for cid, ch in sorted(summary.channels.items()):
            channel_ids[cid] = writer.register_channel(
                ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0),
                dict(ch.metadata))
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(channel_ids[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        for record in reader.iter_attachments():
            writer.add_attachment(record.log_time, record.create_time, record.name,
                                  record.media_type, record.data)
        writer.finish()
    os.replace(out, src)


def verify_crcs(mcap_file):
    """Read every record of ``mcap_file`` checking its CRCs; returns the number of chunks
    whose CRC was checked (0 means the file carries none). Raises ``ValueError`` naming the
    file for a CRC mismatch or an unreadable file."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    checked = 0
    try:
        with open(mcap_file, "rb") as fh:
            for record in StreamReader(fh, skip_magic=False, emit_chunks=True,
                                       validate_crcs=True).records:
                if isinstance(record, Chunk) and record.uncompressed_crc:
                    checked += _check_chunk(record, mcap_file)
    except ValueError:
        raise
    except Exception as exc:  # noqa: BLE001 - the mcap library's errors are many kinds
        raise ValueError(f"{mcap_file}: {type(exc).__name__}: {exc}") from None
    return checked


def _check_chunk(chunk, mcap_file):
    """1 when the chunk's CRC was checked (0: compressed by a codec not installed); raises
    ValueError when it fails."""
    import zlib
    data = chunk.data
    try:
        if chunk.compression == "zstd":
            import zstandard
            data = zstandard.ZstdDecompressor().decompress(
                data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            import lz4.frame
            data = lz4.frame.decompress(data)
        elif chunk.compression:
            return 0
    except ImportError:
        return 0
    except Exception as exc:  # noqa: BLE001 - the codecs' errors: a corrupt chunk
        raise ValueError(f"{mcap_file}: chunk at log time {chunk.message_start_time} does "
                         f"not decompress ({exc})") from None
    if zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError(f"{mcap_file}: chunk at log time {chunk.message_start_time} fails "
                         "its CRC (the file is corrupt)")
    return 1


def integrity(bag):
    """The CRC state of a bag folder's MCAP files: {"crc": "valid" | "absent" | "invalid",
    "files": {name: chunks checked}, "error": message or None}. "absent": files that carry
    no CRCs (bags written before the suite wrote them, or by other tools)."""
    files, error = {}, None
    for mcap_file in sorted(Path(bag).glob("*.mcap")):
        try:
            files[mcap_file.name] = verify_crcs(mcap_file)
        except ValueError as exc:
            error = str(exc)
            files[mcap_file.name] = None
    if error is not None:
        state = "invalid"
    else:
        state = "valid" if files and all(files.values()) else "absent"
    return {"crc": state, "files": files, "error": error}


# ----------------------------------------------------------------------------- reading
@dataclass
class BagContents:
    """A bag as read by :func:`read_bag`: its connections (topic -> message type, also those
    without messages), every message by log time as ``(topic, msgtype, t_ns, cdr bytes)``,
    the rosbag2 metadata (``rosbag2_bagfile_information``) and the CRC check
    (:func:`integrity`)."""
    path: Path
    connections: dict
    messages: list
    metadata: dict
    integrity: dict
    latched: frozenset = frozenset()     # topics the bag offers transient-local

    @property
    def custom_data(self):
        return dict(self.metadata.get("custom_data") or {})

    def by_topic(self):
        """{topic: (msgtype, [(t_ns, message), ...])}, messages deserialised, by log time;
        every connection appears, with or without messages."""
        ts = typestore()
        out = {topic: (typ, []) for topic, typ in self.connections.items()}
        for topic, typ, t, raw in self.messages:
            out[topic][1].append((t, ts.deserialize_cdr(raw, typ)))
        return out


def read_bag(path, error=RecordError, what="bag"):
    """Read a rosbag2 bag folder (``rosbags``; no ROS), its CRCs checked first: a
    :class:`BagContents`. A missing path, a folder that is not a bag, a corrupt (CRC) or
    unreadable bag raises ``error(message, source=path)`` naming ``what`` it was to be."""
    import yaml
    from rosbags.highlevel import AnyReader

    p = Path(path)
    state = path_state(p, error)
    if state is None:
        raise error(f"no such {what}", source=str(p))
    if state != "bag":
        raise error(f"not a rosbag2 bag directory (no metadata.yaml); a {what} is a folder "
                    "with metadata.yaml and an .mcap file", source=str(p))
    check = integrity(p)
    if check["crc"] == "invalid":
        raise error(f"the {what} is corrupt: {check['error']}", source=str(p))
    try:
        meta = yaml.safe_load((p / "metadata.yaml").read_text())
        meta = dict(meta.get("rosbag2_bagfile_information") or {})
    except Exception as exc:  # noqa: BLE001 - a damaged metadata.yaml
        raise error(f"the {what}'s metadata.yaml is unreadable ({exc.__class__.__name__}: "
                    f"{exc})", source=str(p)) from None
    try:
        with AnyReader([p], default_typestore=typestore()) as reader:
            conns = {c.topic: c.msgtype for c in reader.connections}
            latched = frozenset(c.topic for c in reader.connections if _is_latched(c))
            msgs = [(c.topic, c.msgtype, int(t), bytes(raw))
                    for c, t, raw in reader.messages(connections=reader.connections)]
    except Exception as exc:  # rosbags raises its own errors for broken files
        raise error(f"cannot read the {what} ({exc.__class__.__name__}: {exc})",
                    source=str(p)) from None
    msgs.sort(key=lambda m: m[2])
    return BagContents(path=p, connections=conns, messages=msgs, metadata=meta,
                       integrity=check, latched=latched)


def _is_latched(connection):
    """Whether a rosbags connection's offered QoS (rosbag2's ``offered_qos_profiles``) is
    transient-local."""
    from rosbags.rosbag2.metadata import QosDurability

    profiles = getattr(getattr(connection, "ext", None), "offered_qos_profiles", None) or []
    return any(getattr(q, "durability", None) == QosDurability.TRANSIENT_LOCAL
               for q in profiles)
