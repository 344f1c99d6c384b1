"""Command-line options checked before any work, by the installed executables (what
`ros2 run` and the shims run): the values issue 28 found let through are refused with exit
status 2 and a message naming the option, within seconds (no solve, no synthesis), and
nothing is written. The checks are arm_records.values', shared with the nodes' requests."""
import subprocess
import time

import pytest

from ros_harness import resolve_executable

OSIM = "src/arm_model/arm_model/models/arm26.osim"
CASES = [
    ("arm_optimizer", "arm-optimize", ["planar_min_time", "--weight", "final_time=nan"],
     "--weight final_time must be a finite number"),
    ("arm_optimizer", "arm-optimize", ["planar_min_time", "--weight", "terminal=-1"],
     "--weight terminal must be >= 0"),
    ("arm_optimizer", "arm-optimize", ["planar_min_time", "--population=-5"],
     "argument --population: must be an integer from 0"),
    ("arm_optimizer", "arm-optimize", ["planar_min_time", "--load=-inf"],
     "argument --load: must be a finite number"),
    ("arm_mocap", "arm-mocap", ["synth", "--seed", "1", "-o", "{out}", "--noise", "nan"],
     "argument --noise: must be a finite number"),
    ("arm_compare", "arm-compare", ["{out}", "{out}", "-o", "{out}", "--grid", "1000000000"],
     "argument --grid: must be an integer from 2 to 100000"),
    ("arm_model", "arm-model", ["convert", OSIM, "--end-effector", "r_ulna_radius_hand",
                                "nan", "0", "0"], "--end-effector X must be a finite number"),
    ("arm_model", "arm-model", ["scale", "bio_arm", "--mass", "0", "--humerus", "0.3",
                                "--forearm", "0.3", "-o", "{out}"],
     "argument --mass: must be > 0"),
    ("arm_compare", "arm-identify", ["weights", "{out}", "--problem", "bio_reach", "-o",
                                     "{out}", "--bootstrap", "1e9"],
     "argument --bootstrap: must be an integer"),
]


@pytest.mark.parametrize("pkg,exe,args,message", CASES,
                         ids=[f"{c[1]} {' '.join(c[2][-2:])}" for c in CASES])
def test_bad_option_refused_before_work(pkg, exe, args, message, tmp_path):
    out = tmp_path / "out"
    argv = [str(resolve_executable(pkg, exe))] + [a.format(out=out) for a in args]
    t0 = time.monotonic()
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120,
                       cwd=str(resolve_repo()))
    assert r.returncode == 2, (r.returncode, r.stdout[-500:], r.stderr[-1500:])
    assert message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists(), "a refused input wrote its output"
    assert time.monotonic() - t0 < 60


def test_bag_folder_that_is_a_file_is_refused_before_the_solve(tmp_path):
    f = tmp_path / "taken"
    f.write_text("not a folder")
    r = subprocess.run([str(resolve_executable("arm_optimizer", "arm-optimize")),
                        "planar_min_time", "--bag", str(f)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "--bag" in r.stderr and "not a folder" in r.stderr, r.stderr
    assert "generations" not in r.stdout          # no solve ran
    assert f.read_text() == "not a folder"


def resolve_repo():
    from pathlib import Path

    return Path(__file__).resolve().parents[1]
