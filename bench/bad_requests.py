"""How fast the nodes answer a good request right after a bad one (issue 12: within 1 s).

    python bench/bad_requests.py [--count 50] [--seed 0] [--target 1.0] [--kinds K,...]

Starts the installed model_server (planar_manipulator preloaded), mocap_player,
compare_node and optimizer_server, then for every kind of request
(tests/bad_requests.py: evaluate_dynamics, simulate, describe_model, load_graph, play,
compare, the optimize action) sends ``--count`` bad requests, each followed by a good
request to the same node, and measures the good request's round trip (for the action: the
good goal accepted). Prints per kind: bad requests refused with a message, good requests
served, and the largest and median good-request time. PASS when every bad request was
refused, every good one served, and every good round trip within ``--target`` seconds;
exits 1 on FAIL. ``tests/test_bad_requests.py`` runs the same campaign without the timing.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--target", type=float, default=1.0)
    ap.add_argument("--kinds", default="", help="comma-separated kinds (default: all)")
    args = ap.parse_args(argv)

    import ros_harness                      # sets ROS_DOMAIN_ID and LOCALHOST discovery
    import bad_requests as br

    base = Path(tempfile.mkdtemp(prefix="bad_requests_"))
    files = br.campaign_files(base)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs, ROS_DOMAIN_ID "
          f"{os.environ['ROS_DOMAIN_ID']}", flush=True)
    (base / "logs").mkdir()
    group = ros_harness.ProcessGroup(base / "logs")
    ros_node = None
    ok = True
    try:
        started = br.start_nodes(group.start_node, base)
        ros_node = ros_harness.RosTestNode("bad_requests_bench")
        print(f"{'kind':18s} {'refused':>8s} {'served':>7s} {'max s':>7s} {'median s':>9s}")
        for k, kind in enumerate(br.KINDS):
            if args.kinds and kind not in args.kinds.split(","):
                continue
            ex = br.campaign(ros_node, kind, files, count=args.count, seed=args.seed + k)
            lat = [e.probe_latency for e in ex]
            refused = sum(e.refused for e in ex)
            served = sum(e.probe_ok for e in ex)
            good = refused == len(ex) and served == len(ex) and max(lat) <= args.target
            ok &= good
            print(f"{kind:18s} {refused:4d}/{len(ex):<3d} {served:3d}/{len(ex):<3d} "
                  f"{max(lat):7.3f} {statistics.median(lat):9.3f}  {'' if good else 'FAIL'}",
                  flush=True)
            for e in [e for e in ex if not e.refused][:3]:
                print(f"    not refused: {e.request[:200]}\n      -> {e.message[:200]}")
        alive = all(proc.is_running() for proc in started.values())
        ok &= alive
        print(f"every node still running: {'yes' if alive else 'NO'}; target: every good "
              f"request answered within {args.target:g} s  {'PASS' if ok else 'FAIL'}")
    finally:
        if ros_node is not None:
            ros_node.shutdown()
        group.stop_all()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
