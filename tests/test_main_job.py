"""The main job end to end with small settings: synthetic session -> bags -> nodes ->
optimizer goal -> replay -> comparison, everything in one folder, every process stopped."""
import json
import os
import subprocess
from pathlib import Path

from ament_index_python.packages import get_package_prefix


def _children_of(pid):
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True,
                         text=True)
    return [int(x) for x in out.stdout.split()]


def test_main_job_small(tmp_path, ros_domain_id):
    exe = Path(get_package_prefix("arm_compare")) / "lib" / "arm_compare" / "arm-suite"
    out = tmp_path / "job"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    p = subprocess.Popen([str(exe), "-o", str(out), "--population", "8", "--nodes", "6",
                          "--generations", "2"], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, env=env)
    try:
        log, _ = p.communicate(timeout=900)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 0, log
    assert "output folder" in log and "report:" in log
    headline = json.loads((out / "headline.json").read_text())
    assert headline["task"] == 1 and headline["trials"] == 5
    assert 0.1 <= headline["predicted_final_time_s"] <= 1.5
    assert headline["time_ratio"] > 0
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
