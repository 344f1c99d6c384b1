"""The main job end to end, as the README runs it (51 nodes, strict activations, the problem
file's settings): synthetic session -> bags -> nodes -> optimizer goal -> replay ->
comparison, everything in one folder, every process stopped; the prediction meets its
constraints on the grid and re-simulated, and its elbow stays in the model's range."""
import json
import os
import subprocess
from pathlib import Path

from ament_index_python.packages import get_package_prefix


def _children_of(pid):
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True,
                         text=True)
    return [int(x) for x in out.stdout.split()]


def _run(tmp_path, ros_domain_id, *args):
    exe = Path(get_package_prefix("arm_compare")) / "lib" / "arm_compare" / "arm-suite"
    out = tmp_path / "job"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    p = subprocess.Popen([str(exe), "-o", str(out), *args], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, env=env)
    try:
        log, _ = p.communicate(timeout=900)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p, log, out


def test_main_job(tmp_path, ros_domain_id):
    p, log, out = _run(tmp_path, ros_domain_id)
    assert p.returncode == 0, log
    assert "output folder" in log and "report:" in log
    headline = json.loads((out / "headline.json").read_text())
    assert headline["task"] == 1 and headline["trials"] == 5
    # bio_reach's final-time bounds, and a motion that meets its own constraints: terminal
    # conditions on the grid (1e-6) and re-simulated adaptively (1e-4), the elbow limit
    assert 0.25 <= headline["predicted_final_time_s"] <= 1.5
    assert headline["prediction_meets_constraints"], headline["prediction_message"]
    assert "WARNING" not in log
    assert headline["activation_bounds"] == [0.0, 1.0]
    q2_lo, q2_hi = headline["predicted_joint_range_deg"]["q2"]
    assert -1e-4 <= q2_lo and q2_hi <= 180.0 + 1e-4        # 0 <= q2 <= pi (eq. 4.22)
    assert headline["time_ratio"] > 0
    # the live pipeline: the numbers compared on the topics are those of the bags
    assert headline["comparison_inputs"] == "topics"
    # the subject's task: the prediction starts and ends at the trials' mean postures
    # (measured here from the trial bags: each trial's angles at its movement's start, end)
    import numpy as np

    from arm_compare.bags import read_observed

    trials = [read_observed(out / "bags" / name) for name in
              headline["subject_task"]["trials"]]
    at = lambda tr, s: [np.interp(s, tr.t, tr.q[:, j]) for j in range(2)]  # noqa: E731
    start = np.degrees(np.mean([at(tr, tr.start) for tr in trials], axis=0))
    end = np.degrees(np.mean([at(tr, tr.end) for tr in trials], axis=0))
    assert np.max(np.abs(np.array(headline["predicted_start_deg"]) - start)) <= 1.0
    assert np.max(np.abs(np.array(headline["predicted_end_deg"]) - end)) <= 1.0
    problem_file = Path(headline["subject_task"]["problem_file"])
    assert problem_file.is_file()
    # the subject's body: the synthetic subject's mass (its truth), de Leva's upper-arm mass
    # fraction (2.71 %) in the problem the prediction solved
    import yaml

    truth = json.loads((out / "session" / "truth.json").read_text())["subject"]
    body = headline["subject_task"]["body"]
    assert body["mass"] == truth["mass_kg"]
    params = yaml.safe_load(problem_file.read_text())["params"]
    assert abs(params["m1"] - 0.0271 * truth["mass_kg"]) < 1e-9
    assert headline["bags_max_abs_difference"] <= 1e-9, json.dumps(headline, indent=1)
    assert "* path: received live on the ROS topics" in Path(headline["report"]).read_text()
    report = Path(headline["report"])
    assert report.is_file() and report.stat().st_size > 500
    pngs = list((out / "compare").rglob("*.png"))
    assert len(pngs) >= 4
    assert (Path(headline["optimizer_bag"]) / "metadata.yaml").is_file()
    assert (out / "bags" / "session.yaml").is_file()
    for name in ("model_server", "optimizer_server", "mocap_player", "compare_node"):
        assert (out / "logs" / f"{name}.log").is_file()
    # no node left behind
    assert _children_of(p.pid) == []
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert str(out / "optimizer") not in ps and str(out / "compare") not in ps


def test_main_job_with_muscles_that_only_pull(tmp_path, ros_domain_id):
    """--task reach_3pt: the same reach predicted with bio_arm_3pt (muscles that only pull,
    activations in [0, 1]) meets its constraints and is compared with the task-1 trials;
    --relaxed is refused for it by name."""
    p, log, out = _run(tmp_path, ros_domain_id, "--task", "reach_3pt")
    assert p.returncode == 0, log
    assert "== model bio_arm_3pt" in log and "optimizing bio_reach_3pt" in log
    headline = json.loads((out / "headline.json").read_text())
    assert headline["problem"] == "bio_reach_3pt" and headline["task"] == 1
    assert headline["prediction_meets_constraints"], headline["prediction_message"]
    assert headline["activation_bounds"] == [0.0, 1.0]
    lo, hi = headline["predicted_joint_range_deg"]["q2"]
    assert -1e-4 <= lo and hi <= 2.6 * 180.0 / 3.141592653589793 + 1e-4   # bio_arm_3pt's range
    assert headline["bags_max_abs_difference"] <= 1e-9, json.dumps(headline, indent=1)
    assert _children_of(p.pid) == []
    bad = subprocess.run([str(Path(get_package_prefix("arm_compare")) / "lib" / "arm_compare"
                              / "arm-suite"), "--task", "reach_3pt", "--relaxed",
                          "-o", str(tmp_path / "bad")], capture_output=True, text=True)
    assert bad.returncode == 2 and "muscles only pull" in bad.stderr
