"""Fuzz targets: the suite's readers of untrusted input, fed mutated real inputs.

Shared by ``tests/test_fuzz.py`` (a few hundred seeded cases per target in the normal test
run) and ``bench/fuzz.py`` (as long as one likes, each case in a guarded child process).

A :class:`Target` has seed inputs (real files of its format, or requests that the suite
accepts), and ``run(data)``, which hands one input to the reader exactly as the suite's
command-line tools read a file. An input is *accepted* (the reader returned), *rejected*
(the reader raised its format's clean error: :class:`MocapError`, :class:`GraphError`,
:class:`ModelError`, :class:`ProblemError`, each naming the file and field) or a *defect*
(anything else: another exception, a crash, a hang). For C3D a rejection that only the
child-process guard of ``read_c3d`` produced (ezc3d crashed or hung) is a defect too: the
parameter section check should have caught it first.

Mutations (:func:`mutate`, seeded): bit flips, interesting bytes (0, 0x7f, 0x80, 0xff),
inserted, deleted, duplicated and truncated spans, splices of two seeds; for text formats
also token replacements by hostile values (``nan``, ``1e309``, ``9^9^9``, huge counts,
wrong YAML types, non-UTF-8 bytes) and line deletions or duplications.
"""
from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Optional

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
MODELS = ROOT / "src" / "arm_model" / "arm_model" / "models"
PROBLEMS = ROOT / "src" / "arm_optimizer" / "arm_optimizer" / "problems"
PATH_FIXTURES = ROOT / "src" / "arm_model" / "test" / "data"

INTERESTING_BYTES = (0x00, 0x01, 0x7F, 0x80, 0xFF, 0x20, 0x0A)
HOSTILE_TOKENS = (
    "nan", ".nan", "NaN", "inf", "-inf", ".inf", "Infinity", "1e309", "-1e309", "-1", "0",
    "-0", "1e-320", "3.4e38", "-3.4e38", "99999999999999999999", "1.8e301", "9^9^9",
    "2**99999", "10**400", "true", "false", "null", "~", "[]", "{}", "[1, 2]", "[[1], [2, 3]]",
    '"x"', "''", "*x", "&x", "!!binary", "?", ":", "-", "#", "'", '"', "\t", "\x00",
    "\xe9", "x" * 300, "1" * 400, "(", ")", "sin(", "q1**q1", "1/0", "zoo",
)
#: values a structured mutation puts at one place of a YAML document (wrong types, sizes
#: beyond int64, non-finite numbers, empty and deep containers)
HOSTILE_VALUES = (
    [1], {"a": 1}, [[1, 2]], {1e9: "x"}, float("inf"), float("-inf"), float("nan"), True,
    None, 2 ** 70, -2 ** 70, -1, 0, 1.5, 1e20, -1e20, "x", "", [], {}, "x" * 300,
    [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], {"weight": [1]},
)
TOKEN = re.compile(rb"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?|[A-Za-z_]\w*|[^\s\w]")


@dataclass
class Target:
    name: str
    seeds: Callable[[], list]          # list of bytes
    run: Callable[[bytes], object]     # raises a clean error to reject
    clean: Callable[[], tuple]         # the clean error types (imported lazily)
    text: bool = False
    hot: Optional[Callable[[bytes], tuple]] = None    # (start, end) mutated more often
    # (the header of an NDI file, the parameter section of a C3D file)
    guard_defect: Callable[[str], bool] = lambda message: False
    tree: bool = False     # a YAML document: also mutated in its structure (tree_mutation)


class Defect(Exception):
    """An input the reader did not handle cleanly (the message says how)."""


_INPUT_FILE = re.compile(r"\S*fuzz_\w+\.\w+")


def outcome(target, data):
    """("accepted" | "rejected", detail) for one input; raises :class:`Defect` otherwise."""
    clean = target.clean()
    try:
        target.run(data)
    except clean as exc:
        message = _INPUT_FILE.sub("<input>", str(exc))     # the temporary file's name
        if target.guard_defect(message):
            raise Defect(f"guard only: {message}") from None
        return "rejected", message
    except Exception as exc:  # noqa: BLE001 - what a fuzz target exists to find
        raise Defect(f"{type(exc).__name__}: {_INPUT_FILE.sub('<input>', str(exc))}") from exc
    return "accepted", ""


