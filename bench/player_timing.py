"""Timing of mocap_player's replay: how closely it keeps a bag's recorded spacing.

    python bench/player_timing.py [--passes 10] [--target 0.005] [--seed 1]

Converts a small synthetic session (``arm-mocap synth`` truth: a vertical reach trial), then
``--passes`` times: starts the installed ``mocap_player`` (``-p bag:=TRIAL``) and, in a process
of its own, ``tests/timing_receiver.py`` (middleware threads at SCHED_RR where allowed), and
compares, message by message, the recorded stamps with

* the player's publication times (the middleware's source timestamps), and
* the receiver's reception times (the middleware's reception timestamps),

each minus its median offset. Prints per pass the messages received of those sent and the
largest and 99th-percentile deviation of both, and first the timer jitter of a bare SCHED_RR
Python thread on this machine (what the machine itself allows). PASS when every pass received
every message and the largest deviation of both is within ``--target`` (default 5 ms);
exits 1 on FAIL.

The tests check the replay's order, bytes and spacing to 50 ms (a player that ignores the
recorded timing is off by seconds); this bench owns the 5 ms target.
"""
import argparse
import os
import pickle
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
RECEIVER = ROOT / "tests" / "timing_receiver.py"


def bare_thread_jitter(n=1000, period=0.0025):
    """Largest and 99th-percentile lateness (s) of a SCHED_RR thread waking every period."""
    out = {}

    def run():
        try:
            os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10))
        except (PermissionError, OSError, AttributeError):
            pass
        ev, late = threading.Event(), []
        start = time.monotonic()
        for k in range(n):
            target = start + k * period
            d = target - time.monotonic()
            if d > 0:
                ev.wait(d)
            late.append(time.monotonic() - target)
        out["late"] = np.array(late)

    t = threading.Thread(target=run)
    t.start()
    t.join()
    return out["late"].max(), np.percentile(out["late"], 99)


def deviations(recorded, measured):
    d = np.asarray(measured) - np.asarray(recorded)
    return np.abs(d - np.median(d))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--passes", type=int, default=10)
    ap.add_argument("--target", type=float, default=0.005, help="largest deviation, s")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    import ros_harness                       # sets ROS_DOMAIN_ID and LOCALHOST discovery
    from arm_mocap.bags import open_bag_messages
    from arm_mocap.convert import convert
    from arm_mocap.synth import generate_session, write_session

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs, "
          f"ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}")
    jmax, j99 = bare_thread_jitter()
    print(f"bare SCHED_RR thread, 1000 wake-ups at 2.5 ms: late by max {jmax * 1e3:.2f} ms, "
          f"p99 {j99 * 1e3:.2f} ms")

    base = Path(tempfile.mkdtemp(prefix="player_timing_"))
    write_session(generate_session(args.seed, tasks=[1], trials_per_task=1), base / "session")
    _, paths = convert([base / "session"], base / "bags")
    bag = next(p for p in paths if p.name.startswith("trial_"))
    msgs = open_bag_messages(bag)
    topics = {m[0]: m[1] for m in msgs}
    print(f"bag {bag.name}: {len(msgs)} messages on {len(topics)} topics, "
          f"{(msgs[-1][2] - msgs[0][2]) * 1e-9:.3f} s")
    print(f"{'pass':>4} {'received':>9} {'src max ms':>11} {'src p99':>8} "
          f"{'rx max ms':>10} {'rx p99':>7}")
    group = ros_harness.ProcessGroup(base / "logs")
    (base / "logs").mkdir()
    worst_src = worst_rx = 0.0
    complete = True
    try:
        for k in range(args.passes):
            out = base / f"received_{k}.pickle"
            receiver = group.start_process(
                [sys.executable, str(RECEIVER), str(out), "/mocap_player/done",
                 *(f"{t}={typ}" for t, typ in topics.items())], name="timing_receiver")
            receiver.wait_for_output("receiver ready", timeout=60)
            player = group.start_node("arm_mocap", "mocap_player", ros_args=[
                "-p", f"bag:={bag}", "-p", "wait_for_subscribers:=15.0"])
            ros_harness.wait_for(lambda: receiver.returncode is not None, timeout=90,
                                 message="the receiver's record")
            player.stop()
            got = pickle.loads(out.read_bytes())
            rec_t, src_t, rx_t, n = [], [], [], 0
            for topic in topics:
                sent = [m[2] * 1e-9 for m in msgs if m[0] == topic]
                mine = [g for g in got if g[0] == topic]
                n += min(len(sent), len(mine))
                complete &= len(mine) == len(sent)
                rec_t += sent[:len(mine)]
                rx_t += [g[1] for g in mine[:len(sent)]]
                src_t += [g[2] for g in mine[:len(sent)]]
            src, rx = deviations(rec_t, src_t), deviations(rec_t, rx_t)
            worst_src, worst_rx = max(worst_src, src.max()), max(worst_rx, rx.max())
            print(f"{k:4d} {n:5d}/{len(msgs):<4d} {src.max() * 1e3:11.2f} "
                  f"{np.percentile(src, 99) * 1e3:8.2f} {rx.max() * 1e3:10.2f} "
                  f"{np.percentile(rx, 99) * 1e3:7.2f}")
    finally:
        group.stop_all()
    ok = complete and worst_src <= args.target and worst_rx <= args.target
    print(f"every message received: {'yes' if complete else 'NO'}; largest deviation: "
          f"publication {worst_src * 1e3:.2f} ms, reception {worst_rx * 1e3:.2f} ms "
          f"(target <= {args.target * 1e3:.1f} ms)  {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
