"""The lab's file naming scheme (thesis Table B.3: ``c#*.tsk``, ``c#*.cal``, ``o#*.0mg``).

=============  =====================================
``c#*.tsk``    3D marker data of trial ``*``
``c#*.cal``    3D marker data of calibration trial ``*``
``c#*.end``    3D marker data of end-calibration trial ``*``
``o#*.tsk``    ODAU analog (EMG) data of trial ``*``
``o#*.cal``    EMG during calibration trial ``*``
``o#*.end``    EMG during end-calibration trial ``*``
``o#*.0mg``    background EMG (baseline; ``0mg`` = zero-EMG)
=============  =====================================

``c`` (NDI's converted 3D data) and ``o`` (ODAU) are the NDI collection software's prefixes;
``#`` is a literal character; ``*`` is any stem (no dot, no path separator), possibly
empty: ``c#.cal``, ``c#rom.tsk``, ``c#001.tsk``. A numeric stem is a trial number (any number
of digits, three as the synthetic session writes them; ``c#001`` and ``c#1`` are trial 1).
A ``.tsk`` trial whose stem is not a number (``c#rom.tsk``, a range-of-motion trial) is a
*functional* trial: converted and used for the joint-centre fit (eq. 5.9 is over all frames
of all trials), never a task's. Case is ignored. A c# and an o# file of the same kind and
stem are one trial.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

_NAME = re.compile(r"^(?P<prefix>[co])#(?P<stem>[^./\\]*)\.(?P<ext>tsk|cal|end|0mg)$", re.I)

KINDS = {"tsk": "task", "cal": "calibration", "end": "end_calibration", "0mg": "background"}
SIGNALS = {"c": "markers", "o": "analog"}
_ID_STEMS = {"task": "trial", "functional": "functional", "calibration": "calibration",
             "end_calibration": "end_calibration", "background": "background"}


@dataclass(frozen=True)
class TrialName:
    prefix: str      # 'c' (3D markers) or 'o' (ODAU analog)
    stem: str        # Table B.3's '*': '001', 'rom', '' (lower case)
    ext: str         # 'tsk', 'cal', 'end', '0mg'

    @property
    def number(self):
        """The trial number of a numeric stem, else None."""
        return int(self.stem) if self.stem.isdigit() else None

    @property
    def kind(self):
        """``task`` (a numbered .tsk), ``functional`` (a .tsk without a number),
        ``calibration``, ``end_calibration`` or ``background``."""
        kind = KINDS[self.ext]
        return "functional" if kind == "task" and self.number is None else kind

    @property
    def signal(self):
        """``markers`` (c#) or ``analog`` (o#)."""
        return SIGNALS[self.prefix]

    @property
    def key(self):
        """What a trial's c# and o# files share: (kind, number or stem)."""
        return (self.kind, self.number if self.number is not None else self.stem)

    def filename(self, prefix=None):
        return f"{prefix or self.prefix}#{self.stem}.{self.ext}"

    @property
    def trial_id(self):
        """Stable name of the trial (shared by its c# and o# files): ``trial_004``,
        ``functional_rom``, ``calibration`` (``c#.cal``), ``calibration_001``."""
        base = _ID_STEMS[self.kind]
        if self.number is not None:
            return f"{base}_{self.number:03d}"
        stem = re.sub(r"[^a-z0-9_]+", "_", self.stem).strip("_")
        return f"{base}_{stem}" if stem else base


def parse_name(path):
    """The :class:`TrialName` of a file named in the lab's scheme, or None."""
    m = _NAME.match(Path(path).name)
    if not m:
        return None
    return TrialName(m["prefix"].lower(), m["stem"].lower(), m["ext"].lower())


def trial_filename(prefix, stem, ext, digits=3):
    """``trial_filename('c', 4, 'tsk')`` -> ``'c#004.tsk'``; a string stem as it is:
    ``trial_filename('c', 'rom', 'tsk')`` -> ``'c#rom.tsk'``, ``('c', '', 'cal')`` ->
    ``'c#.cal'``."""
    if prefix not in SIGNALS or ext not in KINDS:
        raise ValueError(f"prefix must be c/o and ext tsk/cal/end/0mg, got {prefix!r}, {ext!r}")
    if isinstance(stem, str):
        if not _NAME.match(f"{prefix}#{stem}.{ext}"):
            raise ValueError(f"a stem holds no dot or path separator, got {stem!r}")
        return f"{prefix}#{stem}.{ext}"
    return f"{prefix}#{int(stem):0{digits}d}.{ext}"
