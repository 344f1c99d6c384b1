"""arm-identify as installed: the subject's task written as a problem file that loads, and
bad requests refused with status 2 and one line naming the problem."""
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from ament_index_python.packages import get_package_prefix

from arm_compare import synthetic as syn


def _exe(package, name):
    return str(Path(get_package_prefix(package)) / "lib" / package / name)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify_cli")
    return [syn.write_observed_bag(d, f"trial_{k}", performance_time=1.0 + 0.05 * k,
                                   emg=False) for k in range(2)]


def test_task_writes_a_problem_file_that_loads(bags, tmp_path):
    from arm_optimizer.definitions import load_definition

    out = tmp_path / "subject.yaml"
    r = subprocess.run([_exe("arm_compare", "arm-identify"), "task", *map(str, bags),
                        "--problem", "bio_reach", "-o", str(out)], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    spec = yaml.safe_load(out.read_text())
    d = load_definition(problem_yaml=out.read_text(), strict_bounds=True)
    assert spec["extends"] == "bio_reach" and d.source["subject"]["trials"] == \
        ["trial_0", "trial_1"]
    assert d.source["subject"]["duration"] == pytest.approx(1.025)
    # syn.reach_angles starts at (-1.745, 0.314): the mean start of both trials
    assert np.allclose(d.problem.x0[:2], [-1.745, 0.314], atol=1e-3)
    again = subprocess.run([_exe("arm_compare", "arm-identify"), "task", *map(str, bags),
                            "--problem", "bio_reach", "-o", str(out)], capture_output=True,
                           text=True)
    assert again.returncode == 2 and "exists" in again.stderr


@pytest.mark.parametrize("args, message", [
    (["weights", "--problem", "bio_reach", "--criteria", "final_time,speed"],
     "unknown criteria"),
    (["weights", "--problem", "bio_reach", "--criteria", "effort"], "two or more"),
    (["task", "--problem", "arm26_reach"], "not the trials'"),
    (["task", "--problem", "no_such_problem"], "unknown problem"),
    (["weights", "--problem", "bio_reach", "--bootstrap", "-1"], "bootstrap"),
])
def test_bad_requests_exit_2_naming_the_problem(bags, tmp_path, args, message):
    cmd = [_exe("arm_compare", "arm-identify"), args[0], *map(str, bags), *args[1:],
           "-o", str(tmp_path / "out")]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def test_session_folder_needs_its_task(tmp_path):
    (tmp_path / "session.yaml").write_text(syn.session_summary([]).to_yaml())
    r = subprocess.run([_exe("arm_compare", "arm-identify"), "task", str(tmp_path),
                        "--problem", "bio_reach", "-o", str(tmp_path / "x.yaml")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--task N" in r.stderr
    r = subprocess.run([_exe("arm_compare", "arm-identify"), "task", str(tmp_path),
                        "--task", "1", "--problem", "bio_reach", "-o",
                        str(tmp_path / "x.yaml")], capture_output=True, text=True)
    assert r.returncode == 2 and "no trial bags of task 1" in r.stderr


def test_synth_criterion_file_is_checked(tmp_path):
    bad = tmp_path / "criterion.yaml"
    bad.write_text("criteria: [final_time, effort]\nweights: [0.5, 0.5]\n"
                   "problems: {3: bio_reach}\n")
    r = subprocess.run([_exe("arm_mocap", "arm-mocap"), "synth", "--seed", "1", "-o",
                        str(tmp_path / "s"), "--criterion", str(bad)], capture_output=True,
                       text=True)
    assert r.returncode == 2 and "not a planar task" in r.stderr
    assert not (tmp_path / "s").exists()
