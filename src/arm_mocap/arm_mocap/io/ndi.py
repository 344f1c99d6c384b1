"""NDI Optotrak floating-point files: 3D marker files and ODAU analog files (read and write).

Layout (verified on the shared samples, ``../shared/data/README.md``): a 256-byte
little-endian header, then float32 data frame-major ``[frame][item][subitem]``.

==========  ==========  ===========================================================
offset      type        field
==========  ==========  ===========================================================
0           uint8       file type (32: floating point)
1           int16       items (markers; 1 for an ODAU analog file)
3           int16       subitems (3 = x, y, z in mm; analog: channels)
5           int32       frames
9           float32     frequency (Hz)
13          char[60]    user comment
73          char[60]    system comment
133         char[30]    description
163         int16       cutoff frequency
165         char[10]    collection time
175         char[10]    collection date
185         int32       frame start
189         int16       extended-header flag (12345 when 191..198 are valid)
191         int16       char subitems
193         int16       int subitems
195         int16       double subitems
197         int16       item size (bytes per item: 4 x subitems for float data)
199..255                reserved (kept byte for byte)
==========  ==========  ===========================================================

Missing values: every value below -3.0e28 (NDI's BAD_FLOAT, -3.697314e28, bits 0xEEEEEEEE)
is read as NaN; so are +inf and NaN bit patterns, which NDI software does not write (with a
:class:`MocapFormatWarning`, an error with ``strict=True``); the writer writes NaN as
BAD_FLOAT. A file whose missing values are all BAD_FLOAT, read and written back unchanged, is
byte-identical (the header's unmodelled bytes travel with the recording); any other missing
value (-inf, a value below -3.0e28, +inf, NaN) comes back as BAD_FLOAT.

A file that disagrees with its header is rejected with :class:`MocapFormatError` naming the
file and field (truncated header, wrong file type, bad counts or rate, an item size that does
not match the subitems, a data section without one complete frame), or read with a
:class:`MocapFormatWarning` when the data present is unambiguous: fewer complete frames than
the header claims (those frames are read), a trailing partial frame or bytes beyond the
claimed frames (ignored). ``strict=True`` makes those warnings errors.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ..errors import MocapFormatError, format_warning

HEADER_SIZE = 256
FILE_TYPE_FLOAT = 32
EXTENDED_HEADER_FLAG = 12345
BAD_FLOAT = np.frombuffer(b"\xee\xee\xee\xee", dtype="<f4")[0]   # -3.697314e28
MISSING_BELOW = -3.0e28

_HEADER = struct.Struct("<BhhIf60s60s30sh10s10sihhhhh")
assert _HEADER.size == 199
_FIELDS = ("file_type", "items", "subitems", "frames", "frequency", "user_comment",
           "system_comment", "description", "cutoff", "time", "date", "frame_start",
           "extended_flag", "char_subitems", "int_subitems", "double_subitems", "item_size")
_TEXT = {"user_comment": 60, "system_comment": 60, "description": 30, "time": 10, "date": 10}
# human names of the fields in messages
FIELD_NAMES = {
    "file_type": "file type", "items": "items", "subitems": "subitems", "frames": "frames",
    "frequency": "frequency", "item_size": "item size", "extended_flag": "extended header flag",
    "char_subitems": "char subitems", "int_subitems": "int subitems",
    "double_subitems": "double subitems",
}


def _text(raw):
    return raw.split(b"\0", 1)[0].decode("latin-1")


@dataclass
class NdiHeader:
    """The 256-byte header of an NDI floating-point file (see the module docstring)."""
    file_type: int = FILE_TYPE_FLOAT
    items: int = 1
    subitems: int = 3
    frames: int = 0
    frequency: float = 0.0
    user_comment: str = ""
    system_comment: str = "Data File"
    description: str = ""
    cutoff: int = 0
    time: str = ""
    date: str = ""
    frame_start: int = 0
    extended_flag: int = EXTENDED_HEADER_FLAG
    char_subitems: int = 0
    int_subitems: int = 0
    double_subitems: int = 0
    item_size: int = 12
    raw: bytes = field(default=b"", repr=False)   # the header bytes as read (for round trips)

    @classmethod
    def unpack(cls, raw):
        values = list(_HEADER.unpack_from(raw, 0))
        kw = dict(zip(_FIELDS, values))
        for name in _TEXT:
            kw[name] = _text(kw[name])
        # frames is stored as int32; unpacked unsigned to see negative values explicitly
        if kw["frames"] >= 2 ** 31:
            kw["frames"] -= 2 ** 32
        return cls(**kw, raw=bytes(raw[:HEADER_SIZE]))

    def pack(self):
        """The 256 header bytes: ``raw`` with every changed field written over it."""
        base = bytearray(self.raw if len(self.raw) == HEADER_SIZE else bytes(HEADER_SIZE))
        old = NdiHeader.unpack(bytes(base))
        values = []
        for name in _FIELDS:
            new = getattr(self, name)
            was = getattr(old, name)
            if name in _TEXT:
                enc = str(new).encode("latin-1")
                if len(enc) > _TEXT[name]:
                    raise MocapFormatError(f"{len(enc)} characters, at most {_TEXT[name]} fit",
                                           field=name.replace("_", " "))
                # unchanged text keeps its bytes (anything after the terminating NUL too)
                start = _text_offset(name)
                values.append(bytes(base[start:start + _TEXT[name]]) if new == was else enc)
            elif name == "frames":
                values.append(int(new) % 2 ** 32)
            elif name == "frequency":
                values.append(float(new))
            else:
                values.append(int(new))
        packed = _HEADER.pack(*values)
        if old.frequency == self.frequency:   # keep the exact float32 bits (e.g. -0.0, NaN)
            packed = packed[:9] + bytes(base[9:13]) + packed[13:]
        base[:_HEADER.size] = packed
        return bytes(base)


def _text_offset(name):
    return {"user_comment": 13, "system_comment": 73, "description": 133, "time": 165,
            "date": 175}[name]


@dataclass
class NdiRecording:
    """An NDI floating-point file in memory.

    ``data``: float64 array ``(frames, items, subitems)``, NaN for missing values
    (< -3e28 in the file). ``kind``: ``"3d"`` (subitems x, y, z in mm) or ``"analog"``
    (ODAU: one item, subitems = channels). ``warnings``: what did not agree with the header.
    """
    header: NdiHeader
    data: np.ndarray
    path: str = ""
    kind: str = "3d"
    warnings: list = field(default_factory=list)

    @property
    def rate(self):
        return float(self.header.frequency)

    @property
    def n_frames(self):
        return int(self.data.shape[0])

    @property
    def n_items(self):
        return int(self.data.shape[1])

    @property
    def n_subitems(self):
        return int(self.data.shape[2])

    @property
    def missing_count(self):
        """Number of missing values (NaN), as counted in ``../shared/data/README.md``."""
        return int(np.isnan(self.data).sum())

    @property
    def markers(self):
        """``(frames, markers, 3)`` marker positions in mm (3D files)."""
        if self.n_subitems != 3:
            raise MocapFormatError(f"is {self.n_subitems}; marker positions need 3 (x, y, z)",
                                   source=self.path, field="subitems")
        return self.data

    @property
    def analog(self):
        """``(samples, channels)`` analog values (ODAU files: items = 1)."""
        if self.n_items != 1:
            return self.data.reshape(self.n_frames, -1)
        return self.data[:, 0, :]

    @property
    def missing_marker_frames(self):
        """Number of (frame, marker) pairs with any coordinate missing."""
        return int(np.isnan(self.data).any(axis=2).sum())


def read_ndi(path, strict=False, expect=None):
    """Read an NDI floating-point file (3D or ODAU analog) into an :class:`NdiRecording`.

    ``expect``: ``"3d"`` requires 3 subitems, ``"analog"`` requires 1 item; ``None`` takes
    ``"3d"`` when subitems == 3 and ``"analog"`` otherwise. Raises :class:`MocapFormatError`
    for files that cannot be read unambiguously (see the module docstring).
    """
    path = Path(path)
    src = str(path)
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise MocapFormatError(f"cannot read: {exc.strerror or exc}", source=src) from None
    return parse_ndi(blob, source=src, strict=strict, expect=expect)


def parse_ndi(blob, source="<bytes>", strict=False, expect=None):
    """:func:`read_ndi` on the bytes of a file."""
    if len(blob) < HEADER_SIZE:
        raise MocapFormatError(f"truncated header: the file has {len(blob)} bytes, the header "
                               f"alone needs {HEADER_SIZE}", source=source, field="header")
    h = NdiHeader.unpack(blob[:HEADER_SIZE])
    def err(name, msg):
        return MocapFormatError(msg, source=source, field=FIELD_NAMES.get(name, name))

    if h.file_type != FILE_TYPE_FLOAT:
        raise err("file_type", f"is {h.file_type}; an NDI floating-point file has "
                               f"{FILE_TYPE_FLOAT}")
    if h.items < 1:
        raise err("items", f"is {h.items}; at least 1 expected")
    if h.subitems < 1:
        raise err("subitems", f"is {h.subitems}; at least 1 expected")
    if h.frames < 1:
        raise err("frames", f"is {h.frames}; a recording has at least one complete frame")
    if not math.isfinite(h.frequency) or h.frequency <= 0:
        raise err("frequency", f"is {h.frequency!r} Hz; a positive rate expected")
    if h.extended_flag == EXTENDED_HEADER_FLAG:
        if h.char_subitems or h.int_subitems or h.double_subitems:
            raise err("char_subitems", f"char/int/double subitems {h.char_subitems}/"
                      f"{h.int_subitems}/{h.double_subitems}: only float data is supported")
        if h.item_size != 4 * h.subitems:
            raise err("item_size", f"is {h.item_size} bytes, but {h.subitems} float32 "
                      f"subitems make {4 * h.subitems}")
    if expect == "3d" and h.subitems != 3:
        raise err("subitems", f"is {h.subitems}; a 3D marker file has 3 (x, y, z)")
    if expect == "analog" and h.items != 1:
        raise err("items", f"is {h.items}; an ODAU analog file has 1 item (subitems = "
                           "channels)")
    kind = expect or ("3d" if h.subitems == 3 else "analog")

    frame_bytes = 4 * h.items * h.subitems
    have = len(blob) - HEADER_SIZE
    claimed = h.frames * frame_bytes
    warns = []
    n = h.frames
    if have < claimed:
        n = have // frame_bytes
        partial = have - n * frame_bytes
        if n == 0:
            raise err("frames", f"claims {h.frames} frames of {frame_bytes} bytes, but the "
                      f"data section has only {have} bytes (not one complete frame)")
        msg = (f"claims {h.frames} frames but the file holds only {n} complete frames"
               + (f" and {partial} bytes of a partial frame (dropped)" if partial else "")
               + f"; reading {n} frames")
        if strict:
            raise err("frames", msg)
        format_warning(msg, source=source, field="frames", sink=warns)
    elif have > claimed:
        msg = (f"claims {h.frames} frames ({claimed} data bytes) but the file has {have - claimed} "
               f"more bytes after them; reading the {h.frames} claimed frames")
        if strict:
            raise err("frames", msg)
        format_warning(msg, source=source, field="frames", sink=warns)

    raw = np.frombuffer(blob, dtype="<f4", count=n * h.items * h.subitems, offset=HEADER_SIZE)
    data = raw.astype(np.float64).reshape(n, h.items, h.subitems)
    odd = ~np.isfinite(data) & ~(data < MISSING_BELOW)     # +inf and NaN bit patterns
    if odd.any():
        msg = (f"{int(odd.sum())} values are not numbers (+inf or NaN bit patterns, first at "
               f"frame {int(np.argwhere(odd)[0][0])}); read as missing")
        if strict:
            raise err("data", msg)
        format_warning(msg, source=source, field="data", sink=warns)
    data[odd | (data < MISSING_BELOW)] = np.nan
    return NdiRecording(header=h, data=data, path=source, kind=kind, warnings=warns)


def make_header(kind, n_items, n_subitems, n_frames, frequency, **fields_):
    """A fresh :class:`NdiHeader` (extended header, float data) for new files."""
    h = NdiHeader(items=int(n_items), subitems=int(n_subitems), frames=int(n_frames),
                  frequency=float(frequency), item_size=4 * int(n_subitems))
    known = {f.name for f in fields(NdiHeader)}
    for k, v in fields_.items():
        if k not in known or k == "raw":
            raise ValueError(f"unknown NDI header field {k!r}")
        setattr(h, k, v)
    return h


def ndi_bytes(data, frequency=None, kind=None, header=None, **fields_):
    """The bytes of an NDI floating-point file holding ``data``.

    ``data``: ``(frames, items, subitems)``; or for ``kind="3d"`` ``(frames, markers, 3)``
    and for ``kind="analog"`` ``(samples, channels)``. NaN is written as BAD_FLOAT.
    ``header`` (e.g. from a read) supplies the unmodelled fields; frames/items/subitems/
    item size always follow ``data``.
    """
    arr = np.asarray(data, dtype=np.float64)
    if arr.ndim == 2:
        if kind == "3d":
            raise ValueError("3D data must be (frames, markers, 3)")
        arr = arr[:, None, :]
    if arr.ndim != 3:
        raise ValueError(f"data must be 3-D (frames, items, subitems), got shape {arr.shape}")
    if kind == "3d" and arr.shape[2] != 3:
        raise ValueError(f"3D data needs 3 subitems, got {arr.shape[2]}")
    finite = arr[np.isfinite(arr)]
    if finite.size and finite.min() < MISSING_BELOW:
        raise ValueError(f"value {finite.min():g} is below {MISSING_BELOW:g} and would read as "
                         "missing; use NaN for missing values")
    if np.isinf(arr).any():
        raise ValueError("infinite values cannot be written; use NaN for missing values")
    n, items, sub = arr.shape
    h = replace(header) if header is not None else NdiHeader()
    h.items, h.subitems, h.frames = int(items), int(sub), int(n)
    if frequency is not None:
        h.frequency = float(frequency)
    if not (h.frequency > 0):
        raise ValueError("a positive frequency is required")
    if h.extended_flag == EXTENDED_HEADER_FLAG:
        h.item_size = 4 * int(sub)
    for k, v in fields_.items():
        setattr(h, k, v)
    out = arr.astype("<f4")
    out[np.isnan(arr)] = BAD_FLOAT
    return h.pack() + out.tobytes()


def write_ndi(path, data, frequency=None, kind=None, header=None, **fields_):
    """Write an NDI floating-point file (see :func:`ndi_bytes`); returns the path."""
    path = Path(path)
    blob = ndi_bytes(data, frequency=frequency, kind=kind, header=header, **fields_)
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(blob)
    tmp.replace(path)
    return path


def write_recording(path, rec):
    """Write an :class:`NdiRecording` back (byte-exact for an unmodified read)."""
    return write_ndi(path, rec.data, header=rec.header)
