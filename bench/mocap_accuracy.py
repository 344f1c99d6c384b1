"""Reconstruction accuracy on synthetic sessions against their ground truth.

    python bench/mocap_accuracy.py [--seeds 1 2 3 4 5 6] [--runs numbered thesis c3d c3d_isb]

Per seed and naming, a whole synthetic session is written as NDI files and processed as a
session directory (arm_mocap.session.process_session, as `arm-mocap convert` does); the
result is compared with the generator's truth. Namings: ``numbered`` (``c#001.cal``,
``c#001.tsk`` ..., ``o#001.0mg``) and ``thesis`` (Table B.3 in full: ``c#.cal``, a
range-of-motion trial ``c#rom.tsk`` without a task, the numbered tasks, ``c#.end``,
``o#.0mg``; the same trials otherwise), which must convert as accurately; ``c3d`` writes the
same sessions as C3D files (arm_mocap.synth.c3d) and reconstructs them with the C3D path and
thesis18, ``c3d_isb`` with thesis18_isb (the elbow between the ISB epicondyle landmarks, the
wrist between the styloids; issue 10's targets: functional GH within 15 mm, landmark centres
within 5 mm, planar angles and the ISB elbow flexion within 3 deg RMS, the latter against
the ISB flexion of the generator's own landmarks, arm_mocap.synth.c3d.isb_elbow_flexion):

* joint centres: RMS over every frame of every trial of |estimated - true| global position
  (mm), per joint (target < 10 mm);
* planar angles q1, q2 of the planar tasks (1, 2, 7): the worst trial's RMS error (deg)
  (target < 3 deg);
* movement start and end (section 5.6.2's detector on the reconstructed hand marker)
  against the generator's own timing, never against the detector run on clean data:
  the largest |detected - true| over the 45 task trials, in frames, where "true" is the
  instant the true wrist centre's speed first rises above / last falls below 5 % of its
  peak (target: start <= 3, end <= 8 frames; the rule's runs of more than five frames
  ignore a small late bump of the true speed, which moves the end earlier), and the
  detector's mean (SD) offset from the generated movement's onset and offset (a 5 %
  threshold starts after the onset and ends before the offset by design: reported);
* EMG envelope: max |envelope - scipy filtfilt reference| (target <= 1e-9);
* segment lengths (Table 5.4): largest |estimated - true| (mm).

Exits 1 if any target is missed.
"""
import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.signal import butter, filtfilt

from arm_mocap.io import read_c3d, read_ndi
from arm_mocap.session import process_c3d_recordings, process_session
from arm_mocap.synth import generate_session, write_session
from arm_mocap.synth.c3d import isb_elbow_flexion, write_c3d_session

# (label, file format, naming, protocol)
RUNS = {"numbered": ("ndi", "numbered", "thesis18"), "thesis": ("ndi", "thesis", "thesis18"),
        "c3d": ("c3d", "numbered", "thesis18"), "c3d_isb": ("c3d", "numbered", "thesis18_isb")}