def tree_mutation(rng, data):
    """``data`` (a YAML document) with the value at one place of its tree (a mapping's
    value or key, a sequence's item, chosen by ``rng``) replaced by one of HOSTILE_VALUES;
    ``data`` itself when it is not a YAML mapping or sequence."""
    import yaml

    try:
        doc = yaml.safe_load(data)
    except Exception:  # noqa: BLE001 - not YAML: nothing to mutate structurally
        return data
    if not isinstance(doc, (dict, list)):
        return data
    places = []

    def walk(node):
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for k, v in items:
            places.append((node, k))
            if isinstance(v, (dict, list)):
                walk(v)
    walk(doc)
    if not places:
        return data
    node, k = rng.choice(places)
    value = rng.choice(HOSTILE_VALUES)
    if isinstance(node, dict) and rng.random() < 0.15:
        node[value if isinstance(value, (int, float, str, bool)) or value is None
             else str(value)] = node.pop(k)          # a key of the wrong type
    else:
        node[k] = value
    try:
        return yaml.safe_dump(doc, sort_keys=False).encode()
    except Exception:  # noqa: BLE001 - a value safe_dump cannot write
        return data


def mutate(rng, data, seeds, text=False, hot=None, tree=False):
    """One mutation of ``data`` (bytes), 1-4 operators stacked; ``rng`` a random.Random;
    ``tree``: a YAML document, also mutated in its structure (:func:`tree_mutation`)."""
    if tree and rng.random() < 0.4:
        return tree_mutation(rng, data)
    b = bytearray(data)
    for _ in range(rng.choice((1, 1, 1, 2, 2, 3, 4))):
        ops = ["flip", "byte", "insert", "delete", "duplicate", "truncate", "splice"]
        if text:
            ops += ["token"] * 6 + ["line"] * 2
        op = rng.choice(ops)
        n = len(b)
        if hot is not None and n and rng.random() < 0.7:
            lo, hi = hot(bytes(b))
            lo, hi = max(0, min(lo, n - 1)), max(1, min(hi, n))
        else:
            lo, hi = 0, max(n, 1)
        i = rng.randrange(lo, hi) if hi > lo else 0
        if op == "flip" and n:
            b[i % n] ^= 1 << rng.randrange(8)
        elif op == "byte" and n:
            b[i % n] = rng.choice(INTERESTING_BYTES + (rng.randrange(256),))
        elif op == "insert":
            b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == "delete" and n:
            del b[i:i + rng.randint(1, 64)]
        elif op == "duplicate" and n:
            j = min(n, i + rng.randint(1, 64))
            b[j:j] = b[i:j]
        elif op == "truncate" and n:
            del b[rng.randrange(n):]
        elif op == "splice":
            other = rng.choice(seeds)
            if other:
                k = rng.randrange(len(other))
                b = b[:i] + bytearray(other[k:k + rng.randint(1, 512)]) + b[i:]
        elif op == "token":
            tokens = list(TOKEN.finditer(bytes(b)))
            if tokens:
                t = rng.choice(tokens)
                new = rng.choice(HOSTILE_TOKENS).encode("utf-8", "surrogateescape") \
                    if rng.random() < 0.8 else bytes([rng.randrange(128, 256)])
                b[t.start():t.end()] = new
        elif op == "line":
            lines = bytes(b).split(b"\n")
            k = rng.randrange(len(lines))
            if rng.random() < 0.5:
                del lines[k]
            else:
                lines.insert(k, lines[k])
            b = bytearray(b"\n".join(lines))
    return bytes(b)


# ---------------------------------------------------------------------------- the targets

def _tmpfile(data, suffix):
    fd, name = tempfile.mkstemp(suffix=suffix, prefix="fuzz_")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    return Path(name)


def _mocap_errors():
    from arm_mocap.errors import MocapError
    return (MocapError,)


def _graph_errors():
    from arm_model.errors import GraphError, ModelError
    return (GraphError, ModelError)


def _problem_errors():
    from arm_model.errors import GraphError, ModelError
    from arm_optimizer.problem import ProblemError
    return (ProblemError, GraphError, ModelError)


