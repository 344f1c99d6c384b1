"""Mutation fuzzing of one reader of untrusted input, for as long as one likes.

    python bench/fuzz.py --target T [--minutes 10] [--seed 1] [--hang 10] [--out DIR]
    python bench/fuzz.py --list

Targets (tests/fuzz_targets.py): ndi, c3d, dynaflex, yaml_graph, problem, eval_json,
session_summary, result_summary (the YAML records a bag carries, issue 11), protocol (marker
protocol files, issue 10). The
inputs are seeded mutations of real inputs (the same generator as the normal test run's
``tests/test_fuzz.py``, which runs a few hundred per target). Every input runs in a worker
process: an input that raises anything but the reader's own error, that kills the worker
(a crash) or that takes longer than ``--hang`` seconds (the worker is killed and restarted)
is a defect. Each distinct defect (its kind and first line) is shrunk (delta debugging,
keeping the same defect) and saved as ``DIR/<target>/defect_<n>.bin`` with a ``.txt``
beside it saying what happened. Prints inputs tried, accepted, rejected cleanly, and the
defects; exits 1 if there was any.

    python bench/fuzz.py --target requests [--kinds evaluate_dynamics,...] [--minutes 10]

fuzzes the nodes' requests instead (tests/request_fuzz.py): the installed model_server,
mocap_player, compare_node and optimizer_server are started, and mutated requests of every
kind (the model server's four services, play, compare, the optimize action; round robin, or
the ``--kinds`` given) are sent one at a time, each with the node's good request sent while
it is in flight. A defect is an internal error or a refusal without a message, no answer
within ``--hang`` s, the good request not served, or a node that stopped; each is shrunk to
its fewest hostile fields and saved as ``DIR/requests/defect_<n>.txt``. Per kind: requests,
accepted, rejected, defects, and good answers later than ``--probe-limit`` s (1 s; reported:
the 1 s target of issue 12 is judged by bench/bad_requests.py).
"""
from __future__ import annotations

import argparse
import multiprocessing
import random
import signal
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import fuzz_targets as ft  # noqa: E402


def _worker(name, conn):
    target = ft.TARGETS[name]
    conn.send("ready")
    while True:
        data = conn.recv()
        if data is None:
            return
        try:
            kind, detail = ft.outcome(target, data)
            conn.send((kind, detail[:200]))
        except ft.Defect as exc:
            conn.send(("defect", str(exc)[:500]))


class Runner:
    """One input at a time in a worker process; restarts the worker after a crash or hang."""

    def __init__(self, name, hang):
        self.name, self.hang = name, hang
        self.ctx = multiprocessing.get_context("spawn")
        self.proc = None
        self._start()

    def _start(self):
        self.conn, child = self.ctx.Pipe()
        # not daemonic: a reader may start children of its own (read_c3d forks its guard;
        # in a daemonic worker it would start a fresh interpreter per file, 50 times slower)
        self.proc = self.ctx.Process(target=_worker, args=(self.name, child), daemon=False)
        self.proc.start()
        child.close()
        if not self.conn.poll(120) or self.conn.recv() != "ready":
            raise RuntimeError("the fuzz worker did not start")

    def _restart(self):
        self.proc.kill()
        self.proc.join()
        self._start()

    def run(self, data):
        """("accepted"|"rejected"|"defect"|"crash"|"hang", detail)."""
        self.conn.send(data)
        if not self.conn.poll(self.hang):
            self._restart()
            return "hang", f"no answer within {self.hang:g} s"
        try:
            return self.conn.recv()
        except EOFError:
            self.proc.join(5)
            code = self.proc.exitcode
            self._start()
            return "crash", f"the worker died (exit code {code})"

    def close(self):
        try:
            self.conn.send(None)
            self.proc.join(5)
        except (BrokenPipeError, OSError):
            pass
        if self.proc.is_alive():
            self.proc.kill()


def signature(kind, detail):
    return kind, detail.splitlines()[0][:80] if detail else ""


