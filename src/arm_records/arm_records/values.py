"""One vocabulary of value checks, for every way a value enters the suite: command-line
options (through :func:`arg`), file schemas and ROS request fields. A check takes the value
and the name it is known by where it entered (``--grid``, ``grid_points``, ``sqp.n_sqp``)
and returns the value, or raises :class:`ValueProblem` naming both, so that a value means
the same and is refused the same way wherever it comes from.

The limits on sizes are stated here once (:data:`LIMITS`); the docs and the messages quote
them from here.
"""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

#: the largest sizes a request may ask for (beyond them the work would exhaust a machine of
#: the suite's size, 2 cores and 24 GB, before it ended)
LIMITS = {
    "grid_points": 100_000,      # points of a normalised-time grid (arm-compare --grid)
    "batch": 1_000_000,          # states in one evaluation (arm-model eval, model_server)
    "population": 100_000,       # GA population
    "nodes": 10_000,             # control nodes of a problem
    "seed": 2 ** 32 - 1,         # numpy's seeds
}


class ValueProblem(ValueError):
    """A value refused: the message names the value's name and what is wrong."""


def number(value, name, lo=None, hi=None, lo_open=False, hi_open=False):
    """A finite real number (a bool is not one) within [lo, hi] (``lo_open``/``hi_open``:
    the bound itself excluded)."""
    if isinstance(value, bool):
        raise ValueProblem(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueProblem(f"{name} must be a number, got {value!r:.60}") from None
    except OverflowError:
        raise ValueProblem(f"{name}: {value!r:.40} is too large") from None
    if not math.isfinite(v):
        raise ValueProblem(f"{name} must be a finite number, got {value!r:.60}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueProblem(f"{name} must be {'>' if lo_open else '>='} {lo}, got {value}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValueProblem(f"{name} must be {'<' if hi_open else '<='} {hi}, got {value}")
    return v


def positive(value, name):
    """A finite number > 0."""
    return number(value, name, lo=0.0, lo_open=True)


def fraction(value, name):
    """A number strictly between 0 and 1."""
    return number(value, name, lo=0.0, hi=1.0, lo_open=True, hi_open=True)


def count(value, name, lo=0, hi=None, limit=None):
    """An integer within [lo, hi] (``limit``: a key of :data:`LIMITS` as hi). An integral
    float (3.0) is taken; 3.5, a bool or a string of anything but digits is not."""
    if limit is not None:
        hi = LIMITS[limit]
    if isinstance(value, bool):
        raise ValueProblem(f"{name} must be an integer, got {value!r}")
    if isinstance(value, str):
        text = value.strip()
        if not text.lstrip("+-").isdigit():
            raise ValueProblem(f"{name} must be an integer, got {value!r:.60}")
        v = int(text)
    elif isinstance(value, int):
        v = int(value)
    else:
        try:
            f = float(value)
        except (TypeError, ValueError, OverflowError):
            raise ValueProblem(f"{name} must be an integer, got {value!r:.60}") from None
        if not (math.isfinite(f) and f == int(f)):
            raise ValueProblem(f"{name} must be an integer, got {value!r:.60}")
        v = int(f)
    if v < lo or (hi is not None and v > hi):
        bound = f"from {lo} to {hi}" if hi is not None else f">= {lo}"
        raise ValueProblem(f"{name} must be an integer {bound}, got {v}")
    return v


def choice(value, name, choices):
    """One of ``choices`` (names): a string, not a list, mapping or number that happens to
    compare equal or fail to hash."""
    if not isinstance(value, str) or value not in choices:
        raise ValueProblem(f"{name} must be one of {', '.join(map(str, choices))}, got "
                           f"{value!r:.60}")
    return value


def output_path(path, name, exists_ok=False, folder=False):
    """A path the suite may write, checked before any work: not an existing file or folder
    (unless ``exists_ok``; then, with ``folder``, an existing folder only), and its nearest
    existing ancestor a writable folder. Returns a Path."""
    p = Path(path)
    if str(path).strip() == "":
        raise ValueProblem(f"{name}: an empty path")
    if p.exists():
        if not exists_ok:
            raise ValueProblem(f"{name} {p} exists: choose a new path")
        if folder and not p.is_dir():
            raise ValueProblem(f"{name} {p} is a file, not a folder")
        if not os.access(p if p.is_dir() else p.parent, os.W_OK):
            raise ValueProblem(f"{name} {p} cannot be written")
        return p
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ValueProblem(f"{name} {p}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK):
        raise ValueProblem(f"{name} {p}: {parent} cannot be written")
    return p


def arg(check, *args, **kwargs):
    """``check`` (a function of this module) as an argparse ``type``: the option's text
    checked, the refusal an argparse error naming the option (argparse exits with 2)."""
    def convert(text):
        try:
            return check(text, "the value", *args, **kwargs)
        except ValueProblem as exc:
            raise argparse.ArgumentTypeError(str(exc).replace("the value ", "", 1)) from None
    convert.__name__ = check.__name__     # argparse names the type in its messages
    convert.check, convert.bounds = check, (args, kwargs)    # what the option accepts
    return convert
