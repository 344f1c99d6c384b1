"""Motion of the synthetic subject: the nine tasks of section 5.2.4 as joint rotations.

A posture is (phi, alpha, psi, yaw) for the shoulder (humerus relative to clavicle):
elevation ``alpha`` about the horizontal axis u(phi) = (-sin phi, 0, cos phi) (phi = 0: the
sagittal plane, forward flexion; phi = 90 deg: the frontal plane, abduction), axial rotation
``psi`` (psi = 0 puts the elbow's flexion axis along u(phi), so that shoulder elevation and
elbow flexion happen in one plane), and a rotation ``yaw`` about the vertical (horizontal
adduction); the elbow (flexion about the humerus's lateral axis, then pronation about the
forearm's long axis), the wrist (flexion, deviation). Between a task's start and end
postures the shoulder follows the geodesic (one fixed axis, hence planar motion for the
planar tasks), timed by a minimum-jerk profile, with bumps for the curved, non-planar tasks,
the elbow's flexion-extension during the vertical reach and the humerus's small counter
movement before shoulder flexion (section 5.8.2).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

DEG = np.pi / 180.0

REST = dict(phi=10.0, alpha=6.0, psi=0.0, yaw=0.0, elbow=12.0, pron=0.0, wflex=0.0, wdev=0.0)

# per task: start posture, end posture, movement time (s), elbow bump (deg), shoulder bump
# (rotation vector in the humerus frame, deg), counter movement (fraction of the shoulder
# rotation), planar flag (clavicle held, no shoulder bump)
TASK_MOTIONS = {
    1: dict(start=REST, end=dict(REST, alpha=165.0, elbow=8.0, wflex=-10.0),
            time=1.13, elbow_bump=65.0, counter=0.03, planar=True),
    2: dict(start=dict(REST, phi=90.0, alpha=90.0, psi=90.0, elbow=10.0, pron=-20.0),
            end=dict(REST, phi=90.0, alpha=90.0, psi=90.0, yaw=115.0, elbow=130.0, pron=-20.0,
                     wflex=15.0),
            time=1.05, elbow_bump=0.0, counter=0.0, planar=True),
    3: dict(start=dict(REST, phi=-40.0, alpha=25.0, psi=-60.0, elbow=95.0, pron=40.0,
                       wflex=10.0, wdev=-10.0),
            end=dict(REST, phi=15.0, alpha=105.0, psi=0.0, elbow=20.0, pron=0.0, wflex=-15.0),
            time=1.15, bump=(0.0, 0.0, 14.0)),
    4: dict(start=dict(REST, phi=-40.0, alpha=25.0, psi=-60.0, elbow=95.0, pron=40.0,
                       wflex=10.0, wdev=-10.0),
            end=dict(REST, phi=15.0, alpha=105.0, psi=0.0, elbow=20.0, pron=0.0, wflex=-15.0),
            time=0.62, bump=(0.0, 0.0, 10.0)),
    5: dict(start=dict(REST, phi=40.0, alpha=35.0, psi=10.0, elbow=85.0, pron=60.0),
            end=dict(REST, phi=-25.0, alpha=45.0, psi=-30.0, elbow=95.0, pron=60.0, wdev=15.0),
            time=1.0, elbow_bump=-20.0, bump=(0.0, 0.0, 20.0)),
    6: dict(start=dict(REST, phi=-40.0, alpha=25.0, psi=-60.0, elbow=95.0, pron=40.0,
                       wflex=10.0, wdev=-10.0),
            end=dict(REST, phi=70.0, alpha=150.0, psi=40.0, elbow=135.0, pron=20.0,
                     wflex=-20.0),
            time=1.21, elbow_bump=10.0, bump=(15.0, 0.0, -15.0)),
    7: dict(start=REST, end=dict(REST, alpha=160.0, elbow=10.0, wflex=-10.0),
            time=1.318, elbow_bump=55.0, counter=0.05, planar=True),
    8: dict(start=dict(REST, phi=20.0, alpha=30.0, elbow=85.0, pron=30.0),
            end=dict(REST, phi=20.0, alpha=100.0, elbow=40.0, pron=30.0, wflex=-15.0),
            time=1.4, elbow_bump=10.0, bump=(0.0, 0.0, 8.0)),
    9: dict(start=dict(REST, phi=20.0, alpha=100.0, elbow=40.0, pron=30.0, wflex=-15.0),
            end=dict(REST, phi=20.0, alpha=30.0, elbow=85.0, pron=30.0),
            time=1.3, elbow_bump=-10.0, bump=(0.0, 0.0, -8.0)),
}
ANGLE_KEYS = ("phi", "alpha", "psi", "yaw", "elbow", "pron", "wflex", "wdev")


def shoulder_rotation(phi, alpha, psi, yaw):
    """Humerus orientation relative to the clavicle for a posture (degrees)."""
    phi, alpha, psi, yaw = (np.asarray(x, float) * DEG for x in (phi, alpha, psi, yaw))
    u = np.stack([-np.sin(phi), np.zeros_like(phi), np.cos(phi)], axis=-1)
    return (Rotation.from_rotvec(np.stack([0 * yaw, yaw, 0 * yaw], -1))
            * Rotation.from_rotvec(u * alpha[..., None])
            * Rotation.from_rotvec(np.stack([0 * psi, psi - phi, 0 * psi], -1)))


def minimum_jerk(tau):
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau ** 2)


@dataclass
class TrialMotion:
    """Joint rotations of one trial, sampled at the marker frames."""
    t: np.ndarray                      # (F,) s
    R: dict                            # joint -> Rotation (F,) of child relative to parent
    thorax_R: Rotation                 # (F,) thorax orientation in the laboratory
    thorax_shift: np.ndarray           # (F, 3) mm, sway of the thorax origin
    onset: float                       # s, start of the minimum-jerk profile
    offset: float                      # s, its end
    planar: bool = False
    params: dict = field(default_factory=dict)
    elbow_flexion: np.ndarray = None   # (F,) rad
    pronation: np.ndarray = None       # (F,) rad
    wrist_flexion: np.ndarray = None   # (F,) rad


def _perturb(posture, rng, sd):
    return {k: posture[k] + (rng.normal(0.0, sd) if sd else 0.0) for k in ANGLE_KEYS}


def clavicle_angles(p):
    """(elevation, protraction) of the clavicle (deg) that goes with a shoulder posture."""
    return 2.0 + 0.15 * p["alpha"], -0.15 * p["phi"] + 0.10 * p["yaw"]


def clavicle_rotation(elev, prot):
    elev, prot = np.asarray(elev, float) * DEG, np.asarray(prot, float) * DEG
    z = np.zeros_like(elev)
    return Rotation.from_rotvec(np.stack([z, prot, z], -1)) * Rotation.from_rotvec(
        np.stack([-elev, z, z], -1))


def _sway(rng, t, rot_deg=0.3, shift_mm=0.5):
    w = rng.uniform(2 * np.pi / 5.0, 2 * np.pi / 2.5, 3)
    ph = rng.uniform(0, 2 * np.pi, (2, 3))
    rv = rot_deg * DEG * np.sin(t[:, None] * w + ph[0])
    sh = shift_mm * np.sin(t[:, None] * w[::-1] + ph[1])
    return Rotation.from_rotvec(rv), sh


# a range-of-motion (functional) trial: from rest to high elevation in the scapular plane with
# a large elbow flexion and shoulder axial and horizontal excursions on the way, so every
# joint of the arm moves (what a functional joint-centre fit, eq. 5.9, wants); no task
ROM_MOTION = dict(start=REST, end=dict(REST, phi=35.0, alpha=135.0, psi=25.0, elbow=30.0,
                                      pron=40.0, wflex=-20.0, wdev=10.0),
                  time=2.2, elbow_bump=95.0, bump=(25.0, 0.0, 25.0))


def task_motion(task, rng, rate, variability=1.0, profile=None):
    """A trial of ``task`` (1..9): rest, the movement, rest; jittered per trial.
    ``profile``: the criterion that times a planar task (see :func:`spec_motion`)."""
    return spec_motion(TASK_MOTIONS[int(task)], rng, rate, variability, profile)


def rom_motion(rng, rate, variability=1.0):
    """A range-of-motion trial (:data:`ROM_MOTION`): rest, the movement, rest."""
    return spec_motion(ROM_MOTION, rng, rate, variability)


def spec_motion(spec, rng, rate, variability=1.0, profile=None):
    """A trial of a motion ``spec`` (an entry of :data:`TASK_MOTIONS`), jittered per trial.

    ``profile`` (planar tasks): a callable ``profile(start, end) -> (tau, q, T)`` giving
    the motion of a criterion between the trial's start and end postures in bio_arm's
    planar angles (q1 = shoulder elevation - 90 deg from the anterior axis, q2 = elbow
    flexion; rad): q (K, 2) at normalised times tau (K,), lasting T s. The shoulder then
    turns about the plane's axis as q1 does, the elbow flexes as q2, in T (a motion that
    is the outcome of a criterion, arm_optimizer.identification.CriterionMotion); without
    it, the minimum-jerk profile with its bumps."""
    sd = 3.0 * variability
    p0 = _perturb(spec["start"], rng, sd)
    p1 = _perturb(spec["end"], rng, sd)
    planar = bool(spec.get("planar"))
    if planar:
        # one plane throughout: the shoulder moves about one axis that is also the elbow's
        # flexion axis. Per trial, the moving angle (alpha or yaw) varies at both ends and the
        # plane's orientation (phi) as a whole; psi stays exact.
        plane_shift = rng.normal(0.0, sd) if spec["start"]["phi"] < 45 else 0.0
        for k in ("phi", "alpha", "psi", "yaw"):
            a, b = spec["start"][k], spec["end"][k]
            moving = a != b
            p0[k] = a + (rng.normal(0.0, sd) if moving else 0.0)
            p1[k] = b + (rng.normal(0.0, sd) if moving else 0.0)
            if k == "phi":
                p0[k] += plane_shift
                p1[k] += plane_shift
    T = spec["time"] * (1.0 + 0.03 * variability * rng.normal())
    planned = None
    if profile is not None and planar:
        q_start = np.radians([p0["alpha"] - 90.0, p0["elbow"]])
        q_end = np.radians([p1["alpha"] - 90.0, p1["elbow"]])
        ptau, pq, T = profile(q_start, q_end)
        planned = (np.asarray(ptau, float), np.asarray(pq, float), q_start, q_end)
    rest0 = rng.uniform(0.5, 0.8)
    rest1 = rng.uniform(0.5, 0.8)
    n = int(round((rest0 + T + rest1) * rate))
    t = np.arange(n) / rate
    tau = (t - rest0) / T
    s = minimum_jerk(tau)
    bump = np.sin(np.pi * s)
    # shoulder: along the geodesic from the start to the end posture (fixed axis)
    R0 = shoulder_rotation(*(p0[k] for k in ("phi", "alpha", "psi", "yaw")))
    R1 = shoulder_rotation(*(p1[k] for k in ("phi", "alpha", "psi", "yaw")))
    v = (R0.inv() * R1).as_rotvec()
    # the counter movement (section 5.8.2): the humerus pulled back before it swings forward,
    # a dip of `counter` of the rotation over the first 35 % of the movement's time (a sin^2
    # bump: it leaves rest with zero speed). In time,
    # not in s: s rises as tau^3 there, so the dip really reverses the shoulder (in s,
    # sigma = s - c sin(pi s / 0.35) is monotone for c <= 0.35 / pi and never did)
    counter = spec.get("counter", 0.0) * (1.0 + 0.2 * rng.normal())
    cm = -counter * np.sin(np.pi * np.clip(tau / 0.35, 0.0, 1.0)) ** 2   # from rest, smooth
    sigma = s + cm
    if planned is not None:
        # the criterion's shoulder: its q1 as the fraction of the rotation from start to end
        ptau, pq, q_start, q_end = planned
        tq = np.clip(tau, 0.0, 1.0)
        sigma = (np.interp(tq, ptau, pq[:, 0]) - q_start[0]) / (q_end[0] - q_start[0])
    R_sh = R0 * Rotation.from_rotvec(sigma[:, None] * v[None, :])
    if not planar and "bump" in spec:
        b = np.asarray(spec["bump"], float) * DEG * (1.0 + 0.1 * rng.normal())
        R_sh = R_sh * Rotation.from_rotvec(bump[:, None] * b[None, :])
    # clavicle: follows the shoulder posture (held for the planar tasks)
    e0, r0 = clavicle_angles(p0)
    e1, r1 = clavicle_angles(p1)
    if planar:
        R_sc = clavicle_rotation(np.full(n, e0), np.full(n, r0))
    else:
        R_sc = clavicle_rotation(e0 + (e1 - e0) * s + 3.0 * bump, r0 + (r1 - r0) * s)
    eb = spec.get("elbow_bump", 0.0) * (1.0 + 0.1 * variability * rng.normal())
    elbow = (p0["elbow"] + (p1["elbow"] - p0["elbow"]) * s + eb * bump) * DEG
    elbow = np.maximum(elbow, 2.0 * DEG)
    if planned is not None:
        ptau, pq, _, _ = planned
        elbow = np.interp(np.clip(tau, 0.0, 1.0), ptau, pq[:, 1])
    pron = (p0["pron"] + (p1["pron"] - p0["pron"]) * s) * DEG
    z = np.zeros(n)
    R_el = Rotation.from_rotvec(np.stack([z, z, elbow], -1)) * Rotation.from_rotvec(
        np.stack([z, pron, z], -1))
    wb = rng.uniform(-12.0, 12.0) * variability
    wflex = (p0["wflex"] + (p1["wflex"] - p0["wflex"]) * s + wb * bump) * DEG
    wdev = (p0["wdev"] + (p1["wdev"] - p0["wdev"]) * s
            + rng.uniform(-8, 8) * variability * bump) * DEG
    if planned is not None:
        # the criterion's model has its wrist welded: the hand held at the start's wrist
        # posture, so the hand marker moves as the model's hand does (its speed cuts the
        # movement, section 5.6.2)
        wflex = np.full(n, p0["wflex"] * DEG)
        wdev = np.full(n, p0["wdev"] * DEG)
    R_wr = Rotation.from_rotvec(np.stack([z, z, wflex], -1)) * Rotation.from_rotvec(
        np.stack([wdev, z, z], -1))
    th_R, th_shift = _sway(rng, t)
    return TrialMotion(t=t, R={"sternoclavicular": R_sc, "shoulder": R_sh, "elbow": R_el,
                               "wrist": R_wr},
                       thorax_R=th_R, thorax_shift=th_shift, onset=rest0, offset=rest0 + T,
                       planar=planar, params={"start": p0, "end": p1, "time": T,
                                              "profile": "criterion" if planned is not None
                                              else "minimum_jerk"},
                       elbow_flexion=elbow, pronation=pron, wrist_flexion=wflex)


def static_motion(rng, rate, duration=2.5, posture=None):
    """The calibration posture (section 5.2.5): arm relaxed alongside, a little sway only."""
    p = _perturb(posture or REST, rng, 1.0)
    n = int(round(duration * rate))
    t = np.arange(n) / rate
    z = np.zeros(n)
    one = lambda x: np.full(n, x)  # noqa: E731
    R_sh = shoulder_rotation(one(p["phi"]), one(p["alpha"]), one(p["psi"]), one(p["yaw"]))
    e, r = clavicle_angles(p)
    R_sc = clavicle_rotation(one(e), one(r))
    elbow = one(p["elbow"] * DEG)
    R_el = Rotation.from_rotvec(np.stack([z, z, elbow], -1))
    R_wr = Rotation.from_rotvec(np.stack([z, z, z], -1))
    th_R, th_shift = _sway(rng, t)
    return TrialMotion(t=t, R={"sternoclavicular": R_sc, "shoulder": R_sh, "elbow": R_el,
                               "wrist": R_wr},
                       thorax_R=th_R, thorax_shift=th_shift, onset=float("nan"),
                       offset=float("nan"), planar=False, params={"posture": p},
                       elbow_flexion=elbow, pronation=z, wrist_flexion=z)
