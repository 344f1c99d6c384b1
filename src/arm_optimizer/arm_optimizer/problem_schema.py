"""The problem file's layout (problems/*.yaml), checked field by field before anything is built.

One validation layer for the format: :func:`validate` walks a parsed definition against
:data:`SCHEMA` and raises :class:`~arm_optimizer.problem.ProblemError` naming the first bad
field by its path (``ga.mutation_rate``, ``path_constraints[0].lower``) and, when the text is
given, its line. Types, finiteness and ranges are checked here; what needs the model (the
number of coordinates, joint names, parameter names) is checked where the model is loaded
(definitions.build_problem, problem.OptimalControlProblem).

The GA's ranges are GAOptions' own (ga/options.py): :func:`validate` builds a GAOptions from
the ``ga`` mapping, so the two cannot drift.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import yaml

from .errors import ProblemError
from .problem import TRANSCRIPTIONS

MAX_NODES = 2000                 # control nodes (the thesis used 51)
MAX_STEPS_PER_INTERVAL = 512     # RK4 steps per control interval


class _Bad(Exception):
    """A field's complaint, before its path and line are known."""


# ---- field checkers: value -> value, or raise _Bad ----------------------------------------
def number(lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _Bad(f"must be a number, got {v!r}")
        if isinstance(v, int) and abs(v) > 1e300:       # beyond a float: not a measurement
            raise _Bad(f"must be finite, got a number of {len(str(abs(v)))} digits")
        if not math.isfinite(v):
            raise _Bad(f"must be finite, got {v!r}")
        if integer and v != int(v):
            raise _Bad(f"must be a whole number, got {v!r}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise _Bad(f"must be {'>' if lo_open else '>='} {lo}, got {v!r}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise _Bad(f"must be {'<' if hi_open else '<='} {hi}, got {v!r}")
        return int(v) if integer else v
    return check


def string(*choices):
    def check(v):
        if not isinstance(v, str):
            raise _Bad(f"must be text, got {v!r}")
        if choices and v not in choices:
            raise _Bad(f"must be one of {', '.join(choices)}, got {v!r}")
        return v
    check.choices = choices      # a word-valued field (arm-optimize --set NAME=WORD)
    return check


def boolean(v):
    if isinstance(v, bool) or (isinstance(v, (int, float)) and v in (0, 1)):
        return bool(v)
    raise _Bad(f"must be true or false, got {v!r}")


def numbers(length=None, allow_null=False, **bounds):
    item = number(**bounds)

    def check(v):
        if not isinstance(v, list):
            raise _Bad(f"must be a list of numbers, got {v!r}")
        if length is not None and len(v) != length:
            raise _Bad(f"must have {length} values, got {len(v)}")
        out = []
        for i, x in enumerate(v):
            if x is None and allow_null:
                out.append(None)
                continue
            try:
                out.append(item(x))
            except _Bad as exc:
                raise _Bad(f"[{i}] {exc}") from None
        return v
    return check


def number_or_numbers(**bounds):
    """One number for every entry, or a list with one per entry (control bounds)."""
    one, many = number(**bounds), numbers(**bounds)

    def check(v):
        return many(v) if isinstance(v, list) else one(v)
    return check


@dataclass
class Mapping:
    fields: dict
    required: tuple = ()
    other: Callable | None = None  # the checker of keys beyond ``fields`` (None: refused)
    check: Callable | None = None  # a whole-mapping check after the fields (raises _Bad)


@dataclass
class ListOf:
    item: object


def _final_time(d):
    lo, hi = d.get("lower", 0.1), d.get("upper", 3.0)
    if not lo < hi:
        raise _Bad(f"lower ({lo}) must be below upper ({hi})")


def _bounds(*pairs):
    def check(d):
        for lo_key, hi_key in pairs:
            if lo_key not in d or hi_key not in d:
                continue
            lo, hi = d[lo_key], d[hi_key]
            los = lo if isinstance(lo, list) else [lo]
            his = hi if isinstance(hi, list) else [hi]
            if len(los) > 1 and len(his) > 1 and len(los) != len(his):
                raise _Bad(f"{lo_key} has {len(los)} values and {hi_key} {len(his)}")
            n = max(len(los), len(his))
            pairs_ = zip(los * n if len(los) == 1 else los, his * n if len(his) == 1 else his)
            if not all(a < b for a, b in pairs_):
                raise _Bad(f"{lo_key} ({lo}) must be below {hi_key} ({hi})")
    return check


def _reaction(d):
    joints, weights = d.get("joints", []), d.get("weights", [])
    if len(weights) != len(joints):
        raise _Bad(f"weights has {len(weights)} rows for {len(joints)} joints (one "
                   "[tension, shear] pair per joint)")


def _reference(d):
    tau = d["tau"]
    if len(tau) < 2 or tau[0] != 0 or tau[-1] != 1 or \
            any(b <= a for a, b in zip(tau, tau[1:])):
        raise _Bad("tau must increase strictly from 0 to 1 (normalised time)")
    rows = d.get("positions")
    columns = [rows] if rows is not None else list(d["coordinates"].values())
    for values in columns:
        if len(values) != len(tau):
            raise _Bad(f"{len(values)} reference values for {len(tau)} times")
    if rows is not None and any(len(r) not in (2, 3) or len(r) != len(rows[0]) for r in rows):
        raise _Bad("positions: rows of 2 or 3 coordinates, all alike")


def through_error(postures, at):
    """What is wrong with ``sqp.through``'s postures and times, or None: the one check of
    them, by this schema and by transcription.InitialStates (which code builds directly)."""
    if len(postures) != len(at):
        return f"{len(postures)} postures for {len(at)} times (one time per posture)"
    if not all(math.isfinite(t) and 0 < t < 1 for t in at) or \
            any(b <= a for a, b in zip(at, at[1:])):
        return f"at: times must increase strictly inside (0, 1), got {list(at)}"
    return None


#: why a start through postures needs the interpolation (the schema's and InitialStates')
THROUGH_NEEDS_INTERPOLATE = ("through needs initial_states: interpolate (the postures are "
                             "what the interpolation passes through)")


def _through(d):
    problem = through_error(d["postures"], d["at"])
    if problem:
        raise _Bad(problem)


def _sqp(d):
    if "through" in d and d.get("initial_states", "simulate") != "interpolate":
        raise _Bad(THROUGH_NEEDS_INTERPOLATE)


_FINITE = number()
_POSITIVE = number(lo=0.0, lo_open=True)
_NON_NEGATIVE = number(lo=0.0)

SCHEMA = Mapping({
    "name": string(),
    # a built-in problem this one starts from (definitions.expand_extends): its fields, with
    # ga, sqp and params merged key by key and every other field replaced by this file's
    "extends": string(),
    "description": string(),
    # the thesis task (section 5.2.4) the problem predicts, for the comparison with trials
    "task": number(lo=1, hi=9, integer=True),
    "model": string(),
    "muscle_law": string("hill", "hill_smooth"),
    # first-order activation dynamics: the activations become states (x0 then has
    # 2n + muscles values), the controls are the excitations (arm_model.mechanics.activation)
    "activation_dynamics": boolean,
    "params": Mapping({}, other=number()),          # names are the model's (checked there)
    "nodes": number(lo=2, hi=MAX_NODES, integer=True),
    "x0": numbers(),
    "terminal": Mapping({
        "kind": string("end_effector", "state"),
        "target_posture": numbers(),
        "target": numbers(allow_null=True),
        "weight": _NON_NEGATIVE,
        "rest": string("end_effector", "joints"),
    }),
    "controls": Mapping({
        "lower": number_or_numbers(), "upper": number_or_numbers(),
        "strict_lower": number_or_numbers(), "strict_upper": number_or_numbers(),
        "resolution": _POSITIVE,
    }, check=_bounds(("lower", "upper"), ("strict_lower", "strict_upper"))),
    "final_time": Mapping({"lower": _POSITIVE, "upper": _POSITIVE, "resolution": _POSITIVE},
                          check=_final_time),
    "path_constraints": ListOf(Mapping({
        "coordinate": string(), "lower": _FINITE, "upper": _FINITE, "name": string(),
    }, required=("coordinate", "lower", "upper"), check=_bounds(("lower", "upper")))),
    "joint_limits": string("coordinate_ranges"),
    "path_weight": _NON_NEGATIVE,
    "objective": Mapping({
        "final_time": Mapping({"weight": _NON_NEGATIVE,
                               "power": number(lo=1, hi=8, integer=True)}),
        "joint_reaction": Mapping({
            "weight": _NON_NEGATIVE,
            "form": string("listing", "linear"),
            "joints": ListOf(string()),
            "weights": ListOf(numbers(length=2, lo=0.0)),
        }, required=("joints", "weights"), check=_reaction),
        "effort": Mapping({"weight": _NON_NEGATIVE, "exponent": number(lo=2.0, hi=16.0),
                           "controls": ListOf(string())}),
        "angle_jerk": Mapping({"weight": _NON_NEGATIVE, "coordinates": ListOf(string())}),
        "hand_jerk": Mapping({"weight": _NON_NEGATIVE}),
        "torque_change": Mapping({"weight": _NON_NEGATIVE}),
        "mechanical_work": Mapping({"weight": _NON_NEGATIVE, "smoothing": _POSITIVE}),
        "cost_of_time": Mapping({"weight": _NON_NEGATIVE, "half_time": _POSITIVE}),
        "state_tracking": Mapping({"weight": _NON_NEGATIVE, "tau": numbers(lo=0.0, hi=1.0),
                                   "coordinates": Mapping({}, other=numbers())},
                                  required=("tau", "coordinates"), check=_reference),
        "marker_tracking": Mapping({"weight": _NON_NEGATIVE, "tau": numbers(lo=0.0, hi=1.0),
                                    "positions": ListOf(numbers())},
                                   required=("tau", "positions"), check=_reference),
    }),
    # where the task came from when it is a subject's (arm_compare.subject): the trials, their
    # mean start (posture, rates) and end posture (rad, rad/s) and durations (s); a record
    # only, x0 and terminal carry what the problem solves
    "subject": Mapping({
        "task": number(lo=1, hi=9, integer=True), "trials": ListOf(string()),
        "joints": ListOf(string()), "start_posture": numbers(), "start_rate": numbers(),
        "end_posture": numbers(), "duration": _POSITIVE, "durations": numbers(lo=0.0),
        "start_postures_deg": ListOf(numbers()), "end_postures_deg": ListOf(numbers()),
        # the body the model was scaled to (arm_model.scaling; params carries the values)
        "body": Mapping({"mass": _POSITIVE, "height": number(lo=0.0, lo_open=True),
                         "sex": string("male", "female"),
                         "lengths": Mapping({}, other=_POSITIVE), "table": string(),
                         "strength": string("none", "mass")}),
    }),
    "steps_per_interval": number(lo=1, hi=MAX_STEPS_PER_INTERVAL, integer=True),
    # the direct transcription (transcription.py): its steps or mesh intervals per control
    # interval are steps_per_interval
    "transcription": string(*TRANSCRIPTIONS),
    "ga": Mapping({
        "population": number(lo=2, hi=100000, integer=True),
        "mutation_rate": _FINITE, "mean_crossovers": _FINITE,
        "i_max": number(integer=True), "d_max": _FINITE, "n_g": number(integer=True),
        "max_generations": number(lo=0, hi=10 ** 6, integer=True),
    }),
    "sqp": Mapping({
        "method": string("hybrid", "multistart", "ga-sqp"),
        "initial_states": string("simulate", "interpolate", "bounds"),
        # postures (joint positions) the interpolated start passes through, at normalised
        # times (transcription.InitialStates): a swing-first guess
        "through": Mapping({"postures": ListOf(numbers()),
                            "at": numbers(lo=0.0, hi=1.0, lo_open=True, hi_open=True)},
                           required=("postures", "at"), check=_through),
        "fine_restart": string("warm", "cold"),
        "barrier": string("monotone", "adaptive"),
        "hessian": string("exact", "limited-memory"),
        "life": string("constrained", "penalised"),
        "finish": string("constrained", "slsqp"),
        "hybrid": boolean, "compiled": boolean,
        "n_sqp": number(lo=0, hi=10 ** 5, integer=True),
        "final_iterations": number(lo=0, hi=10 ** 6, integer=True),
        "final_candidates": number(lo=1, hi=10 ** 4, integer=True),
        "starts": number(lo=1, hi=10 ** 6, integer=True),
        "max_steps_per_interval": number(lo=1, hi=MAX_STEPS_PER_INTERVAL, integer=True),
        "life_steps_per_interval": number(lo=1, hi=MAX_STEPS_PER_INTERVAL, integer=True),
    }, check=_sqp),
}, required=("model",))


def key_lines(text):
    """{path: line number} of every key of a YAML mapping text (for the messages); {} if
    the text does not compose."""
    try:
        root = yaml.compose(text)
    except yaml.YAMLError:
        return {}
    lines = {}

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                p = f"{path}.{k.value}" if path else str(k.value)
                lines[p] = k.start_mark.line + 1
                walk(v, p)
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                p = f"{path}[{i}]"
                lines[p] = v.start_mark.line + 1
                walk(v, p)

    walk(root, "")
    return lines


def validate(spec, where="problem", text=None):
    """Check a parsed problem definition against :data:`SCHEMA` (module docstring)."""
    lines = key_lines(text) if text else {}
    _walk(SCHEMA, spec, "", where, lines)
    if isinstance(spec.get("ga"), dict):
        ga_options(spec["ga"], where, lines)
    return spec


def check_section(name, value, where="problem"):
    """Check one top-level field or section (``nodes``, ``ga``, ``sqp``) given as an
    override or after overrides were merged into it; returns it."""
    _walk(SCHEMA.fields[name], value, name, where, {})
    if name == "ga":
        ga_options(value, where)
    return value


def ga_options(ga, where="problem", lines=None, seed=0):
    """GAOptions from a ``ga`` mapping: its ranges checked by GAOptions itself, a violation
    reported as the field's ProblemError."""
    from .ga import GAOptions

    _walk(SCHEMA.fields["ga"], ga, "ga", where, lines or {})
    kw = {k: ga[k] for k in SCHEMA.fields["ga"].fields if k in ga}
    for k in ("population", "i_max", "n_g", "max_generations"):
        if k in kw:
            kw[k] = int(kw[k])
    try:
        return GAOptions(seed=seed, **kw).validate()
    except ValueError as exc:      # "GAOptions.mutation_rate must be in [0, 0.5]"
        msg = str(exc)
        field = msg.split()[0].rpartition(".")[2] if msg.startswith("GAOptions.") else ""
        raise _error(where, f"ga.{field}" if field else "ga", lines or {},
                     msg.partition(" ")[2] if field else msg) from None


def _error(where, path, lines, message):
    line = lines.get(path)
    at = f" (line {line})" if line else ""
    return ProblemError(f"{where}: {path}{at}: {message}")


def _walk(schema, value, path, where, lines):
    if isinstance(schema, Mapping):
        if not isinstance(value, dict):
            raise _error(where, path or "the file", lines,
                         f"must be a mapping, got {value!r}")
        for key in schema.required:
            if key not in value:
                raise _error(where, path or "the file", lines, f"missing '{key}'")
        for key, v in value.items():
            p = f"{path}.{key}" if path else str(key)
            if key in schema.fields:
                _walk(schema.fields[key], v, p, where, lines)
            elif schema.other is not None:
                _walk(schema.other, v, p, where, lines)
            else:
                raise _error(where, p, lines, f"unknown key; known: "
                             f"{', '.join(sorted(schema.fields))}")
        if schema.check is not None:
            try:
                schema.check(value)
            except _Bad as exc:
                raise _error(where, path or "the file", lines, str(exc)) from None
    elif isinstance(schema, ListOf):
        if not isinstance(value, list):
            raise _error(where, path, lines, f"must be a list, got {value!r}")
        for i, v in enumerate(value):
            _walk(schema.item, v, f"{path}[{i}]", where, lines)
    else:
        try:
            schema(value)
        except _Bad as exc:
            raise _error(where, path, lines, str(exc)) from None
