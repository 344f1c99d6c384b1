"""A prediction in the trials' joint angles: the thesis's planar q1, q2 (section 5.8.1) of a
model whose coordinates are others (OpenSim's arm26: r_shoulder_elev, r_elbow_flex about
tilted axes).

The trials' q1 and q2 are measured, not defined by a model: arm_mocap projects the shoulder,
elbow and wrist joint centres on the plane of motion and takes the humerus's angle from
the anterior axis and the forearm's relative to it
(:func:`arm_mocap.reconstruction.planar.planar_angles`). The prediction is measured the same
way here: the positions of the model's graph nodes at the shoulder and elbow joint centres
and at the hand (the model file's ``planar_points``) from its forward kinematics, projected
on the sagittal plane of the laboratory frame (x anterior, y up, z right: OpenSim's and
bio_arm's). No offsets or axis tilts are assumed; what a tilted axis does to the projected
angle is in the result.
"""
from __future__ import annotations

import numpy as np

from arm_mocap.reconstruction.planar import RIGHT, Plane, plane_axes, planar_angles
from arm_records.motion import PredictedMotion

from .errors import CompareError

PLANAR_NAMES = ["q1", "q2"]


def sagittal_plane():
    """The laboratory's sagittal plane (normal to the right), as arm_mocap's fallback."""
    n, x, y = plane_axes(RIGHT)
    return Plane(n, x, y, residual=float("nan"), fallback=True)


def planar_points(model):
    """(shoulder, elbow, hand) node numbers of an :class:`arm_model.model.ArmModel`, from its
    model file's ``planar_points`` (hand: the end effector unless named)."""
    pts = dict(model.spec.planar_points or {})
    if not pts:
        raise CompareError(f"model {model.name} has coordinates {list(model.coordinates)}, "
                           "not the trials' q1, q2, and its model file names no "
                           "planar_points (shoulder, elbow, hand nodes) to measure them")
    hand = pts.get("hand", model.spec.end_effector)
    if hand is None:
        raise CompareError(f"model {model.name}: planar_points names no hand and the model "
                           "no end_effector")
    nodes = (int(pts["shoulder"]), int(pts["elbow"]), int(hand))
    missing = [n for n in nodes if n not in model.nodes]
    if missing:
        raise CompareError(f"model {model.name}: planar_points {missing} are not nodes of "
                           "its graph")
    return nodes


def model_planar_angles(model, q, plane=None):
    """(N, 2) planar [q1, q2] (rad) of the model's postures ``q`` (N, n), and the segment
    lengths (humerus, forearm to the hand) in m at the first posture."""
    idx = [model.nodes.index(n) for n in planar_points(model)]
    P = model.node_positions(np.atleast_2d(np.asarray(q, dtype=float)))
    shoulder, elbow, hand = (P[:, i, :] for i in idx)
    angles = planar_angles(shoulder, elbow, hand, plane or sagittal_plane())
    lengths = (float(np.linalg.norm(elbow[0] - shoulder[0])),
               float(np.linalg.norm(hand[0] - elbow[0])))
    return angles, lengths


def as_planar(predicted, model):
    """``predicted`` (:class:`PredictedMotion` in ``model``'s coordinates) as a motion in the
    planar q1, q2 (velocities by differentiating in time), its segment lengths, and a note
    saying what was done."""
    names = list(predicted.joint_names)
    if names != list(model.coordinates):
        raise CompareError(f"the prediction's joints {names} are not model {model.name}'s "
                           f"coordinates {list(model.coordinates)}", source=predicted.source)
    q, lengths = model_planar_angles(model, predicted.q)
    qd = np.gradient(q, predicted.t, axis=0)
    note = (f"the prediction's {', '.join(names)} ({model.name}) measured as the trials' "
            "planar q1, q2: shoulder, elbow and hand positions from the model's kinematics "
            "projected on the sagittal plane (arm_compare.planar)")
    out = PredictedMotion(source=predicted.source, t=predicted.t, q=q, qd=qd,
                          joint_names=list(PLANAR_NAMES), controls=predicted.controls,
                          control_names=list(predicted.control_names),
                          feedback=predicted.feedback, summary=predicted.summary,
                          problem=predicted.problem, task=predicted.task,
                          warnings=list(predicted.warnings))
    return out, lengths, note
