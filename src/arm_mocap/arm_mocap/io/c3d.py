"""C3D recordings through ezc3d: labelled markers (mm, NaN when missing) and analog channels.

ezc3d parses the file; this module checks what ezc3d does not report. ezc3d trusts the
parameter section (a dimension byte off by one makes it segfault or loop), so the section is
walked and checked first (:mod:`.c3d_parameters`), and ezc3d then reads the file in a child
process with a time limit (:data:`READ_TIMEOUT` s, environment ``ARM_MOCAP_C3D_TIMEOUT``): a
file that still crashes or hangs it is refused with a :class:`MocapFormatError`, and the
calling process (a converter, a node) lives on. ezc3d quietly reads
as many frames as the data section holds, so the frame counts are checked here against
the file itself: the 512-byte header's first/last frame words, the parameter section's
``POINT:FRAMES`` and the number of complete frames the data section holds. When they
disagree but the data present is unambiguous (whole frames, the parameter count agreeing
with the data, e.g. the shared ``Optotrak.c3d`` whose header claims 1149 frames while 29
are present) the file is read with a :class:`MocapFormatWarning` naming the field; a file
ezc3d cannot parse is rejected with a :class:`MocapFormatError`.
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import struct
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MocapFormatError, format_warning
from .c3d_parameters import PROCESSORS, read_parameter_section

HEAD_BLOCKS = 255 + 255     # header block number byte + parameter block count byte
READ_TIMEOUT = 10.0         # s: a C3D file that ezc3d has not read by then is refused
_GROUPS = ("POINT", "ANALOG")  # the parameter groups read_c3d uses

_UNIT_TO_MM = {"mm": 1.0, "m": 1000.0, "cm": 10.0, "dm": 100.0, "in": 25.4, "inch": 25.4}


@dataclass
class C3DRecording:
    path: str
    markers: np.ndarray            # (frames, markers, 3), mm, NaN where missing
    labels: list
    rate: float                    # marker frames per second
    analog: np.ndarray             # (samples, channels)
    analog_labels: list
    analog_rate: float
    analog_units: list = field(default_factory=list)
    point_units: str = "mm"
    header_frames: int = 0         # what the 512-byte header claims
    parameter_frames: int = 0      # POINT:FRAMES
    warnings: list = field(default_factory=list)

    @property
    def n_frames(self):
        return int(self.markers.shape[0])

    @property
    def missing_marker_frames(self):
        """Number of (frame, marker) pairs without a position."""
        return int(np.isnan(self.markers).any(axis=2).sum())

    @property
    def analog_per_frame(self):
        """Analog samples per marker frame (an integer, or None when not a whole number)."""
        if not self.rate or not self.analog_rate:
            return None
        r = self.analog_rate / self.rate
        return int(round(r)) if abs(r - round(r)) < 1e-6 and round(r) >= 1 else None

    def emg_channels(self):
        """Indices of the analog channels labelled as EMG (label contains 'EMG')."""
        return [i for i, lab in enumerate(self.analog_labels) if "emg" in lab.lower()]


def _raw_header(head, src):
    """(first frame, last frame, points, analog words per frame, scale, data start) from the
    512-byte header at the start of ``head`` (bytes), decoded with the byte order of the
    processor type (which read_parameter_section checks)."""
    if len(head) < 512:
        raise MocapFormatError(f"truncated header: {len(head)} bytes, 512 expected",
                               source=src, field="header")
    if head[1] != 0x50:
        raise MocapFormatError(f"byte 2 is {head[1]:#x}; a C3D file has 0x50", source=src,
                               field="header key")
    at = max(head[0] - 1, 0) * 512 + 3
    proc = head[at] if at < len(head) else 84
    end = PROCESSORS.get(proc, "<")
    words = struct.unpack_from(end + "BBHHHHH", head, 0)
    npoints, analog_words, first, last = words[2], words[3], words[4], words[5]
    data_start = struct.unpack_from(end + "H", head, 16)[0]
    scale = struct.unpack_from(end + "f", head, 12)[0]
    if proc == 85:     # DEC float: the value / 4 in IEEE terms; only the sign matters here
        scale = -1.0 if head[15] & 0x80 else 1.0
    return first, last, npoints, analog_words, scale, data_start


def _check_counts(params, npoints, analog_words, src):
    """The counts ezc3d allocates from agree with the header (before ezc3d sees them)."""
    used = params.get("POINT:USED")
    if used is not None:
        values = used.integers() or []
        if values and values[0] != npoints:
            raise MocapFormatError(f"is {values[0]}; the header gives {npoints} points per "
                                   "frame", source=src, field="POINT:USED")
    a_used = params.get("ANALOG:USED")
    if a_used is not None:
        values = a_used.integers() or []
        if values and (values[0] < 0 or (values[0] == 0 and analog_words)
                       or (values[0] and analog_words % values[0])):
            raise MocapFormatError(f"is {values[0]}; the header gives {analog_words} analog "
                                   "samples per frame (a whole number per channel)",
                                   source=src, field="ANALOG:USED")
        channels = values[0] if values else 0
        for name in ("ANALOG:SCALE", "ANALOG:OFFSET"):   # ezc3d indexes them per channel
            p = params.get(name)
            if channels and (p is None or p.count < channels):
                raise MocapFormatError(f"{'is missing' if p is None else f'has {p.count} values'}"
                                       f"; ANALOG:USED gives {channels} channels",
                                       source=src, field=name)


def _ezc3d_contents(src):
    """What read_c3d uses of ``ezc3d.c3d(src)``, as plain numpy arrays and dicts."""
    import ezc3d

    c = ezc3d.c3d(src)
    params = {g: {n: {"value": c["parameters"][g][n]["value"]}
                  for n in c["parameters"][g].keys() if n != "__METADATA__"}
              for g in _GROUPS if g in c["parameters"].keys()}
    data = {"points": np.asarray(c["data"]["points"]),
            "analogs": np.asarray(c["data"]["analogs"])}
    if "meta_points" in c["data"]:
        data["meta_points"] = {"residuals": np.asarray(c["data"]["meta_points"]["residuals"])}
    return {"parameters": params, "data": data,
            "header": {"points": {"frame_rate": c["header"]["points"]["frame_rate"]}}}


def _child(conn, src):
    import faulthandler

    faulthandler.disable()       # a crash is the parent's to report, in its own words
    try:
        conn.send(("ok", _ezc3d_contents(src)))
    except Exception as exc:  # noqa: BLE001 - ezc3d's OSError/RuntimeError, reported
        conn.send(("error", f"{exc}"))
    finally:
        conn.close()


def _read_guarded(src):
    """``_ezc3d_contents(src)`` in a child process: a crash or a hang of ezc3d becomes a
    MocapFormatError. The child is forked when this process may fork safely (one thread,
    not itself a daemonic worker, which may not have children), else it is a fresh
    interpreter (``python -c``, about 0.3 s more)."""
    timeout = float(os.environ.get("ARM_MOCAP_C3D_TIMEOUT", READ_TIMEOUT))
    if threading.active_count() == 1 and not multiprocessing.current_process().daemon:
        status, payload = _forked(src, timeout)
    else:
        status, payload = _interpreter(src, timeout)
    if status == "hang":
        raise MocapFormatError(f"ezc3d did not finish reading it within {timeout:g} s "
                               "(a malformed file can make it loop)", source=src)
    if status == "crash":
        what = (f"signal {signal.Signals(-payload).name}" if payload is not None
                and payload < 0 else f"exit status {payload}")
        raise MocapFormatError(f"ezc3d crashed reading it ({what}); the file is malformed",
                               source=src)
    if status != "ok":
        raise MocapFormatError(f"not a readable C3D file ({payload})", source=src)
    return payload


def _forked(src, timeout):
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, src), daemon=True)
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout):
            return "hang", None
        try:
            return parent.recv()
        except EOFError:
            proc.join(5.0)
            return "crash", proc.exitcode
    finally:
        parent.close()
        if proc.is_alive():
            proc.kill()
        proc.join(5.0)


def _interpreter(src, timeout):
    import pickle
    import subprocess
    import sys

    code = ("import pickle, sys\n"
            "from arm_mocap.io.c3d import _ezc3d_contents\n"
            "try:\n    out = ('ok', _ezc3d_contents(sys.argv[1]))\n"
            "except Exception as exc:\n    out = ('error', str(exc))\n"
            "sys.stdout.buffer.write(pickle.dumps(out))\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    try:
        r = subprocess.run([sys.executable, "-c", code, src], capture_output=True,
                           timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return "hang", None
    if r.returncode < 0:
        return "crash", r.returncode
    if r.returncode != 0:
        lines = r.stderr.decode("utf-8", "replace").strip().splitlines()
        return "error", lines[-1] if lines else f"the reader exited with {r.returncode}"
    return pickle.loads(r.stdout)


def _value(params, group, name, default=None):
    try:
        return params[group][name]["value"]
    except (KeyError, TypeError):
        return default


def read_c3d(path, strict=False):
    """Read a C3D file into a :class:`C3DRecording` (markers in mm, NaN for missing)."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise MocapFormatError("no such file", source=src)
    # the header and the parameter section: at most 255 blocks from at most block 255
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(HEAD_BLOCKS * 512)
    first, last, npoints, analog_words, scale, data_start = _raw_header(head, src)
    _check_counts(read_parameter_section(head, source=src), npoints, analog_words, src)
    c = _read_guarded(src)
    params = c["parameters"]
    warns = []

    points = np.asarray(c["data"]["points"], dtype=float)      # (4, n, frames)
    n_frames = points.shape[2] if points.ndim == 3 else 0
    header_frames = max(int(last) - int(first) + 1, 0)
    fr = _value(params, "POINT", "FRAMES", [n_frames])
    parameter_frames = int(np.asarray(fr).ravel()[0]) if len(np.asarray(fr).ravel()) else n_frames
    # complete frames the data section holds
    word = 4 if scale < 0 else 2
    frame_bytes = (4 * npoints + analog_words) * word
    data_bytes = size - max(data_start - 1, 0) * 512
    in_file = data_bytes // frame_bytes if frame_bytes else n_frames
    big_file = last == 0xFFFF        # > 65535 frames: the header cannot hold the count

    def mismatch(fieldname, msg):
        if strict:
            raise MocapFormatError(msg, source=src, field=fieldname)
        format_warning(msg, source=src, field=fieldname, sink=warns)

    disagree = []
    if not big_file and header_frames != n_frames:
        disagree.append("header last frame")
    if parameter_frames != n_frames:
        disagree.append("POINT:FRAMES")
    if disagree:
        mismatch(" and ".join(disagree),
                 f"the header claims frames {first}..{last} ({header_frames} frames), "
                 f"POINT:FRAMES is {parameter_frames} and the data section holds {in_file} "
                 f"complete frames; reading {n_frames}")
    if n_frames == 0 and npoints:
        raise MocapFormatError("no complete frame in the data section", source=src,
                               field="POINT:FRAMES")

    units = _value(params, "POINT", "UNITS", ["mm"])
    unit = (units[0] if isinstance(units, (list, tuple)) and units else str(units or "mm"))
    unit = unit.strip().lower() or "mm"
    if unit not in _UNIT_TO_MM:
        mismatch("POINT:UNITS", f"unknown unit {unit!r}; taken as mm")
        unit = "mm"
    xyz = points[:3].transpose(2, 1, 0) * _UNIT_TO_MM[unit]        # (frames, n, 3)
    residuals = c["data"]["meta_points"]["residuals"] if "meta_points" in c["data"] else None
    if residuals is not None and np.size(residuals):
        bad = np.asarray(residuals)[0].T < 0                          # (frames, n)
        xyz[bad] = np.nan
    labels = [str(s).strip() for s in (_value(params, "POINT", "LABELS", []) or [])]
    if len(labels) < xyz.shape[1]:
        labels += [f"point{i + 1}" for i in range(len(labels), xyz.shape[1])]
    labels = labels[:xyz.shape[1]]
    rate = float(np.asarray(_value(params, "POINT", "RATE", [c["header"]["points"]["frame_rate"]])
                            ).ravel()[0])
    if not 0 < rate < np.inf:
        raise MocapFormatError(f"is {rate!r}; a positive finite rate expected", source=src,
                               field="POINT:RATE")

    analogs = np.asarray(c["data"]["analogs"], dtype=float)
    analog = analogs[0].T if analogs.ndim == 3 and analogs.shape[1] else np.zeros((0, 0))
    alabels = [str(s).strip() for s in (_value(params, "ANALOG", "LABELS", []) or [])]
    alabels = (alabels + [f"analog{i + 1}" for i in range(len(alabels), analog.shape[1])]
               )[:analog.shape[1]]
    arate_v = np.asarray(_value(params, "ANALOG", "RATE", [0.0]) or [0.0]).ravel()
    arate = float(arate_v[0]) if arate_v.size else 0.0
    if analog.shape[1] and not 0 < arate < np.inf:
        raise MocapFormatError(f"is {arate!r} with {analog.shape[1]} channels", source=src,
                               field="ANALOG:RATE")
    aunits = [str(s).strip() for s in (_value(params, "ANALOG", "UNITS", []) or [])]
    return C3DRecording(path=src, markers=xyz, labels=labels, rate=rate, analog=analog,
                        analog_labels=alabels, analog_rate=arate, analog_units=aunits,
                        point_units=unit, header_frames=header_frames,
                        parameter_frames=parameter_frames, warnings=warns)
