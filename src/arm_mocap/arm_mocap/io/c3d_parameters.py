"""The C3D parameter section, checked before ezc3d reads it.

ezc3d trusts the parameter section: a parameter whose dimension count or dimensions run
past its record makes it read beyond its buffers (a segfault) or loop for a long time. This
module walks the section the way the C3D specification lays it out (C3D.org, "The C3D File
Format User Guide", chapter 3: the parameter section) and refuses, with the parameter's
name, anything that does not fit:

* the section header: its block count (byte 3) within the file, a processor type of
  84 (Intel), 85 (DEC) or 86 (MIPS);
* every record: a name of 1-127 printable ASCII characters, a group id other than 0, a
  pointer to the next record that moves forward and stays inside the section;
* every parameter: a data type of -1 (char), 1 (byte), 2 (int16) or 4 (float), at most 7
  dimensions (at least one for characters), and dimensions, data and description (0-127
  characters) that end inside the section and before the next record;
* at most :data:`MAX_RECORDS` records;
* the parameters ezc3d interprets itself (:data:`EXPECTED_TYPES`: POINT:USED, ANALOG:RATE,
  FORCE_PLATFORM:CHANNEL, ...) of the type it converts them to (numbers or characters), and
  those it reads as one number (:data:`SCALARS`) with at least one value.

The counts ezc3d allocates from (POINT:USED, ANALOG:USED, frame counts) are checked against
the data section by :func:`arm_mocap.io.c3d.read_c3d` with the values found here.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from ..errors import MocapFormatError

BLOCK = 512
MAX_RECORDS = 20000
MAX_DIMENSIONS = 7
TYPE_SIZES = {-1: 1, 1: 1, 2: 2, 4: 4}
PROCESSORS = {84: "<", 85: "<", 86: ">"}       # Intel, DEC (little-endian words), MIPS
NUMERIC, CHARACTER = (1, 2, 4), (-1,)
# parameters ezc3d itself interprets (it converts them without checking their type)
EXPECTED_TYPES = {
    "POINT:USED": NUMERIC, "POINT:FRAMES": NUMERIC, "POINT:SCALE": NUMERIC,
    "POINT:RATE": NUMERIC, "POINT:DATA_START": NUMERIC, "POINT:LABELS": CHARACTER,
    "POINT:DESCRIPTIONS": CHARACTER, "POINT:UNITS": CHARACTER,
    "ANALOG:USED": NUMERIC, "ANALOG:RATE": NUMERIC, "ANALOG:SCALE": NUMERIC,
    "ANALOG:GEN_SCALE": NUMERIC, "ANALOG:OFFSET": NUMERIC, "ANALOG:FORMAT": CHARACTER,
    "ANALOG:BITS": NUMERIC, "ANALOG:LABELS": CHARACTER, "ANALOG:DESCRIPTIONS": CHARACTER,
    "ANALOG:UNITS": CHARACTER, "FORCE_PLATFORM:USED": NUMERIC,
    "FORCE_PLATFORM:TYPE": NUMERIC, "FORCE_PLATFORM:ZERO": NUMERIC,
    "FORCE_PLATFORM:CORNERS": NUMERIC, "FORCE_PLATFORM:ORIGIN": NUMERIC,
    "FORCE_PLATFORM:CHANNEL": NUMERIC, "FORCE_PLATFORM:CAL_MATRIX": NUMERIC,
}
# those of them ezc3d reads as one number (its first value: there must be one)
# (ANALOG:BITS is left empty by ezc3d's own writer and by real files)
SCALARS = {"POINT:USED", "POINT:FRAMES", "POINT:SCALE", "POINT:RATE", "POINT:DATA_START",
           "ANALOG:USED", "ANALOG:RATE", "ANALOG:GEN_SCALE", "FORCE_PLATFORM:USED"}


@dataclass(frozen=True)
class Parameter:
    group: str
    name: str
    type: int                  # -1 char, 1 byte, 2 int16, 4 float
    dimensions: tuple
    data: bytes

    @property
    def key(self):
        return f"{self.group}:{self.name}"

    @property
    def count(self):
        """Number of values (characters count one by one)."""
        return len(self.data) // TYPE_SIZES[self.type]

    def integers(self):
        """The values of an int16 or byte parameter (None for other types)."""
        if self.type == 2:
            return list(struct.unpack(f"<{len(self.data) // 2}h", self.data))
        if self.type == 1:
            return list(self.data)
        return None


def read_parameter_section(data, source=None):
    """Walk the parameter section of the C3D file held in ``data`` (bytes).

    Returns ``{"GROUP:NAME": Parameter}`` (names upper case). Raises
    :class:`MocapFormatError` naming the record at fault."""
    if len(data) < BLOCK:
        raise MocapFormatError(f"truncated header: {len(data)} bytes, 512 expected",
                               source=source, field="header")
    first_block = data[0]
    if first_block < 2:
        raise MocapFormatError(f"the parameter section starts at block {first_block}; "
                               "it follows the header (block 2 or later)", source=source,
                               field="header word 1")
    start = (first_block - 1) * BLOCK
    if start + 4 > len(data):
        raise MocapFormatError(f"the parameter section (block {first_block}) starts past the "
                               f"end of the file ({len(data)} bytes)", source=source,
                               field="header word 1")
    n_blocks, processor = data[start + 2], data[start + 3]
    if processor not in PROCESSORS:
        raise MocapFormatError(f"processor type {processor} (84 Intel, 85 DEC, 86 MIPS "
                               "expected)", source=source, field="parameter header")
    if n_blocks < 1:
        raise MocapFormatError("the parameter section has 0 blocks", source=source,
                               field="parameter header")
    end = start + n_blocks * BLOCK
    if end > len(data):
        raise MocapFormatError(f"the parameter section claims {n_blocks} blocks, the file "
                               f"holds {(len(data) - start) // BLOCK} after block "
                               f"{first_block - 1}", source=source, field="parameter header")
    order = PROCESSORS[processor]
    groups, pending, params = {}, [], {}
    pos = start + 4
    for count in range(MAX_RECORDS + 1):
        if count == MAX_RECORDS:
            raise MocapFormatError(f"more than {MAX_RECORDS} records", source=source,
                                   field="parameter section")
        if pos + 2 > end:
            break                                   # ran into the end: the last record
        name_len, gid = struct.unpack_from("bb", data, pos)
        if name_len == 0:
            break                                   # the conventional terminator
        n = abs(name_len)
        where = f"parameter record at byte {pos}"
        if gid == 0:
            raise MocapFormatError("group id 0 (groups are negative, parameters positive)",
                                   source=source, field=where)
        body = pos + 2 + n
        if body + 2 > end:
            raise MocapFormatError(f"its name ({n} characters) runs past the end of the "
                                   "parameter section", source=source, field=where)
        raw_name = data[pos + 2:body]
        if not all(32 < b < 127 for b in raw_name):
            raise MocapFormatError(f"name {raw_name!r} is not printable ASCII", source=source,
                                   field=where)
        name = raw_name.decode("ascii").upper()
        (offset,) = struct.unpack_from(order + "h", data, body)
        following = body + offset if offset > 0 else None
        if offset < 0 or (following is not None and following > end):
            raise MocapFormatError(f"its pointer to the next record ({offset}) leaves the "
                                   "parameter section", source=source, field=name)
        limit = following if following is not None else end
        cursor = body + 2
        if gid < 0:
            groups[-gid] = name
        else:
            if cursor + 2 > limit:
                raise MocapFormatError("its type and dimension count run past its record",
                                       source=source, field=name)
            ptype, ndims = struct.unpack_from("bB", data, cursor)
            if ptype not in TYPE_SIZES:
                raise MocapFormatError(f"data type {ptype} (-1, 1, 2 or 4 expected)",
                                       source=source, field=name)
            if ndims > MAX_DIMENSIONS:
                raise MocapFormatError(f"{ndims} dimensions (at most {MAX_DIMENSIONS})",
                                       source=source, field=name)
            if ptype == -1 and ndims == 0:     # legal in the format; ezc3d segfaults on it
                raise MocapFormatError("character data without dimensions (ezc3d cannot "
                                       "read a scalar character)", source=source,
                                       field=name)
            cursor += 2
            if cursor + ndims > limit:
                raise MocapFormatError(f"its {ndims} dimensions run past its record",
                                       source=source, field=name)
            dims = tuple(data[cursor:cursor + ndims])
            cursor += ndims
            size = TYPE_SIZES[ptype]
            for d in dims:
                size *= d
            if cursor + size + 1 > limit:
                raise MocapFormatError(f"dimensions {list(dims)} of type {ptype} need "
                                       f"{size} bytes of data; its record holds "
                                       f"{max(limit - cursor - 1, 0)}", source=source,
                                       field=name)
            value = bytes(data[cursor:cursor + size])
            cursor += size
            pending.append((gid, name, ptype, dims, value))
        if cursor + 1 > limit:
            raise MocapFormatError("its description length runs past its record",
                                   source=source, field=name)
        desc = data[cursor]
        if desc > 127:           # a signed byte in the format (readers take 128-255 as < 0)
            raise MocapFormatError(f"description length {desc} (0-127 in the C3D format)",
                                   source=source, field=name)
        if cursor + 1 + desc > limit:
            raise MocapFormatError(f"its description ({desc} bytes) runs past its record",
                                   source=source, field=name)
        if following is None:
            break
        if following <= pos:
            raise MocapFormatError("its pointer to the next record goes backwards",
                                   source=source, field=name)
        pos = following
    for gid, name, ptype, dims, value in pending:
        group = groups.get(gid)
        if group is None:
            raise MocapFormatError(f"belongs to group {gid}, which the section does not "
                                   "define", source=source, field=name)
        p = Parameter(group, name, ptype, dims, value)
        want = EXPECTED_TYPES.get(p.key)
        if want is not None and ptype not in want:
            kind = "characters (-1)" if want == CHARACTER else "a number (1, 2 or 4)"
            raise MocapFormatError(f"data type {ptype}; {kind} expected", source=source,
                                   field=p.key)
        if p.key in SCALARS and p.count < 1:
            raise MocapFormatError(f"has no value (dimensions {list(dims)}); one number "
                                   "expected", source=source, field=p.key)
        params[p.key] = p
    return params
