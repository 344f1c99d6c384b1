"""Segment kinematics (eq. 5.1-5.11, section 5.8.1) on exact cases and on synthetic sessions
against their ground truth."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from arm_mocap.reconstruction import (THESIS, best_plane, best_rotation, calibrate_segment,
                                      decompose, fit_joint_centre, planar_angles, plane_axes,
                                      relative_rotations, segment_frame)
from arm_mocap.reconstruction.angles import ISB, orientation
from arm_mocap.reconstruction.frames import SegmentMotion
from arm_mocap.trials import detect_movement

from mocap_testutil import SEEDS, model, session


def test_mocap_segment_frame_follows_eq_5_1_5_2():
    p1, p2, p3 = np.array([1.0, 2, 3]), np.array([1.0, 2, 13]), np.array([1.0, 7, 3])
    R = segment_frame(p1, p2, p3)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R[2], [0, 0, 1])           # k along p2 - p1
    np.testing.assert_allclose(R[1], [0, 1, 0])           # j: p3 in the yz plane
    np.testing.assert_allclose(R[0], [1, 0, 0])           # i = v x k
    assert np.isnan(segment_frame(p1, p2, p1 + (p2 - p1) * 2)).all()   # collinear


def test_mocap_local_frame_and_best_rotation_recover_an_exact_rigid_motion():
    rng = np.random.default_rng(3)
    local_true = rng.normal(0, 60, (6, 3))
    F = 300
    rot = Rotation.from_rotvec(rng.normal(0, 1.0, (F, 3)))
    pos = rng.normal(0, 500, (F, 3))
    X = pos[:, None, :] + np.einsum("fij,mj->fmi", rot.as_matrix(), local_true)
    seg = calibrate_segment("test", list(range(1, 7)), X[:20])
    # eq. 5.3-5.4: origin marker at 0, second on the z axis, third in the yz plane
    np.testing.assert_allclose(seg.local[0], 0, atol=1e-9)
    np.testing.assert_allclose(seg.local[1, :2], 0, atol=1e-9)
    assert abs(seg.local[2, 0]) < 1e-9
    assert seg.spread.max() < 1e-9 and seg.frames_used == 20
    hidden = rng.random((F, 6)) < 0.3
    Xh = X.copy()
    Xh[hidden] = np.nan
    m = best_rotation(seg.local, Xh)
    ok = (~hidden).sum(axis=1) >= 3
    assert (m.defined == ok).all()
    G = m.G[ok]
    np.testing.assert_allclose(np.einsum("fji,fjk->fik", G, G), np.broadcast_to(np.eye(3), G.shape),
                               atol=1e-10)
    assert np.allclose(np.linalg.det(G), 1.0)
    rec = m.o[:, None, :] + np.einsum("fij,mj->fmi", m.G, seg.local)
    np.testing.assert_allclose(rec[ok], X[ok], atol=1e-8)
    # scipy's own alignment agrees on a frame with noise
    Xn = X[5] + rng.normal(0, 1.0, (6, 3))
    m5 = best_rotation(seg.local, Xn[None])
    ref, _ = Rotation.align_vectors(Xn - Xn.mean(0), seg.local - seg.local.mean(0))
    np.testing.assert_allclose(m5.G[0], ref.as_matrix(), atol=1e-9)
    # collinear visible markers give no rotation
    line = np.array([[0, 0, 0], [0, 0, 10.0], [0, 0, 20.0]])
    assert not best_rotation(line, line[None]).defined[0]


def test_mocap_joint_centre_least_squares_is_exact_for_a_rigid_joint():
    rng = np.random.default_rng(5)
    F = 400
    c_p, c_d = np.array([10.0, -300, 20]), np.array([-15.0, 40, 5])
    Rp = Rotation.from_rotvec(rng.normal(0, 0.2, (F, 3)))
    Rrel = Rotation.from_rotvec(rng.normal(0, 0.8, (F, 3)))
    Rd = Rp * Rrel
    op = rng.normal(0, 50, (F, 3))
    C = op + Rp.apply(c_p)
    od = C - Rd.apply(c_d)
    mp = SegmentMotion(R=np.swapaxes(Rp.as_matrix(), 1, 2), o=op, visible=np.full(F, 3),
                       rms=np.zeros(F))
    md = SegmentMotion(R=np.swapaxes(Rd.as_matrix(), 1, 2), o=od, visible=np.full(F, 3),
                       rms=np.zeros(F))
    jc = fit_joint_centre("j", "p", "d", [mp], [md])
    np.testing.assert_allclose(jc.c_proximal, c_p, atol=1e-8)
    np.testing.assert_allclose(jc.c_distal, c_d, atol=1e-8)
    assert jc.residual_rms < 1e-8 and jc.frames == F


def test_mocap_relative_rotations_and_thesis_sequences():
    rng = np.random.default_rng(2)
    F = 50
    Gp = Rotation.random(F, random_state=4)
    th = np.column_stack([rng.uniform(-2, 2, F), rng.uniform(0.2, 2.5, F), rng.uniform(-2, 2, F)])
    rel = Rotation.from_euler("ZYZ", th)                         # Z, y, z: clavicle..forearm
    Gd = Gp * rel
    Rp = np.swapaxes(Gp.as_matrix(), 1, 2)                       # global -> local
    Rd = np.swapaxes(Gd.as_matrix(), 1, 2)
    R_i = relative_rotations(Rp, Rd)                             # eq. 5.11
    np.testing.assert_allclose(np.swapaxes(R_i, 1, 2), rel.as_matrix(), atol=1e-12)
    ang = decompose(orientation(THESIS, Rp, Rd), THESIS[3], unwrap=False)
    np.testing.assert_allclose(ang, th, atol=1e-9)
    # sternum / ground: theta1 about X, theta2 about Y (space), theta3 about z (body)
    t1, t2, t3 = 0.3, -0.5, 0.7
    G = (Rotation.from_rotvec([0, t2, 0]) * Rotation.from_rotvec([t1, 0, 0])
         * Rotation.from_rotvec([0, 0, t3])).as_matrix()
    a = decompose(orientation(THESIS, None, G.T[None]), THESIS[0])
    np.testing.assert_allclose(a[0], [t1, t2, t3], atol=1e-12)
    # hand / forearm: Y, Z, X about the forearm's (fixed) axes
    G = (Rotation.from_rotvec([t3, 0, 0]) * Rotation.from_rotvec([0, 0, t2])
         * Rotation.from_rotvec([0, t1, 0])).as_matrix()
    a = decompose(orientation(THESIS, np.eye(3)[None], G.T[None]), THESIS[4])
    np.testing.assert_allclose(a[0], [t1, t2, t3], atol=1e-12)


def test_mocap_plane_axes_follow_the_bio_arm_convention():
    n, x, y = plane_axes([0, 0, -1.0])             # sagittal plane, normal flipped to +Z
    np.testing.assert_allclose([n, x, y], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)

    class P:
        pass
    P.x, P.y = x, y
    S = np.zeros((3, 3))
    E = np.array([[0, -300.0, 0], [300.0, 0, 0], [0, 300.0, 0]])        # down, forward, up
    W = E + np.array([[250.0, 0, 0], [250.0, 250.0, 0], [0, 250.0, 0]])
    q = planar_angles(S, E, W, P)
    np.testing.assert_allclose(q[:, 0], [-np.pi / 2, 0.0, np.pi / 2], atol=1e-12)
    np.testing.assert_allclose(q[:, 1], [np.pi / 2, np.pi / 4, 0.0], atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_mocap_joint_centres_within_10_mm_of_truth(seed):
    s, m = session(seed), model(seed)
    for j, jc in m.joints.items():
        errs = []
        for t in s.trials:
            kin_pos = m.joint_positions(m.segment_motions(t.observed))[j]
            d = np.linalg.norm(kin_pos - t.pose.joints[j], axis=1)
            errs.append(d[np.isfinite(d)])
        e = np.concatenate(errs)
        rms = np.sqrt(np.mean(e ** 2))
        assert rms < 10.0, (seed, j, rms)
        assert jc.residual_rms < 10.0 and jc.frames > 5000
    # Table 5.4's segment lengths, within the same tolerance
    for seg, true in s.subject.lengths.items():
        assert abs(m.lengths[seg] - true) < 10.0, (seg, m.lengths[seg], true)


@pytest.mark.parametrize("seed", SEEDS)
def test_mocap_planar_angles_within_3_degrees_rms_of_truth(seed):
    s, m = session(seed), model(seed)
    n = 0
    for t in s.task_trials:
        if t.planar is None:
            continue
        kin = m.reconstruct(t.observed)
        err = np.degrees(kin.planar - t.planar)
        assert np.isfinite(err).mean() > 0.95
        rms = np.sqrt(np.nanmean(err ** 2, axis=0))
        assert (rms < 3.0).all(), (seed, t.name, t.task, rms)
        n += 1
    assert n == 15


@pytest.mark.parametrize("seed", SEEDS)
def test_mocap_movement_start_and_end_against_the_generated_timing(seed):
    """The detector (section 5.6.2's rule on the reconstructed hand marker) against the
    generator's own timing: within 3 frames of the instants the true wrist centre's speed
    crosses 5 % of its peak at the start, within 8 at the end (the rule's runs of more than
    five frames ignore a late small bump the true speed can have), and always inside the
    generated movement (after its onset, before its offset). bench/mocap_accuracy.py
    reports the errors."""
    s, m = session(seed), model(seed)
    for t in s.task_trials:
        kin = m.reconstruct(t.observed)
        mv = detect_movement(m.hand_marker(t.observed, kin), s.rate)
        tt, r = t.timing, s.rate
        assert abs(mv.start - tt.threshold_start * r) <= 3, (seed, t.name, mv.start, tt)
        assert abs(mv.end - tt.threshold_end * r) <= 8, (seed, t.name, mv.end, tt)
        assert tt.onset * r < mv.start < mv.end < tt.offset * r, (seed, t.name, mv, tt)
        assert mv.complete


def test_mocap_recreated_markers_and_calibration_check():
    s, m = session(1), model(1)
    t = s.task_trials[0]
    kin = m.reconstruct(t.observed)
    # markers re-created from the rotations (Figures 5.7-5.8): close, worst on the humerus
    worst = {seg: max(r.values()) for seg, r in kin.residual_rms.items()}
    assert worst["humerus"] == max(worst.values())
    assert all(v < 6.0 for v in worst.values()), worst
    for seg in ("forearm", "clavicle"):
        assert worst[seg] < 2.0
    # the end calibration agrees with the calibration (section 5.2.5)
    assert max(m.calibration_check.values()) < 1.0


def test_mocap_isb_option_gives_anatomical_elbow_flexion():
    s, m = session(1), model(1)
    t = next(x for x in s.task_trials if x.task == 1)
    kin = m.reconstruct(t.observed, sequences="isb")
    assert kin.angle_names[9:12] == list(ISB[3].names)
    flex = kin.angles[:, kin.angle_names.index("elbow_flexion")]
    err = np.degrees(flex - t.motion.elbow_flexion)
    assert np.sqrt(np.nanmean(err ** 2)) < 5.0
    th = m.reconstruct(t.observed, sequences="thesis")
    assert th.angle_names[6:9] == ["shoulder_Z", "shoulder_y", "shoulder_z"]
    with pytest.raises(ValueError, match="unknown angle sequences"):
        m.reconstruct(t.observed, sequences="euler")


def test_mocap_best_plane_falls_back_to_sagittal_without_motion():
    G = np.broadcast_to(np.eye(3), (20, 3, 3)).copy()
    p = best_plane([G, G])
    assert p.fallback and np.allclose(p.normal, [0, 0, 1])
