"""50 bad requests of every kind (model server services, mocap player, compare node, the
optimizer's action), each followed by a good one: every bad request is refused with a
message, the node answers the good request correctly and keeps running
(tests/bad_requests.py; the 1 s answer target is ``bench/bad_requests.py``'s)."""
import pytest

import bad_requests as br

COUNT = 50


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return br.campaign_files(tmp_path_factory.mktemp("bad_requests"))


@pytest.fixture
def nodes(start_node, tmp_path):
    return br.start_nodes(start_node, tmp_path)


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


MUTANTS = 12      # per kind; bench/fuzz.py --target requests runs as many as one likes


def test_mutated_requests_of_every_kind_are_answered_and_the_nodes_keep_serving(
        nodes, ros_node, files):
    """Seeded mutants (tests/request_fuzz.py: good requests with hostile fields) of every
    kind: each is answered (accepted, or refused with a message that is not an internal
    error), the good request sent while it is in flight is served, and no node stops. The
    limits here only keep a hung node from stalling the run; bench/fuzz.py judges 1 s."""
    import request_fuzz as rf
    fuzzer = rf.RequestFuzzer(ros_node, files, nodes, hang=120.0, goal_grace=5.0)
    rng = rf.seeded(7)
    seen = {}
    try:
        for _ in range(MUTANTS):
            for kind in br.KINDS:
                m = rf.mutant(rng, kind, files)
                out = fuzzer.run(m)
                assert out.kind in ("accepted", "rejected"), (m.describe(), out)
                seen.setdefault(kind, set()).add(out.kind)
    finally:
        fuzzer.close()
    # the mutants are not all refused: the generator makes requests a node must serve too
    assert any("accepted" in s for s in seen.values()), seen
    assert all("rejected" in s for s in seen.values()), seen
    for name, proc in nodes.items():
        assert proc.is_running(), (name, proc.read_output()[-2000:])
