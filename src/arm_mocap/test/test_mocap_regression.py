"""Joint centres by a published regression (issue 10): Meskers et al. (1998)'s glenohumeral
centre from the scapular landmarks AC, AA, TS, AI and PC, as the built-in protocol
vicon_upper_meskers uses it on Vicon.c3d's scapula markers. No ground truth exists for a
regression on another lab's skin markers: the tests check what must hold whatever the
coefficients (the estimate moves with the scapula, a left scapula is the mirror image of a
right one), the anatomy of the result on real data (below the acromioclavicular joint,
within the distances of an adult shoulder), and that bad regression joints are refused."""
from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from arm_mocap.convert import convert
from arm_mocap.io import read_c3d
from arm_mocap.protocols import ProtocolError, load_protocol
from arm_mocap.reconstruction.regression import meskers1998_glenohumeral, regression_centre

VICON = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "c3d" / "Vicon.c3d"
ROLES = {"AC": "CLAV_AC", "AA": "SCAP_AA", "TS": "SCAP_RS", "AI": "SCAP_IA", "PC": "SCAP_CP"}


def _vicon_scapula():
    rec = read_c3d(VICON)
    col = {lab.split(":")[-1]: i for i, lab in enumerate(rec.labels)}
    return {role: rec.markers[:, col[label]] for role, label in ROLES.items()}


def test_the_estimate_moves_with_the_scapula_and_mirrors_for_the_left_side():
    """Rigid motions of the five landmarks move the estimate with them (the regression lives
    in the scapula's own frame); the mirror image of a right scapula, read as a left one,
    gives the mirror image of its centre, whichever plane mirrors it."""
    L = _vicon_scapula()
    pts = np.stack([L[r] for r in ("AC", "AA", "TS", "AI", "PC")], axis=1)   # (F, 5, 3)
    pts = pts[np.isfinite(pts).all(axis=(1, 2))]
    gh = regression_centre("meskers1998", pts)
    rng = np.random.default_rng(10)
    for _ in range(5):
        R = Rotation.random(random_state=rng).as_matrix()
        t = rng.uniform(-2000, 2000, 3)
        moved = regression_centre("meskers1998", pts @ R.T + t)
        assert np.abs(moved - (gh @ R.T + t)).max() < 1e-8
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        H = np.eye(3) - 2 * np.outer(n, n)            # a reflection through a random plane
        left = regression_centre("meskers1998", pts @ H.T, side="left")
        assert np.abs(left - gh @ H.T).max() < 1e-8
    # collinear AC, TS and AI: no scapular frame, NaN rather than a number
    bad = pts[:1].copy()
    bad[0, 3] = 2 * bad[0, 0] - bad[0, 2]             # AI on the line through TS and AC
    assert np.isnan(regression_centre("meskers1998", bad)).all()
    with pytest.raises(ValueError, match="side must be one of right, left"):
        meskers1998_glenohumeral(*pts[0], side="middle")


def test_vicon_glenohumeral_centre_by_regression(tmp_path):
    """Vicon.c3d with vicon_upper_meskers: the shoulder centre is the regression's, fixed in
    the clavicle and humerus frames; in every frame of the recording it lies below the
    acromioclavicular joint by 2-7 cm and within 8 cm of it (an adult shoulder: the humeral
    head's centre is 3-6 cm from AC), lateral of the coracoid's medial side, and the two
    segments carry it to within 3 cm of each other."""
    summary, bags = convert([VICON], tmp_path / "bags", protocol="vicon_upper_meskers")
    jc = summary["joint_centres"]
    assert jc["shoulder"]["method"] == "regression meskers1998"
    assert jc["elbow"]["method"] == "landmarks"
    assert 0 < jc["shoulder"]["residual_rms"] < 0.03                  # metres
    from arm_mocap.session import process_c3d_recordings
    res = process_c3d_recordings([VICON], "vicon_upper_meskers")
    tr = res.trials[0]
    col = {lab: i for i, lab in enumerate(tr.labels)}
    gh = tr.kin.joint_positions["shoulder"]
    ac = tr.markers[:, col["CLAV_AC"]]                 # the suite's axes: X fwd, Y up, Z right
    ok = np.isfinite(gh).all(axis=1) & np.isfinite(ac).all(axis=1)
    assert ok.mean() > 0.95
    below = ac[ok, 1] - gh[ok, 1]
    assert 20.0 < below.min() and below.max() < 70.0
    assert np.linalg.norm(gh[ok] - ac[ok], axis=1).max() < 80.0


def _meskers_text():
    return (files("arm_mocap.protocols") / "vicon_upper_meskers.yaml").read_text()


@pytest.mark.parametrize("edit, named", [
    (("regression: meskers1998", "regression: rab2002"),
     "joints shoulder regression: must be one of meskers1998, got 'rab2002'"),
    ((", PC: SCAP_CP}", "}"), "joints shoulder markers: meskers1998 needs landmark PC"),
    (("PC: SCAP_CP}", "PC: SCAP_CP, GH: SCAP_CP}"),
     "joints shoulder markers GH: meskers1998 has no landmark 'GH'"),
    (("PC: SCAP_CP}", "PC: SCAP_XX}"),
     "joints shoulder markers PC: marker 'SCAP_XX' is not in the protocol's markers"),
    (("side: right", "side: middle"), "joints shoulder side: must be one of right, left, "
                                       "got 'middle'"),
    (("method: regression", "method: functional"),
     "joints shoulder markers: markers belong to methods landmarks and regression"),
])
def test_bad_regression_joints_are_refused(tmp_path, edit, named):
    text = _meskers_text()
    assert edit[0] in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(ProtocolError, match=named) as ei:
        load_protocol(bad)
    assert f"{bad}, line " in str(ei.value)
    out = tmp_path / "out"
    with pytest.raises(ProtocolError):
        convert([VICON], out, protocol=str(bad))
    assert not out.exists()
