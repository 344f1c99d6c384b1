"""How plausible the reconstruction of another lab's C3D recording is (issue 10).

    python bench/vicon_plausibility.py [--out output/vicon_plausibility.png]

../shared/data/c3d/Vicon.c3d (a right shoulder/arm study, 51 markers at 100 Hz) is
reconstructed with the built-in vicon_upper protocol, as `arm-mocap convert Vicon.c3d
--protocol vicon_upper` does. There is no ground truth for a real recording, so the checks are
of plausibility, each against something the reconstruction did not produce:

* elbow flexion from the reconstructed joint centres (GH, elbow, wrist) against the angle
  of three raw markers (acromion tip, lateral epicondyle, radial styloid): correlation and
  offset (target: correlation > 0.99);
* continuity: the largest frame-to-frame change of every ISB joint angle (Wu et al. 2005
  frames from the protocol's landmarks; target < 10 deg at 100 Hz). The thesis's sequences
  are reported too: its sternum sequence (X, Y, z against the laboratory) has its middle
  angle near -90 deg whenever the sternum frame's z axis is vertical (-80 deg on the
  synthetic subject, -65 to -90 deg here), so sternum_Y and sternum_z jump in gimbal lock;
  they are not judged;
* ranges: elbow flexion within 0-160 deg, segment lengths within adult ranges (humerus
  25-38 cm, forearm 20-32 cm);
* joint-centre residuals (the distance between a centre as carried by its two segments);
* the glenohumeral centre by the published regression of Meskers et al. (1998) on the
  scapula markers (protocol vicon_upper_meskers) beside the functional one: where each lies
  from the acromioclavicular marker, how far apart they are (reported, not judged: neither
  is the truth), and that the regression's lies 20-70 mm below AC in every frame.

Writes a figure (elbow flexion both ways, the planar angles, the shoulder angles) and exits
1 if a target is missed.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

from arm_mocap.io import read_c3d
from arm_mocap.session import process_c3d_recordings

VICON = Path(__file__).resolve().parents[2] / "shared" / "data" / "c3d" / "Vicon.c3d"


def flexion(a, b, c):
    """180 deg minus the angle at b of a-b-c (deg): 0 = straight."""
    u, v = a - b, c - b
    cos = np.sum(u * v, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return 180.0 - np.degrees(np.arccos(np.clip(cos, -1, 1)))


def evaluate(path=VICON):
    res = process_c3d_recordings([path], "vicon_upper")
    tr = res.trials[0]
    k = tr.kin
    jp = k.joint_positions
    model = flexion(jp["shoulder"], jp["elbow"], jp["wrist"])
    rec = read_c3d(path)
    labels = [lab.split(":")[-1] for lab in rec.labels]
    m = {lab: rec.markers[:, labels.index(lab)] for lab in ("ACRO_tip", "EPICl", "STYLr")}
    raw = flexion(m["ACRO_tip"], m["EPICl"], m["STYLr"])
    ok = np.isfinite(model) & np.isfinite(raw)
    ang = np.degrees(k.angles)
    jumps = np.nanmax(np.abs(np.diff(ang, axis=0)), axis=0)
    isb = process_c3d_recordings([path], "vicon_upper", sequences="isb").trials[0].kin
    isb_ang = np.degrees(isb.angles)
    isb_jumps = np.nanmax(np.abs(np.diff(isb_ang, axis=0)), axis=0)
    isb_flex = isb_ang[:, isb.angle_names.index("elbow_flexion")]
    okf = ok & np.isfinite(isb_flex)
    # the glenohumeral centre by Meskers et al. (1998)'s regression on the scapula markers
    reg = process_c3d_recordings([path], "vicon_upper_meskers")
    rt = reg.trials[0]
    ac = rt.markers[:, rt.labels.index("CLAV_AC")]
    gh_reg, gh_fun = rt.kin.joint_positions["shoulder"], jp["shoulder"]
    gh = {"distance": np.linalg.norm(gh_reg - gh_fun, axis=1),
          "regression_from_ac": np.nanmean(gh_reg - ac, axis=0),
          "functional_from_ac": np.nanmean(gh_fun - ac, axis=0),
          "below_ac": ac[:, 1] - gh_reg[:, 1],
          "residual": reg.model.joints["shoulder"].residual_rms,
          "humerus": reg.model.lengths["humerus"] / 10.0}
    return {"res": res, "trial": tr, "gh": gh, "t": np.arange(len(model)) / tr.rate, "model": model,
            "raw": raw, "corr": float(np.corrcoef(model[ok], raw[ok])[0, 1]),
            "offset": float(np.mean(model[ok] - raw[ok])), "angles": ang,
            "jumps": dict(zip(k.angle_names, map(float, jumps))),
            "isb_jumps": dict(zip(isb.angle_names, map(float, isb_jumps))),
            "isb_ranges": {n: (float(np.nanmin(isb_ang[:, i])), float(np.nanmax(isb_ang[:, i])))
                           for i, n in enumerate(isb.angle_names)},
            "isb_flexion": isb_flex,
            "isb_corr": float(np.corrcoef(isb_flex[okf], raw[okf])[0, 1]),
            "lengths": {s: v / 10.0 for s, v in res.model.lengths.items()},
            "residuals": {j: c.residual_rms for j, c in res.model.joints.items()},
            "defined": k.defined_fraction}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="output/vicon_plausibility.png")
    args = ap.parse_args()
    r = evaluate()
    model, raw = r["model"], r["raw"]
    print(f"elbow flexion from the joint centres: {np.nanmin(model):.1f}-{np.nanmax(model):.1f} "
          f"deg; from raw markers {np.nanmin(raw):.1f}-{np.nanmax(raw):.1f} deg; correlation "
          f"{r['corr']:.4f}, mean offset {r['offset']:+.1f} deg")
    print(f"ISB elbow flexion {np.nanmin(r['isb_flexion']):.1f}-"
          f"{np.nanmax(r['isb_flexion']):.1f} deg, correlation with the raw markers' angle "
          f"{r['isb_corr']:.4f}")
    print("ISB angles, range and largest frame-to-frame change (deg):")
    for n, (lo, hi) in r["isb_ranges"].items():
        print(f"  {n:34s} {lo:7.1f} .. {hi:6.1f}   {r['isb_jumps'][n]:4.1f}")
    print("thesis sequences, largest frame-to-frame change (deg; sternum_Y/z in gimbal "
          "lock, not judged): " + ", ".join(f"{n} {v:.1f}" for n, v in r["jumps"].items()))
    print("segment lengths (cm): " + ", ".join(f"{s} {v:.1f}" for s, v in r["lengths"].items()))
    print("joint-centre residual RMS (mm): " + ", ".join(
        f"{j} {v:.1f}" for j, v in r["residuals"].items()))
    print("segments defined (fraction of frames): " + ", ".join(
        f"{s} {v:.3f}" for s, v in r["defined"].items()))
    g = r["gh"]
    print("glenohumeral centre, functional (vicon_upper) and by the regression of Meskers et "
          "al. 1998 (vicon_upper_meskers), from CLAV_AC (mm; X forward, Y up, Z right): "
          f"functional {np.round(g['functional_from_ac'], 1)}, regression "
          f"{np.round(g['regression_from_ac'], 1)}; apart by {np.nanmean(g['distance']):.1f} "
          f"mm (max {np.nanmax(g['distance']):.1f}); the regression's residual RMS "
          f"{g['residual']:.1f} mm, humerus {g['humerus']:.1f} cm; below AC by "
          f"{np.nanmin(g['below_ac']):.1f}-{np.nanmax(g['below_ac']):.1f} mm")
    ok = r["corr"] > 0.99 and r["isb_corr"] > 0.98 and max(r["isb_jumps"].values()) < 10.0
    ok &= 0.0 <= np.nanmin(model) and np.nanmax(model) <= 160.0
    ok &= 25 <= r["lengths"]["humerus"] <= 38 and 20 <= r["lengths"]["forearm"] <= 32
    ok &= 20.0 < np.nanmin(g["below_ac"]) and np.nanmax(g["below_ac"]) < 70.0
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    t = r["t"]
    ax[0].plot(t, model, label="from the reconstructed joint centres")
    ax[0].plot(t, raw, "--", label="from raw markers ACRO_tip-EPICl-STYLr")
    ax[0].set_ylabel("elbow flexion (deg)")
    ax[0].legend(fontsize=8)
    q = np.degrees(r["trial"].kin.planar)
    ax[1].plot(t, q[:, 0], label="q1 (shoulder)")
    ax[1].plot(t, q[:, 1], label="q2 (elbow)")
    ax[1].set_ylabel("planar angles (deg)")
    ax[1].legend(fontsize=8)
    names = r["trial"].kin.angle_names
    for i, n in enumerate(names):
        if n.startswith("shoulder"):
            ax[2].plot(t, r["angles"][:, i], label=n)
    ax[2].set_ylabel("shoulder angles (deg)")
    ax[2].set_xlabel("time (s)")
    ax[2].legend(fontsize=8)
    fig.suptitle("Vicon.c3d reconstructed with protocol vicon_upper")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")
    print(("PASS" if ok else "FAIL") + ": correlation > 0.99 (ISB flexion > 0.98), ISB "
          "frame-to-frame < 10 deg, elbow 0-160 deg, humerus 25-38 cm, forearm 20-32 cm, "
          "regression GH 20-70 mm below AC")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
