"""Errors and warnings of arm_mocap: every message names the file and the field at fault."""
from __future__ import annotations

import warnings


class MocapError(ValueError):
    """Anything arm_mocap cannot do with its input (bad file, bad session, bad bag)."""

    def __init__(self, message, source=None, field=None):
        where = []
        if source:
            where.append(str(source))
        if field:
            where.append(f"field {field!r}")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.source = source
        self.field = field
        self.reason = message


class MocapFormatError(MocapError):
    """A recording that disagrees with its own header or is not of the expected format."""


class MocapFormatWarning(UserWarning):
    """A recording read although it disagrees with its header (the data present is unambiguous)."""


def format_warning(message, source=None, field=None, sink=None, stacklevel=3):
    """Issue a :class:`MocapFormatWarning` naming file and field; also append it to ``sink``."""
    where = []
    if source:
        where.append(str(source))
    if field:
        where.append(f"field {field!r}")
    text = (", ".join(where) + ": " + message) if where else message
    if sink is not None:
        sink.append(text)
    warnings.warn(MocapFormatWarning(text), stacklevel=stacklevel)
    return text