def shrink(runner, data, sig, budget):
    """Delta debugging (ddmin) on bytes: a smaller input with the same defect signature."""
    n, tries = 2, 0
    while len(data) >= 2 and tries < budget:
        chunk = max(len(data) // n, 1)
        reduced = False
        for start in range(0, len(data), chunk):
            candidate = data[:start] + data[start + chunk:]
            tries += 1
            if candidate and signature(*runner.run(candidate)) == sig:
                data, n, reduced = candidate, max(n - 1, 2), True
                break
            if tries >= budget:
                break
        if not reduced:
            if chunk == 1:
                break
            n = min(n * 2, len(data))
    return data


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--target", choices=[*sorted(ft.TARGETS), "requests"])
    ap.add_argument("--kinds", default="", help="requests: comma-separated kinds (default all)")
    ap.add_argument("--probe-limit", type=float, default=1.0,
                    help="requests: good answers later than this are counted as slow")
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--hang", type=float, default=10.0, help="seconds before an input is a hang")
    ap.add_argument("--out", default=str(ROOT / "output" / "fuzz"))
    ap.add_argument("--shrink-budget", type=int, default=300)
    ap.add_argument("--list", action="store_true")
    args = ap.parse_args(argv)
    if args.list or not args.target:
        print("targets:", ", ".join([*sorted(ft.TARGETS), "requests"]))
        return 0 if args.list else 2
    if args.target == "requests":
        return fuzz_requests(args)
    target = ft.TARGETS[args.target]
    out = Path(args.out) / args.target
    rng = random.Random(args.seed)
    seeds = target.seeds()
    runner = Runner(args.target, args.hang)
    counts = {"accepted": 0, "rejected": 0, "defect": 0, "crash": 0, "hang": 0}
    found, slowest = {}, (0.0, b"")
    t_end = time.monotonic() + 60.0 * args.minutes
    t0, tried, last_report = time.monotonic(), 0, time.monotonic()
    print(f"fuzzing {args.target} for {args.minutes:g} min (seed {args.seed}, "
          f"{len(seeds)} seed inputs, hang > {args.hang:g} s)", flush=True)
    try:
        queue = list(seeds)
        while time.monotonic() < t_end:
            data = queue.pop(0) if queue else mutate_one(rng, target, seeds)
            t = time.monotonic()
            kind, detail = runner.run(data)
            dt = time.monotonic() - t
            if dt > slowest[0]:
                slowest = (dt, data)
            tried += 1
            counts[kind] += 1
            if kind not in ("accepted", "rejected"):
                sig = signature(kind, detail)
                if sig not in found:
                    small = shrink(runner, data, sig, args.shrink_budget)
                    found[sig] = small
                    out.mkdir(parents=True, exist_ok=True)
                    k = len(found)
                    (out / f"defect_{k}.bin").write_bytes(small)
                    (out / f"defect_{k}.txt").write_text(
                        f"target {args.target}, seed {args.seed}, input {tried}\n{kind}: "
                        f"{detail}\nshrunk from {len(data)} to {len(small)} bytes\n")
                    print(f"  defect {k}: {kind}: {detail.splitlines()[0][:150]} "
                          f"({len(data)} -> {len(small)} bytes, {out / f'defect_{k}.bin'})",
                          flush=True)
            if time.monotonic() - last_report > 60:
                last_report = time.monotonic()
                print(f"  {time.monotonic() - t0:6.0f} s: {tried} inputs, {counts}",
                      flush=True)
    finally:
        runner.close()
    elapsed = time.monotonic() - t0
    bad = counts["defect"] + counts["crash"] + counts["hang"]
    print(f"{args.target}: {tried} inputs in {elapsed:.0f} s ({tried / elapsed:.1f}/s): "
          f"{counts['accepted']} accepted, {counts['rejected']} rejected cleanly, "
          f"{counts['defect']} uncaught exceptions, {counts['crash']} crashes, "
          f"{counts['hang']} hangs (> {args.hang:g} s); {len(found)} distinct defects; "
          f"slowest input {slowest[0]:.2f} s  {'FAIL' if bad else 'PASS'}")
    return 1 if bad else 0


def fuzz_requests(args):
    """``--target requests``: see the module docstring."""
    import tempfile

    import ros_harness                      # sets ROS_DOMAIN_ID and LOCALHOST discovery
    import bad_requests as br
    import request_fuzz as rf
    kinds = [k for k in br.KINDS if not args.kinds or k in args.kinds.split(",")]
    if not kinds:
        print(f"no such kinds: {args.kinds} (kinds: {', '.join(br.KINDS)})")
        return 2
    out = Path(args.out) / "requests"
    # a terminated run still stops the nodes it started (the finally below)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    base = Path(tempfile.mkdtemp(prefix="fuzz_requests_"))
    files = br.campaign_files(base)
    (base / "logs").mkdir()
    group = ros_harness.ProcessGroup(base / "logs")
    rng = rf.seeded(args.seed)
    names = ("accepted", "rejected", "defect", "hang", "blocked", "crash")
    counts = {k: dict.fromkeys(names, 0) for k in kinds}
    slow = {k: [] for k in kinds}        # good answers later than --probe-limit
    found, slowest, tried = {}, (0.0, ""), 0
    ros_node = fuzzer = None
    print(f"fuzzing requests ({', '.join(kinds)}) for {args.minutes:g} min (seed "
          f"{args.seed}, hang > {args.hang:g} s, slow good answer > {args.probe_limit:g} s)",
          flush=True)
    try:
        processes = br.start_nodes(group.start_node, base)
        ros_node = ros_harness.RosTestNode("request_fuzz")
        fuzzer = rf.RequestFuzzer(ros_node, files, processes, hang=args.hang)
        t0 = last_report = time.monotonic()
        t_end = t0 + 60.0 * args.minutes
        while time.monotonic() < t_end:
            kind = kinds[tried % len(kinds)]
            m = rf.mutant(rng, kind, files)
            res = fuzzer.run(m)
            tried += 1
            counts[kind][res.kind] += 1
            if res.latency > args.probe_limit:
                slow[kind].append(res.latency)
            if res.latency > slowest[0]:
                slowest = (res.latency, m.describe())
            if res.kind not in ("accepted", "rejected"):
                sig = signature(res.kind, res.detail)
                if res.kind == "crash":       # the nodes again, so the run can go on
                    group.stop_all()
                    group = ros_harness.ProcessGroup(base / f"logs_{tried}")
                    fuzzer.close()
                    processes = br.start_nodes(group.start_node, base)
                    fuzzer = rf.RequestFuzzer(ros_node, files, processes, hang=args.hang)
                    small = m
                elif (kind, sig) not in found:
                    small = rf.shrink(fuzzer, m, sig)
                else:
                    continue
                if (kind, sig) in found:
                    continue
                found[kind, sig] = small
                out.mkdir(parents=True, exist_ok=True)
                n = len(found)
                (out / f"defect_{n}.txt").write_text(
                    f"target requests, seed {args.seed}, request {tried}\n{res.kind}: "
                    f"{res.detail}\nshrunk to {len(small.overrides)} of "
                    f"{len(m.overrides)} hostile fields:\n{small.describe()}\n")
                print(f"  defect {n}: {res.kind}: {res.detail.splitlines()[0][:150]} "
                      f"({small.describe()[:200]})", flush=True)
            if time.monotonic() - last_report > 60:
                last_report = time.monotonic()
                total = {k: sum(c[k] for c in counts.values()) for k in names}
                print(f"  {time.monotonic() - t0:6.0f} s: {tried} requests, {total}",
                      flush=True)
        elapsed = time.monotonic() - t0
        alive = all(p.is_running() for p in processes.values())
    finally:
        if fuzzer is not None:
            fuzzer.close()
        if ros_node is not None:
            ros_node.shutdown()
        group.stop_all()
    print(f"{'kind':18s} {'requests':>8s} {'accepted':>8s} {'rejected':>8s} {'defects':>8s} "
          f"{'slow':>5s}")
    bad = 0
    for kind, c in counts.items():
        n_bad = c["defect"] + c["hang"] + c["blocked"] + c["crash"]
        bad += n_bad
        print(f"{kind:18s} {sum(c.values()):8d} {c['accepted']:8d} {c['rejected']:8d} "
              f"{n_bad:8d} {len(slow[kind]):5d}" + ("" if not n_bad else "  (" + ", ".join(
                  f"{k} {c[k]}" for k in names[2:] if c[k]) + ")"))
    n_slow = sum(len(v) for v in slow.values())
    print(f"requests: {tried} in {elapsed:.0f} s ({tried / elapsed:.1f}/s); {len(found)} "
          f"distinct defects; {n_slow} good answers later than {args.probe_limit:g} s "
          f"(reported, not defects: bench/bad_requests.py judges the 1 s target); slowest "
          f"good answer {slowest[0]:.3f} s (after "
          f"{slowest[1][:120]}); every node still running: {'yes' if alive else 'NO'}  "
          f"{'FAIL' if bad or not alive else 'PASS'}")
    return 1 if bad or not alive else 0


def mutate_one(rng, target, seeds):
    return ft.mutate(rng, rng.choice(seeds), seeds, target.text, target.hot, target.tree)


if __name__ == "__main__":
    sys.exit(main())
