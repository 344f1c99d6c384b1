"""arm_records.values: the checks every file schema, CLI option and request field shares.
Seeded random values (property style): what a check accepts lies within its bounds and is
finite; what it refuses raises ValueProblem naming the value's name."""
import argparse

import numpy as np
import pytest

from arm_records.values import (LIMITS, ValueProblem, arg, count, fraction, number,
                                output_path, positive)

HOSTILE = [float("nan"), float("inf"), -float("inf"), "nan", "inf", "1e309", "", "abc",
           None, True, [1.0], {"a": 1}, "9" * 400]


def test_number_accepts_finite_numbers_in_bounds_only():
    rng = np.random.default_rng(28)
    for v in np.concatenate([rng.normal(0, 10, 200), rng.normal(0, 1e6, 50)]):
        lo, hi = sorted(rng.normal(0, 10, 2))
        inside = lo <= v <= hi
        if inside:
            assert number(v, "x", lo, hi) == pytest.approx(v)
            assert number(str(v), "x", lo, hi) == pytest.approx(v)
        else:
            with pytest.raises(ValueProblem, match="^x must be"):
                number(v, "x", lo, hi)
    for bad in HOSTILE:
        with pytest.raises(ValueProblem, match="^w"):
            number(bad, "w")
    with pytest.raises(ValueProblem, match="> 0"):
        positive(0.0, "mass")
    for bad in (0.0, 1.0, -0.1, 1.5):
        with pytest.raises(ValueProblem):
            fraction(bad, "f")
    assert fraction("0.25", "f") == 0.25


def test_count_takes_integers_within_bounds_and_the_stated_limits():
    assert count("12", "n", 2, 20) == 12 and count(3.0, "n") == 3 and count(np.int64(4), "n") == 4
    for bad in (3.5, "3.5", "1e3", True, float("nan"), "x", None, -1):
        with pytest.raises(ValueProblem, match="^n must be an integer"):
            count(bad, "n")
    with pytest.raises(ValueProblem, match=f"from 2 to {LIMITS['grid_points']}"):
        count(10 ** 9, "grid", 2, limit="grid_points")
    assert count(LIMITS["grid_points"], "grid", 2, limit="grid_points") == \
        LIMITS["grid_points"]


def test_output_path_is_checked_before_work(tmp_path):
    new = tmp_path / "a" / "b" / "bag"
    assert output_path(new, "-o") == new and not new.exists()   # nothing created
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueProblem, match="exists"):
        output_path(tmp_path / "file", "-o")
    with pytest.raises(ValueProblem, match="is a file, not a folder"):
        output_path(tmp_path / "file", "--bag", exists_ok=True, folder=True)
    with pytest.raises(ValueProblem, match="is a file, not a folder"):
        output_path(tmp_path / "file" / "inside", "-o")
    with pytest.raises(ValueProblem, match="empty"):
        output_path("", "-o")
    assert output_path(tmp_path, "--bag", exists_ok=True, folder=True) == tmp_path


def test_arg_makes_argparse_refuse_with_the_check_message(capsys):
    ap = argparse.ArgumentParser(prog="tool")
    ap.add_argument("--grid", type=arg(count, 2, limit="grid_points"))
    ap.add_argument("--noise", type=arg(number, lo=0.0))
    assert ap.parse_args(["--grid", "50", "--noise", "0.5"]).noise == 0.5
    for argv, text in ((["--grid", "1000000000"], "must be an integer from 2 to"),
                       (["--noise", "nan"], "must be a finite number"),
                       (["--noise", "-1"], "must be >= 0.0")):
        with pytest.raises(SystemExit) as e:
            ap.parse_args(argv)
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert text in err and argv[0] in err, err