def _ndi_seeds():
    import numpy as np
    from arm_mocap.io.ndi import ndi_bytes

    files = sorted((SHARED / "optotrak").glob("*.n3d"))
    seeds = [p.read_bytes() for p in files if p.stat().st_size < 100_000]
    rng = np.random.default_rng(0)
    emg = rng.normal(size=(300, 4))
    emg[5, 1] = np.nan
    seeds.append(ndi_bytes(emg, frequency=900.0, kind="analog"))
    return seeds


def _ndi_run(data):
    import warnings
    from arm_mocap.io.ndi import parse_ndi

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # a MocapFormatWarning is an accepted file
        return parse_ndi(data, source="fuzz.n3d")


def _c3d_seeds():
    return [(SHARED / "c3d" / "Optotrak.c3d").read_bytes()]


def _c3d_hot(data):
    """The parameter section (where ezc3d is fragile)."""
    if len(data) < 512 or data[0] < 2:
        return 0, len(data)
    start = (data[0] - 1) * 512
    n = data[start + 2] if start + 2 < len(data) else 1
    return 0, min(len(data), start + max(n, 1) * 512)


def _c3d_run(data):
    from arm_mocap.io.c3d import read_c3d
    import warnings

    path = _tmpfile(data, ".c3d")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return read_c3d(path)
    finally:
        path.unlink()


def _c3d_guard(message):
    return "ezc3d crashed" in message or "did not finish" in message


def _graph_run(fmt):
    def run(data):
        from arm_model.model import ModelSpec, parse_graph, read_graph_text

        path = _tmpfile(data, ".graph" if fmt == "dynaflex" else ".yaml")
        try:
            text = read_graph_text(path)
        finally:
            path.unlink()
        graph, controls, section = parse_graph(text, fmt=fmt, name="fuzz", source="fuzz")
        # the model section as build_model reads it before any derivation: its values and
        # its muscle laws
        spec = ModelSpec.from_dict(dict(section), name="fuzz", source="fuzz")
        return graph, controls, spec, spec.muscle_laws("fuzz")
    return run


def _dynaflex_seeds():
    return [p.read_bytes() for p in sorted(MODELS.glob("*.graph"))]


def _yaml_graph_seeds():
    from arm_model.graph.yaml_format import graph_to_yaml
    from arm_model.model import parse_graph

    from arm_model.model import osim_yaml_text

    seeds = [(MODELS / f"{n}.graph.yaml").read_bytes() for n in ("bio_arm_spatial",
                                                                 "bio_arm_3pt")]
    for p in sorted(MODELS.glob("*.graph")):
        graph, controls, _ = parse_graph(p.read_text(), name=p.stem, source=p.name)
        seeds.append(graph_to_yaml(graph, controls).encode())
    # conditional and moving via points (the .osim fixtures, in the YAML form, with their
    # model sections)
    for p in sorted(PATH_FIXTURES.glob("pendulum_*.osim")):
        seeds.append(osim_yaml_text(p.read_text(), p.name)[1].encode())
    # a graph with a built-in model file as its model: section (laws, ranges, bounds)
    import yaml

    from arm_model.model import read_model_file

    graph = yaml.safe_load((MODELS / "bio_arm_3pt.graph.yaml").read_text())
    model = {k: v for k, v in read_model_file("bio_arm_3pt").items() if k != "graph"}
    seeds.append(yaml.safe_dump({**graph, "model": model}, sort_keys=False).encode())
    return seeds


def _problem_seeds():
    return [(PROBLEMS / f"{n}.yaml").read_bytes()
            for n in ("planar_min_time", "bio_reach", "bio_lift")]


def _problem_run(data):
    from arm_optimizer.definitions import load_definition

    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:       # as arm-optimize --problem-file reads a file
        from arm_optimizer.problem import ProblemError
        raise ProblemError(f"not UTF-8 text (byte {exc.start})") from None
    return load_definition(problem_yaml=text)


@lru_cache(maxsize=None)
def _planar_model():
    from arm_model.model import load_builtin
    return load_builtin("planar_manipulator")


