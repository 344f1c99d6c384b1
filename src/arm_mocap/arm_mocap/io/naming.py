"""The lab's file naming scheme (thesis Table B.3).

=============  =====================================
``c#NNN.tsk``  3D marker data of task trial NNN
``c#NNN.cal``  3D marker data of calibration trial NNN
``c#NNN.end``  3D marker data of end-calibration trial NNN
``o#NNN.tsk``  ODAU analog (EMG) data of task trial NNN
``o#NNN.cal``  EMG during calibration trial NNN
``o#NNN.end``  EMG during end-calibration trial NNN
``o#NNN.0mg``  background EMG (baseline; ``0mg`` = zero-EMG)
=============  =====================================

``c`` (NDI's converted 3D data) and ``o`` (ODAU) are the NDI collection software's prefixes;
``#`` is a literal character; NNN the trial number (any number of digits, three as written
by the synthetic session). Case is ignored.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

_NAME = re.compile(r"^(?P<prefix>[co])#(?P<number>\d+)\.(?P<ext>tsk|cal|end|0mg)$", re.I)

KINDS = {"tsk": "task", "cal": "calibration", "end": "end_calibration", "0mg": "background"}
SIGNALS = {"c": "markers", "o": "analog"}


@dataclass(frozen=True)
class TrialName:
    prefix: str      # 'c' (3D markers) or 'o' (ODAU analog)
    number: int      # trial number
    ext: str         # 'tsk', 'cal', 'end', '0mg'

    @property
    def kind(self):
        """``task``, ``calibration``, ``end_calibration`` or ``background``."""
        return KINDS[self.ext]

    @property
    def signal(self):
        """``markers`` (c#) or ``analog`` (o#)."""
        return SIGNALS[self.prefix]

    def filename(self, prefix=None, digits=3):
        return f"{prefix or self.prefix}#{self.number:0{digits}d}.{self.ext}"

    @property
    def trial_id(self):
        """Stable name of the trial (shared by its c# and o# files), e.g. ``trial_004``."""
        stem = {"task": "trial", "calibration": "calibration",
                "end_calibration": "end_calibration", "background": "background"}[self.kind]
        return f"{stem}_{self.number:03d}"


def parse_name(path):
    """The :class:`TrialName` of a file named in the lab's scheme, or None."""
    m = _NAME.match(Path(path).name)
    if not m:
        return None
    return TrialName(m["prefix"].lower(), int(m["number"]), m["ext"].lower())


def trial_filename(prefix, number, ext, digits=3):
    """``trial_filename('c', 4, 'tsk')`` -> ``'c#004.tsk'``."""
    if prefix not in SIGNALS or ext not in KINDS:
        raise ValueError(f"prefix must be c/o and ext tsk/cal/end/0mg, got {prefix!r}, {ext!r}")
    return f"{prefix}#{int(number):0{digits}d}.{ext}"
