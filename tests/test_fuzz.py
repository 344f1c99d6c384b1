"""Seeded mutation fuzzing of every reader of untrusted files and requests (fuzz_targets.py):
each input is accepted or rejected with the format's own error, never another exception, and
for C3D never only by the child-process guard (ezc3d crashing or hanging). The long runs are
``bench/fuzz.py --target T --minutes M``."""
import pytest

import fuzz_targets as ft

# cases per target in the normal run (a case of the problem loader costs 0.3 s: it loads
# the model; the others 1-70 ms)
CASES = {"ndi": 400, "c3d": 300, "dynaflex": 200, "yaml_graph": 200, "problem": 80,
         "eval_json": 400, "session_summary": 300, "result_summary": 300,
         "protocol": 300}


@pytest.mark.parametrize("name", sorted(ft.TARGETS))
def test_fuzz_target_accepts_or_rejects_cleanly(name):
    target = ft.TARGETS[name]
    counts, defects = {"accepted": 0, "rejected": 0}, []
    for i, data in enumerate(ft.cases(target, seed=20261217, count=CASES[name])):
        try:
            kind, _ = ft.outcome(target, data)
            counts[kind] += 1
        except ft.Defect as exc:
            defects.append(f"case {i} ({len(data)} bytes): {exc}")
    assert not defects, "\n".join(defects[:10])
    # the mutations reach both sides of the reader (a fuzzer that is always rejected
    # tests only the first check; one that is always accepted tests nothing)
    assert counts["accepted"] >= 2 and counts["rejected"] >= CASES[name] // 10, counts


def test_mutations_are_seeded_and_change_the_input():
    target = ft.TARGETS["dynaflex"]
    a = ft.cases(target, seed=7, count=40)
    assert a == ft.cases(target, seed=7, count=40)
    assert a != ft.cases(target, seed=8, count=40)
    seeds = target.seeds()
    assert sum(1 for d in a[len(seeds):] if d not in seeds) >= 35