def _eval_seeds():
    return [b'{"x": [[0.1, 0.2, 0.0, 0.0]], "u": [[1.0, -1.0]]}',
            b'{"x": [[0.1, 0.2, 0.3, 0.4], [1, 2, 3, 4]], "u": [[0, 0], [5, 5]], '
            b'"jacobians": true}',
            b'{"x": [0, 1, 0, 0], "u": [2, 3], "params": {"m1": 2.0}}']


def _eval_run(data):
    from arm_model.requests import evaluate_request
    return evaluate_request(_planar_model(), data)


def _protocol_errors():
    from arm_mocap.errors import MocapError
    return (MocapError,)


def _protocol_seeds():
    from importlib.resources import files
    root = files("arm_mocap.protocols")
    return [(root / f"{n}.yaml").read_bytes() for n in ("thesis18", "vicon_upper",
                                                        "thesis18_isb")]


def _protocol_run(data):
    from arm_mocap.protocols import load_protocol
    path = _tmpfile(data, ".yaml")
    try:
        return load_protocol(path)
    finally:
        path.unlink()


def _record_errors():
    from arm_records.bagio import RecordError
    return (RecordError,)


def _session_seeds():
    from arm_compare import synthetic as syn
    trials = [syn.trial_entry("trial_001_task1", 201), syn.trial_entry("t2", 150, task=7),
              syn.trial_entry("calibration", 90, kind="calibration"),
              syn.trial_entry("t3", 120, movement=False)]
    return [syn.session_summary(trials).to_yaml().encode(),
            syn.session_summary(trials[:1]).to_yaml().encode()]


def _result_seeds():
    from arm_compare import synthetic as syn
    from arm_records.prediction import PredictionSummary
    summary = syn.predicted_result().summary()
    return [PredictionSummary.from_dict({**summary, "coordinates": ["q1", "q2"],
                                         "controls": ["u1", "u2"]}).to_yaml().encode(),
            PredictionSummary(problem="bio_lift", task=7).to_yaml().encode()]


def _record_run(kind):
    def run(data):
        from arm_records.bagio import RecordError
        from arm_records.prediction import PredictionSummary
        from arm_records.session import SessionSummary

        cls = {"session": SessionSummary, "result": PredictionSummary}[kind]
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:   # a std_msgs/String carries UTF-8 text
            raise RecordError(f"not UTF-8 text (byte {exc.start})") from None
        rec = cls.from_yaml(text)
        again = cls.from_yaml(rec.to_yaml())  # what is accepted writes and reads back
        if again.to_yaml() != rec.to_yaml():
            raise AssertionError("an accepted summary does not read back the same")
        if kind == "session":
            rec.trial(bag_name="trial_001_task1", frames=201)
            for tr in rec.trials:
                if tr.movement is not None:
                    tr.movement.interval()
        return rec
    return run


TARGETS = {t.name: t for t in (
    Target("ndi", _ndi_seeds, _ndi_run, _mocap_errors, hot=lambda data: (0, 64)),
    Target("c3d", _c3d_seeds, _c3d_run, _mocap_errors, hot=_c3d_hot,
           guard_defect=_c3d_guard),
    Target("dynaflex", _dynaflex_seeds, _graph_run("dynaflex"), _graph_errors, text=True),
    Target("yaml_graph", _yaml_graph_seeds, _graph_run("yaml"), _graph_errors, text=True,
           tree=True),
    Target("problem", _problem_seeds, _problem_run, _problem_errors, text=True,
           tree=True),
    Target("eval_json", _eval_seeds, _eval_run, _graph_errors, text=True),
    Target("session_summary", _session_seeds, _record_run("session"), _record_errors,
           text=True, tree=True),
    Target("protocol", _protocol_seeds, _protocol_run, _protocol_errors, text=True,
           tree=True),
    Target("result_summary", _result_seeds, _record_run("result"), _record_errors, text=True,
           tree=True),
)}


def cases(target, seed, count):
    """``count`` seeded inputs of ``target``: the seeds themselves first, then mutations."""
    import random

    rng = random.Random(seed)
    seeds = target.seeds()
    out = list(seeds[:count])
    while len(out) < count:
        out.append(mutate(rng, rng.choice(seeds), seeds, target.text, target.hot,
                          target.tree))
    return out
