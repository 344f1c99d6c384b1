"""50 bad requests of every kind (model server services, mocap player, compare node, the
optimizer's action), each followed by a good one: every bad request is refused with a
message, the node answers the good request correctly and keeps running
(tests/bad_requests.py; the 1 s answer target is ``bench/bad_requests.py``'s)."""
import pytest

import bad_requests as br
from arm_compare import synthetic as syn
from arm_mocap.convert import convert
from arm_mocap.synth import generate_session, write_session

COUNT = 50


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    base = tmp_path_factory.mktemp("bad_requests")
    write_session(generate_session(1, tasks=[1], trials_per_task=1), base / "session")
    _, paths = convert([base / "session"], base / "bags")
    trial = next(p for p in paths if p.name.startswith("trial_"))
    pred = syn.write_predicted_bag(base / "pred_reach", final_time=0.328)
    scratch = base / "scratch"
    scratch.mkdir()
    return br.Services(good_bag=trial, predicted_bag=pred, scratch=scratch)


@pytest.fixture
def nodes(start_node, tmp_path):
    started = {
        "model": start_node("arm_model", "model_server",
                            ros_args=["-p", "preload:=[planar_manipulator]",
                                      "-p", "derive_timeout:=30.0"]),
        "player": start_node("arm_mocap", "mocap_player"),
        "compare": start_node("arm_compare", "compare_node",
                              ros_args=["-p", f"output_dir:={tmp_path / 'compare'}"]),
        "optimizer": start_node("arm_optimizer", "optimizer_server",
                                ros_args=["-p", f"output_dir:={tmp_path / 'opt'}",
                                          "-p", "record:=false"]),
    }
    started["model"].wait_for_output("model server ready", timeout=300)
    started["player"].wait_for_output("mocap player ready", timeout=60)
    started["compare"].wait_for_output("compare node ready", timeout=60)
    started["optimizer"].wait_for_output("optimizer server ready", timeout=60)
    return started


def test_every_node_refuses_50_bad_requests_of_each_kind_and_keeps_serving(nodes, ros_node,
                                                                           files):
    report = []
    for k, kind in enumerate(br.KINDS):
        exchanges = br.campaign(ros_node, kind, files, count=COUNT, seed=100 + k)
        assert len(exchanges) == COUNT
        not_refused = [e for e in exchanges if not e.refused]
        assert not not_refused, (kind, [(e.request, e.message) for e in not_refused[:3]])
        # the messages say what is wrong, not that something went wrong inside
        internal = [e for e in exchanges if "internal error" in e.message
                    or "Traceback" in e.message]
        assert not internal, (kind, [(e.request, e.message) for e in internal[:3]])
        failed = [e for e in exchanges if not e.probe_ok]
        assert not failed, (kind, [e.request for e in failed[:3]])
        report.append(f"{kind}: {COUNT} refused, slowest good answer after one "
                      f"{max(e.probe_latency for e in exchanges):.3f} s")
    for name, proc in nodes.items():
        assert proc.is_running(), (name, proc.read_output()[-2000:])
    print("\n".join(report))
