"""``arm-mocap convert``: recordings -> one MCAP bag per trial, ``session.yaml`` and
``task_stats.npz`` in the output directory.

Inputs: a session directory (the lab's scheme, see :mod:`arm_mocap.session`), files of a
session (``c#004.tsk``: the session in its directory is processed, only those trials are
written), or standalone NDI / C3D recordings (markers and analog only). At most one session
per output directory.

``session.yaml`` is written last (atomically), after every bag: its presence means the
conversion finished. ``task_stats.npz`` (sessions): for task K and curve C in
``planar_angles``, ``joint_angles``, ``emg_envelope``: ``taskK_C_mean``, ``taskK_C_sd``
(normalised time x channels; 101 points, EMG 1000), ``taskK_C_labels``; ``taskK_trials``,
``taskK_performance_times`` (s).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .bags import STAMP_OFFSET, clean_partials, write_trial_bag
from .errors import MocapError
from .io import parse_name, sniff
from .session import (place_on_session_clock, process_c3d_recordings, process_pair,
                      process_recording, process_session, session_summary)


def _classify(inputs):
    """(session directory or None, its files to convert or None for all, standalone files)."""
    session_dir, whole, files, standalone = None, False, [], []
    for raw in inputs:
        p = Path(raw)
        if not p.exists():
            raise MocapError("no such file or directory", source=str(p))
        if p.is_dir():
            named = sorted(q for q in p.iterdir() if q.is_file() and parse_name(q) is not None)
            if named and not any(parse_name(q).signal == "markers" for q in named):
                standalone += named          # ODAU files only: EMG-only recordings
                continue
            if not named:
                # not a session: every NDI (.n3d) or C3D recording in it, standalone
                found = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower()
                               in (".n3d", ".c3d"))
                if not found:
                    raise MocapError("neither a session (c#*.tsk, c#*.cal, ...) nor any "
                                     ".n3d / .c3d recording", source=str(p))
                standalone += found
                continue
            d = p
            whole = True
        elif parse_name(p) is not None and any(
                (parse_name(q) is not None and parse_name(q).kind == "calibration")
                for q in p.parent.iterdir()):
            d = p.parent
            files.append(p)
        else:
            standalone.append(p)
            continue
        if session_dir is not None and d.resolve() != session_dir.resolve():
            raise MocapError(f"a second session ({d}); convert one session per output "
                             "directory", source=str(session_dir))
        session_dir = d
    return session_dir, (None if whole else files), standalone


def save_task_stats(path, stats):
    arrays = {}
    for k, s in stats.items():
        arrays[f"task{k}_trials"] = np.array(s.trials)
        arrays[f"task{k}_performance_times"] = np.array(s.performance_times)
        for name, c in s.curves.items():
            arrays[f"task{k}_{name}_mean"] = c["mean"]
            arrays[f"task{k}_{name}_sd"] = c["sd"]
            arrays[f"task{k}_{name}_labels"] = np.array(s.labels[name])
    tmp = Path(str(path) + ".part.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def convert(inputs, out_dir, sequences="thesis", strict=False, stamp_offset=STAMP_OFFSET,
            fraction=0.05, progress=None, pairs=(), protocol=None, static=None,
            subject=None):
    """Convert; returns (summary dict, [bag paths]). ``pairs``: (marker file, analog file)
    of another lab's naming, each one recording (session.process_pair). ``protocol``: the
    marker protocol of a session (arm_mocap.protocols; default thesis18), read and checked
    before anything is converted; a C3D-labelled protocol (vicon_upper) reconstructs the C3D
    recordings given (``static``: the static trial, else the first recording). ``subject``:
    the subject's body (mass kg, height m, sex) for the session summary."""
    from .protocols import load_protocol

    if not inputs and not pairs:
        raise MocapError("no input given")
    proto = load_protocol(protocol or "thesis18")
    for markers, analog in pairs:
        for p in (markers, analog):
            if not Path(p).is_file():
                raise MocapError("no such file", source=str(p))
    session_dir, only, standalone = _classify(inputs) if inputs else (None, None, [])
    result = None
    c3d_files = [p for p in standalone if sniff(p) == "c3d"]
    if proto.for_c3d and not proto.for_ndi and not c3d_files:
        what = str(session_dir) if session_dir is not None else "no C3D recording"
        raise MocapError(f"protocol {proto.name} reconstructs C3D recordings; given {what}",
                         source=proto.source)
    if protocol is not None and c3d_files:      # named: reconstruct the C3D recordings
        not_c3d = [p for p in standalone if sniff(p) != "c3d"]
        if session_dir is not None or not_c3d:
            what = str(session_dir) if session_dir is not None else ", ".join(map(str, not_c3d))
            raise MocapError(f"convert C3D recordings with protocol {proto.name} on their own; "
                             f"given {what} too", source=proto.source)
        if static is not None and not Path(static).is_file():
            raise MocapError("no such static trial", source=str(static))
        result = process_c3d_recordings(standalone, proto, static=static,
                                        sequences=sequences, fraction=fraction, strict=strict)
        standalone = []
    elif static is not None:
        raise MocapError("--static names the static trial of C3D recordings (with a C3D "
                         "protocol such as vicon_upper); an NDI session has its c#*.cal")
    if session_dir is not None:
        result = process_session(session_dir, sequences=sequences, strict=strict,
                                 fraction=fraction, protocol=proto)
        if only is not None:
            wanted = {parse_name(p).trial_id for p in only}
            result.trials = [t for t in result.trials if t.file_id in wanted]
    recordings = []
    used = {t.name for t in result.trials} if result else set()
    singles = [(p, None) for p in standalone] + [tuple(pair) for pair in pairs]
    for p, analog in singles:
        tr = (process_recording(p, strict=strict) if analog is None
              else process_pair(p, analog, strict=strict))
        base, i = tr.name, 2
        while tr.name in used:
            tr.name = f"{base}_{i}"
            i += 1
        used.add(tr.name)
        recordings.append(tr)
    place_on_session_clock((result.trials if result else []) + recordings, stamp_offset)
    record = session_summary(result, recordings, stamp_offset=stamp_offset,
                             sequences=sequences)
    if subject:
        record.subject = {k: v for k, v in dict(subject).items() if v is not None}
        record.validate()
    summary, text = record.to_dict(), record.to_yaml()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clean_partials(out)
    bags = []
    for tr in (result.trials if result else []) + recordings:
        bags.append(write_trial_bag(out, tr, text, stamp_offset=tr.stamp_offset))
        if progress:
            progress(tr, bags[-1])
    if result is not None and result.task_stats:
        save_task_stats(out / "task_stats.npz", result.task_stats)
    tmp = out / ".session.yaml.part"
    tmp.write_text(text)
    os.replace(tmp, out / "session.yaml")
    return summary, bags
