"""Readers and writers of motion-capture recordings (no ROS).

* :mod:`.ndi`: NDI Optotrak floating-point files (3D marker and ODAU analog), read and write;
* :mod:`.c3d`: C3D through ezc3d;
* :mod:`.naming`: the lab's file naming scheme (``c#NNN.tsk`` ...).

:func:`read_recording` reads either, by file content (NDI type byte / C3D key byte).
"""
from pathlib import Path

from ..errors import MocapFormatError
from .c3d import C3DRecording, read_c3d
from .naming import TrialName, parse_name, trial_filename
from .ndi import NdiHeader, NdiRecording, read_ndi, write_ndi, write_recording

__all__ = ["C3DRecording", "NdiHeader", "NdiRecording", "TrialName", "parse_name", "read_c3d",
           "read_ndi", "read_recording", "sniff", "trial_filename", "write_ndi",
           "write_recording"]


def sniff(path):
    """``"c3d"`` or ``"ndi"`` from the file's first bytes (and name); raises otherwise."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(2)
    except OSError as exc:
        raise MocapFormatError(f"cannot read: {exc.strerror or exc}", source=str(path)) from None
    if path.suffix.lower() == ".c3d" or (len(head) == 2 and head[1] == 0x50 and head[0] < 32):
        return "c3d"
    if parse_name(path) is not None or path.suffix.lower() in (".n3d", ".dat", ".odau", ".s15"):
        return "ndi"
    if len(head) >= 1 and head[0] == 32:
        return "ndi"
    raise MocapFormatError("neither an NDI floating-point file nor a C3D file (first byte "
                           f"{head[0] if head else 'none'})", source=str(path), field="file type")


def read_recording(path, strict=False):
    """An :class:`NdiRecording` or :class:`C3DRecording`, whichever the file is."""
    if sniff(path) == "c3d":
        return read_c3d(path, strict=strict)
    name = parse_name(path)
    expect = None if name is None else ("3d" if name.signal == "markers" else "analog")
    return read_ndi(path, strict=strict, expect=expect)
