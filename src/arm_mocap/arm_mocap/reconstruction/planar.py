"""The best plane of motion (section 5.8.1) and planar shoulder and elbow angles.

Section 5.8.1 seeks one rotation P of the laboratory frame that turns the humerus's and the
forearm's rotations into planar rotations about the new z' axis: the third row and column of
P A P^T must be (0, 0, 1) for every body rotation A at every instant. With A_t the rotation
of a body from a reference instant to t (A_t = G(t) G(t_ref)^T, G local -> global), that
is A_t n = n and A_t^T n = n for the plane normal n = P^T e_z; in least squares, n
minimises sum_t |(A_t - I) n|^2 + |(A_t^T - I) n|^2 = n^T [sum_t (2I - A_t - A_t^T)] n over
unit vectors: the eigenvector of the smallest eigenvalue (solved exactly here; the thesis
used lsqnonlin on three Euler angles of P). The in-plane axes follow the conventions of the
2-DOF model (``bio_arm``): x anterior and y superior in the plane, i.e. y = the laboratory's
up direction projected on the plane and x = y x n with n pointing to the subject's right.

Planar angles, comparable with the model's coordinates:
q1 = angle of the humerus's long axis (shoulder joint centre -> elbow joint centre) measured
counter-clockwise from +x (arm hanging straight down: -pi/2); q2 = angle of the forearm's
axis (elbow -> wrist joint centre) minus q1 (0: straight arm; positive: flexion).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UP = np.array([0.0, 1.0, 0.0])        # laboratory Y superior (Figure 5.6)
ANTERIOR = np.array([1.0, 0.0, 0.0])  # laboratory X forward
RIGHT = np.array([0.0, 0.0, 1.0])     # Z = X x Y
MIN_ROTATION = np.deg2rad(10.0)       # less motion than this: the sagittal plane is used


@dataclass
class Plane:
    normal: np.ndarray       # n (3,), unit, towards the subject's right (or up)
    x: np.ndarray            # in-plane anterior axis
    y: np.ndarray            # in-plane superior axis
    residual: float          # RMS out-of-plane rotation (rad) of the bodies about n
    fallback: bool = False   # True: too little motion, sagittal plane used

    @property
    def P(self):
        """The rotation P of section 5.8.1: rows x, y, n (laboratory -> plane coordinates)."""
        return np.stack([self.x, self.y, self.normal])

    def to_dict(self):
        return {"normal": self.normal.tolist(), "x": self.x.tolist(), "y": self.y.tolist(),
                "residual_rad": float(self.residual), "fallback_sagittal": bool(self.fallback)}


def plane_axes(normal, up=UP, anterior=ANTERIOR):
    """(n, x, y) in-plane axes for a plane normal, following the model's convention.

    n is flipped towards +Z (right); y = up projected on the plane; x = y x n (anterior).
    For a (near) horizontal plane, where up has no projection, n points up, x is the
    anterior direction projected and y = n x x.
    """
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    yp = up - np.dot(up, n) * n
    if np.linalg.norm(yp) < 0.3:                       # horizontal plane
        if np.dot(n, up) < 0:
            n = -n
        x = anterior - np.dot(anterior, n) * n
        x /= np.linalg.norm(x)
        return n, x, np.cross(n, x)
    if np.dot(n, RIGHT) < 0:
        n = -n
    y = yp / np.linalg.norm(yp)
    x = np.cross(y, n)
    return n, x, y


def best_plane(rotations, up=UP, anterior=ANTERIOR):
    """Section 5.8.1 over bodies' local -> global rotations G (list of (F, 3, 3), NaN allowed)."""
    M = np.zeros((3, 3))
    biggest = 0.0
    count = 0
    As = []
    for G in rotations:
        ok = np.isfinite(G).all(axis=(1, 2))
        if ok.sum() < 2:
            continue
        Gk = G[ok]
        ref = Gk[0]
        A = np.einsum("fij,kj->fik", Gk, ref)                # G(t) G(ref)^T
        As.append(A)
        M += (2 * np.eye(3) * len(A) - A.sum(0) - np.swapaxes(A, 1, 2).sum(0))
        cos = np.clip((np.trace(A, axis1=1, axis2=2) - 1) / 2, -1, 1)
        biggest = max(biggest, float(np.arccos(cos).max()))
        count += len(A)
    if count == 0 or biggest < MIN_ROTATION:
        n, x, y = plane_axes(RIGHT, up, anterior)
        return Plane(n, x, y, residual=float("nan"), fallback=True)
    w, V = np.linalg.eigh(M)
    n, x, y = plane_axes(V[:, 0], up, anterior)
    res = [np.linalg.norm(np.einsum("fij,j->fi", A, n) - n, axis=1) for A in As]
    return Plane(n, x, y, residual=float(np.sqrt(np.mean(np.concatenate(res) ** 2))))


def _angle(d, plane):
    return np.arctan2(d @ plane.y, d @ plane.x)


def _unwrap(a):
    out = a.copy()
    ok = np.isfinite(a)
    if ok.sum() > 1:
        out[ok] = np.unwrap(a[ok])
    return out


def planar_angles(shoulder, elbow, wrist, plane):
    """(F, 2) [q1, q2] (rad) from joint-centre trajectories (F, 3) projected on ``plane``.

    q1 is unwrapped over time; q2 is wrapped to (-pi, pi].
    """
    q1 = _unwrap(_angle(np.asarray(elbow) - np.asarray(shoulder), plane))
    fa = _angle(np.asarray(wrist) - np.asarray(elbow), plane)
    q2 = np.angle(np.exp(1j * (fa - q1)))
    return np.stack([q1, q2], axis=1)
