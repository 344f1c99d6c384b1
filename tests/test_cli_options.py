"""Every command line's numeric options refuse a non-finite, negative-where-meaningless or
oversize value with exit status 2 and one line naming the option, before any work (issue
28). The cases are generated from the parsers themselves: every option, of every
subcommand, whose type is an arm_records.values check gets the values its check must refuse
(from the check's own bounds), so an option added later is covered without a new test; an
option typed by a bare int or float (no check) is a failure of its own."""
import argparse
import contextlib
import io

import pytest

from arm_records.values import LIMITS, count, fraction, number, positive


def _parsers():
    from arm_compare.cli import build_parser as compare
    from arm_compare.identify_cli import build_parser as identify
    from arm_compare.main_job import build_parser as suite
    from arm_mocap.cli import build_parser as mocap
    from arm_model.cli import build_parser as model
    from arm_optimizer.cli import build_parser as optimize

    return {"arm-model": model, "arm-optimize": optimize, "arm-mocap": mocap,
            "arm-compare": compare, "arm-identify": identify, "arm-suite": suite}


def _commands(parser, prefix=()):
    """(argv prefix, parser) of the parser and of every subcommand, recursively."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield list(prefix), parser
        return
    for name, sub in subs[0].choices.items():
        yield from _commands(sub, prefix + (name,))


def _good(action):
    """A value the option accepts (its check's bounds), as text."""
    check = getattr(action.type, "check", None)
    if action.choices:
        return str(list(action.choices)[0])
    if check is fraction:
        return "0.5"
    if check in (number, positive, count):
        args, kwargs = action.type.bounds
        lo = kwargs.get("lo", args[0] if args else None)
        return str(max(1, int(lo) if lo is not None else 1))
    return "x"


def _values(action, value):
    n = action.nargs if isinstance(action.nargs, int) else 1
    return [value] + [_good(action)] * (n - 1)


def _base(parser):
    """Arguments that satisfy the parser's positionals and required options."""
    argv = []
    for a in parser._actions:
        if a.option_strings or isinstance(a, argparse._SubParsersAction):
            continue
        if a.nargs in ("*", "?"):
            continue
        argv += _values(a, _good(a))
    for a in parser._actions:
        if a.option_strings and a.required:
            argv += [max(a.option_strings, key=len)] + _values(a, _good(a))
    return argv


def _bad_values(action):
    """What the option's check must refuse."""
    check = action.type.check
    args, kwargs = action.type.bounds
    if check is positive:
        return ["nan", "0", "-1"]
    if check is fraction:
        return ["nan", "0", "1", "1.5"]
    if check is number:
        lo = kwargs.get("lo", args[0] if args else None)
        hi = kwargs.get("hi", args[1] if len(args) > 1 else None)
        out = ["nan", "inf"]
        if lo is not None:
            out.append(str(lo - 1))
        if hi is not None:
            out.append(str(hi + 1))
        return out
    lo = kwargs.get("lo", args[0] if args else 0)
    hi = LIMITS[kwargs["limit"]] if "limit" in kwargs else \
        kwargs.get("hi", args[1] if len(args) > 1 else None)
    out = ["1.5", "nan", str(lo - 1), "99999999999999999999999"]
    if hi is not None:
        out.append(str(hi + 1))
    return out


def _cases():
    cases, unchecked = [], []
    for prog, build in _parsers().items():
        for prefix, parser in _commands(build()):
            base = _base(parser)
            for a in parser._actions:
                if not a.option_strings:
                    continue
                if a.type in (int, float):
                    unchecked.append(f"{prog} {' '.join(prefix)} {a.option_strings[0]}")
                if getattr(a.type, "check", None) is None:
                    continue
                opt = max(a.option_strings, key=len)
                rest = list(base)
                if opt in rest:            # a required option: replace its good value
                    i = rest.index(opt)
                    n = a.nargs if isinstance(a.nargs, int) else 1
                    del rest[i:i + 1 + n]
                for bad in _bad_values(a):
                    vals = _values(a, bad)
                    tail = [f"{opt}={bad}"] if len(vals) == 1 else [opt] + vals
                    cases.append(pytest.param(prog, build, prefix + rest + tail, opt,
                                              id=f"{prog}-{'-'.join(prefix) or 'main'}"
                                                 f"{opt}={bad}"))
    return cases, unchecked


CASES, UNCHECKED = _cases()


def test_every_numeric_option_is_checked():
    """No option takes a bare int or float: each goes through arm_records.values."""
    assert not UNCHECKED, UNCHECKED
    # the generator reaches every command line and many options
    progs = {c.values[0] for c in CASES}
    assert progs == set(_parsers()) and len(CASES) > 60, (progs, len(CASES))


@pytest.mark.parametrize("prog, build, argv, option", CASES)
def test_a_bad_value_is_refused_naming_the_option(prog, build, argv, option):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as ei:
        build().parse_args(argv)
    assert ei.value.code == 2, argv
    last = err.getvalue().strip().splitlines()[-1]
    assert "error: argument" in last and option in last, (argv, last)