def evaluate(seed, base, naming="numbered", fmt="ndi", protocol="thesis18"):
    s = generate_session(seed, naming=naming)
    d = Path(base) / f"s{seed}_{naming}_{fmt}_{protocol}"
    isb = None
    if fmt == "c3d":
        paths = write_c3d_session(s, d)
        static = d / f"{s.trials[0].name}.c3d"
        res = process_c3d_recordings(paths, protocol, static=static)
        if protocol == "thesis18_isb":          # ISB elbow flexion against the ISB truth
            isb_res = process_c3d_recordings(paths, protocol, static=static, sequences="isb")
            truth_by = {t.name: t for t in s.trials}
            isb = max(float(np.sqrt(np.nanmean(np.degrees(
                tr.kin.angles[:, tr.kin.angle_names.index("elbow_flexion")]
                - isb_elbow_flexion(truth_by[tr.file_id])) ** 2))) for tr in isb_res.trials)
    else:
        write_session(s, d)
        res = process_session(d, protocol=protocol)
    truth = {t.name: t for t in s.trials}
    assert sorted(truth) == sorted(tr.file_id for tr in res.trials), "trials do not match"
    jc = {j: [] for j in res.model.joints}
    planar, start, end, onset, offset = [], [], [], [], []
    functional = [tr.name for tr in res.trials if tr.kind == "functional"]
    in_stats = {n for st in res.task_stats.values() for n in st.trials}
    assert not in_stats & set(functional), "a functional trial entered a task's statistics"
    for tr in res.trials:
        t = truth[tr.file_id]
        for j, p in tr.kin.joint_positions.items():
            e = np.linalg.norm(p - t.pose.joints[j], axis=1)
            jc[j].append(e[np.isfinite(e)])
        if t.planar is not None:
            err = np.degrees(tr.kin.planar - t.planar)
            planar.append(np.sqrt(np.nanmean(err ** 2, axis=0)))
        if t.kind == "task":
            tt, r = t.timing, tr.rate
            start.append(abs(tr.movement.start - tt.threshold_start * r))
            end.append(abs(tr.movement.end - tt.threshold_end * r))
            onset.append(tr.movement.start - tt.onset * r)
            offset.append(tr.movement.end - tt.offset * r)
    b, a = butter(2, 10.0 / 1200.0)
    if fmt == "c3d":                        # no background file: each trial's own mean
        def raw(tr):
            x = read_c3d(tr.emg_source).analog
            return np.abs(x - x.mean(axis=0))
    else:
        bg = read_ndi(next(d.glob("o#*.0mg"))).analog.mean(axis=0)

        def raw(tr):
            return np.abs(read_ndi(tr.emg_source).analog - bg)
    env = max(np.abs(tr.emg_envelope - filtfilt(b, a, raw(tr), axis=0)).max()
              for tr in res.trials)
    lengths = max(abs(res.model.lengths[k] - v) for k, v in s.subject.lengths.items())
    return {"jc": {j: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for j, v in jc.items()},
            "planar": np.max(planar, axis=0), "start": max(start), "end": max(end),
            "onset": (float(np.mean(onset)), float(np.std(onset, ddof=1))),
            "offset": (float(np.mean(offset)), float(np.std(offset, ddof=1))),
            "env": env, "lengths": lengths, "trials": len(res.trials), "isb": isb,
            "functional": functional}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--runs", nargs="+", default=list(RUNS), choices=list(RUNS),
                    help="numbered / thesis: NDI sessions in either naming with thesis18; "
                         "c3d: the same sessions as C3D files with thesis18; c3d_isb: as C3D "
                         "with the ISB landmarks and thesis18_isb (landmark elbow and wrist)")
    args = ap.parse_args()
    ok = True
    for name in args.runs:
        ok &= run(args.seeds, name)
    print(("PASS" if ok else "FAIL") + ": joint centres < 10 mm, planar < 3 deg RMS, start <= 3 "
          "and end <= 8 frames of the true 5 % instants, envelope <= 1e-9")
    return 0 if ok else 1


def run(seeds, name):
    fmt, naming, protocol = RUNS[name]
    ok = True
    print(f"\n{name}: {fmt.upper()} files, {naming} naming, protocol {protocol}")
    print("seed | joint-centre RMS (mm)       | planar RMS, worst | start/end vs 5 %  | "
          "detected - onset, - offset | envelope | lengths")
    print("     |    SC    GH  elbow  wrist   | trial (deg) q1  q2 | max (frames)      | "
          "mean (SD) frames           | max err  | (mm)")
    with tempfile.TemporaryDirectory(prefix="mocap_acc_") as base:
        for seed in seeds:
            r = evaluate(seed, base, naming, fmt, protocol)
            j = r["jc"]
            print(f"{seed:4d} | {j['sternoclavicular']:5.2f} {j['shoulder']:5.2f} "
                  f"{j['elbow']:6.2f} {j['wrist']:6.2f}   |      {r['planar'][0]:5.2f} "
                  f"{r['planar'][1]:5.2f} |   {r['start']:4.2f}   {r['end']:4.2f}   | "
                  f"{r['onset'][0]:+5.2f} ({r['onset'][1]:4.2f}), {r['offset'][0]:+5.2f} "
                  f"({r['offset'][1]:4.2f})  | {r['env']:.1e}  | {r['lengths']:5.2f}")
            ok &= max(j.values()) < 10.0 and r["planar"].max() < 3.0
            ok &= r["start"] <= 3 and r["end"] <= 8 and r["env"] <= 1e-9
            if r["isb"] is not None:
                print(f"       ISB elbow flexion (Wu et al. frames from the landmarks) vs the "
                      f"ISB flexion of the true landmarks: worst trial {r['isb']:.2f} deg RMS")
                ok &= r["isb"] < 3.0 and j["elbow"] < 5.0 and j["wrist"] < 5.0
                ok &= j["shoulder"] < 15.0
    print(f"     ({r['trials']} trials per session; functional, converted, in no task's "
          f"statistics: {', '.join(r['functional']) or 'none'})")
    return ok


if __name__ == "__main__":
    sys.exit(main())
