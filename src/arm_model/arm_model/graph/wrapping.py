"""Wrapping surfaces of muscle paths (issue 9): a straight segment of a spring-damper-actuator
(LSD) path that would cut through a cylinder or an ellipsoid fixed on a body runs around it
instead, so that moment arms stay right where a straight origin-to-insertion line goes
through bone (the thesis's section 6.4.1 on its muscles' wrong moment arms).

A surface is a small checked record on its LSD edge: the node whose frame carries it, its
placement in that frame (``translation``, ``rotation`` as OpenSim's body-fixed X-Y-Z angles),
its size, an optional ``quadrant`` (the half of the surface the path must stay on: x, -x,
y, -y, z, -z; ``all`` for none) and the ``segments`` of the path it applies to (1-based
path-point pairs; all by default).

The path over a surface, in the surface's frame, as sympy expressions of the segment's end
points P and S (so the equations stay symbolic and their derivatives exact):

``cylinder`` (axis z, ``radius`` R): the geodesic. In the projection on the xy plane the path
    leaves P along a tangent to the circle, follows the circle, leaves it along the tangent to
    S; on the unrolled surface the whole path is one straight line, so with L_xy the planar
    length (two tangents and the arc R dtheta) the length is sqrt(L_xy^2 + (S_z - P_z)^2).
    With a ``length`` (OpenSim's), the path does not wrap when both tangent points lie
    beyond the cylinder's ends, as in OpenSim (the length jumps there); 0 = infinite.

``ellipsoid`` (semi-axes a, b, c): no closed form exists for its geodesics. The path is the
    shortest one in the plane through P, S and the centre: scaled by 1/a, 1/b, 1/c the
    ellipsoid is the unit sphere and the plane's great circle carries the wrap in closed form
    (tangents stay tangents under the scaling, so the mapped tangent points are the real
    ones); the two tangents' lengths are measured in real space and the arc of the ellipse
    between the tangent points by 8-point Gauss-Legendre quadrature of its speed. Exact for a
    sphere. OpenSim's WrapEllipsoid uses another plane (through P, S and a point near the
    surface found by its "hybrid" heuristics); the difference is measured in
    bench/wrap_crosscheck.py.

When the path wraps (piecewise, as OpenSim's): only if the straight segment P-S passes
through the surface, i.e. the short wrap angle dtheta = phi - alpha_P - alpha_S is positive
(phi the angle between P and S seen from the axis or centre, alpha the half-angles of the
tangent cones). At dtheta = 0 the wrapped and the straight lengths are equal and so are
their first derivatives (the tangents become the straight line), so the length is C1 across
the switch: its gradient (moment arms) is continuous, its second derivative jumps. The
expressions are Piecewise and differentiated branch by branch: exact on either side. A
point inside the surface gets the straight segment (OpenSim's "inside radius").

With a ``quadrant`` the path must stay on the active half: the short way round if the
middle of that arc lies on the active half, else the long way round (in the same plane
for an ellipsoid). OpenSim differs in two cases: its constrained cylinder also wraps when
the straight line misses the surface on its inactive side, and its constrained ellipsoid
goes round the active half in a plane through a flipped contact point, not the long way in
the centre's plane (bench/wrap_crosscheck.py measures both).

One surface per segment: a segment that two surfaces would both wrap takes the first in the
edge's order (OpenSim inserts the tangent points of one before it tests the next).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from arm_records.values import ValueProblem, choice, count, number, positive

from ..errors import GraphError

SURFACES = ("cylinder", "ellipsoid")
QUADRANTS = ("all", "x", "-x", "y", "-y", "z", "-z")
GAUSS_POINTS = 8


def body_fixed_xyz(angles):
    """Rotation matrix (surface frame -> body frame) of OpenSim's ``xyz_body_rotation``:
    body-fixed X, then Y, then Z: R = Rx(a) Ry(b) Rz(c)."""
    a, b, c = (float(v) for v in angles)
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rx @ ry @ rz


@dataclass
class WrapSurface:
    """One wrapping surface of an LSD path (checked when built)."""

    name: str
    surface: str                    # cylinder | ellipsoid
    node: int                       # the node whose frame carries the surface
    size: tuple                     # (R,) for a cylinder, (a, b, c) for an ellipsoid
    translation: tuple = (0.0, 0.0, 0.0)
    rotation: tuple = (0.0, 0.0, 0.0)   # body-fixed X-Y-Z angles (rad)
    quadrant: str = "all"
    segments: tuple = ()            # 1-based segment numbers it applies to; () = all
    length: float = 0.0             # a cylinder's length (0: infinite)

    def __post_init__(self):
        where = f"wrap surface {self.name!r}"
        try:
            self._check()
        except ValueProblem as exc:
            raise GraphError(f"{where}: {exc}") from None
        if self.surface == "cylinder" and self.quadrant in ("z", "-z"):
            raise GraphError(f"{where}: a cylinder's quadrant cannot be along its axis (z)")
        if self.length and self.surface != "cylinder":
            raise GraphError(f"{where}: only a cylinder has a length")

    def _check(self):
        """Every field by arm_records.values (ValueProblem naming it)."""
        choice(self.surface, "surface", SURFACES)
        n = 1 if self.surface == "cylinder" else 3
        size = tuple(self.size) if isinstance(self.size, (list, tuple)) else (self.size,)
        what = "radius" if n == 1 else "radii (three semi-axes)"
        if len(size) != n:
            raise ValueProblem(f"a {self.surface} needs {what}, positive and finite, got "
                               f"{self.size!r:.60}")
        self.size = tuple(positive(v, what) for v in size)
        for key in ("translation", "rotation"):
            v = getattr(self, key)
            if not isinstance(v, (list, tuple)) or len(v) != 3:
                raise ValueProblem(f"{key} must be 3 finite numbers, got {v!r:.60}")
            setattr(self, key, tuple(number(x, key) for x in v))
        choice(self.quadrant, "quadrant", QUADRANTS)
        if not isinstance(self.segments, (list, tuple)):
            raise ValueProblem(f"segments must be a list of segment numbers (1 = first path "
                               f"point to second), got {self.segments!r:.60}")
        self.segments = tuple(count(k, "segments", lo=1, limit="nodes")
                              for k in self.segments)
        self.length = number(self.length, "length (0: infinite)", lo=0.0)
        self.node = count(self.node, "node", lo=0, limit="nodes")

    # ------------------------------------------------------------------ geometry
    def placement(self):
        """(rotation surface -> node frame as a sympy Matrix, translation as a 3x1)."""
        return (sp.Matrix(body_fixed_xyz(self.rotation)).applyfunc(sp.Float),
                sp.Matrix([sp.Float(v) for v in self.translation]))

    def applies_to(self, segment):
        return not self.segments or segment in self.segments

    def to_dict(self):
        d = {"name": self.name, "surface": self.surface, "node": self.node}
        d["radius" if self.surface == "cylinder" else "radii"] = (
            self.size[0] if self.surface == "cylinder" else list(self.size))
        if any(self.translation):
            d["translation"] = list(self.translation)
        if any(self.rotation):
            d["rotation"] = list(self.rotation)
        if self.quadrant != "all":
            d["quadrant"] = self.quadrant
        if self.segments:
            d["segments"] = list(self.segments)
        if self.length:
            d["length"] = self.length
        return d

    def wrapped(self, p, s):
        """The path from ``p`` to ``s`` (3x1 sympy vectors in the surface frame) over the
        surface: a list of (length, condition) pairs, the first whose condition holds
        applies; where none does, the segment is straight."""
        return _wrapped_length(self, p, s)


def _norm(v):
    return sp.sqrt(sum(c ** 2 for c in v))


def _active(quadrant):
    """(axis index, sign) of a quadrant, or None for 'all'."""
    if quadrant == "all":
        return None
    return "xyz".index(quadrant[-1]), (-1 if quadrant.startswith("-") else 1)


def _arc_integral(speed, t0, t1):
    """Gauss-Legendre quadrature of speed(theta) over [t0, t1] (symbolic)."""
    x, w = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    half, mid = (t1 - t0) / 2, (t1 + t0) / 2
    return half * sum(sp.Float(wk) * speed(mid + half * sp.Float(xk)) for xk, wk in zip(x, w))


def _floor(x, low):
    """x where x > low, else low: keeps sqrt and acos of the branch that is not taken finite
    (numpy evaluates every branch of a Piecewise, and 0 * nan would leak into the
    derivatives); a piecewise-linear guard differentiates to 0 or 1, never to a delta."""
    return sp.Piecewise((x, x > low), (low, True))


def _acos_guarded(num, den2):
    """acos(num / sqrt(den2)), the argument capped at 1 - 1e-12 by flooring den2 (a point
    inside the surface, where the wrap is not taken): finite, and its derivative too, so no
    NaN of a branch not taken reaches the one taken. The floor's condition is on den2
    itself, a polynomial: a condition holding a Piecewise would be folded by sympy into
    Piecewise-valued conditions that numpy's select cannot take."""
    top = sp.Float(1.0 - 1e-12)
    return sp.acos(num / sp.sqrt(_floor(den2, (num / top) ** 2)))


TINY = sp.Float(1e-24)       # m^2: a floor for squared distances


def _wrapped_length(surf, p, s):
    """The (length, condition) pairs of the wrapped path (see the module docstring). The
    conditions are written with the unguarded quantities (NaN inside the surface compares
    false), the lengths with the guarded ones: a condition that holds a Piecewise would be
    folded by sympy into nested selects that numpy cannot take as conditions."""
    active = _active(surf.quadrant)
    if surf.surface == "cylinder":
        R = sp.Float(surf.size[0])
        p2, s2 = sp.Matrix(p[:2]), sp.Matrix(s[:2])
        np2, ns2 = (p2.T * p2)[0], (s2.T * s2)[0]
        dot = (p2.T * s2)[0]
        cross = p2[0] * s2[1] - p2[1] * s2[0]
        # conditions
        phi_c = sp.atan2(sp.sqrt(cross ** 2), dot)
        ap_c, as_c = sp.acos(R / sp.sqrt(np2)), sp.acos(R / sp.sqrt(ns2))
        wraps = (phi_c - ap_c - as_c > 0) & (np2 > R ** 2) & (ns2 > R ** 2)
        # values: which way S lies from P is a piecewise constant (sign() would
        # differentiate to a Dirac delta; |cross| = cross * turn is smooth where it wraps)
        turn = sp.Piecewise((1, cross >= 0), (-1, True))
        np_, ns_ = sp.sqrt(_floor(np2, TINY)), sp.sqrt(_floor(ns2, TINY))
        phi = sp.atan2(cross * turn, dot)                       # [0, pi]
        ap, as_ = _acos_guarded(R, np2), _acos_guarded(R, ns2)
        tangents = sp.sqrt(_floor(np2 - R ** 2, TINY)) + sp.sqrt(_floor(ns2 - R ** 2, TINY))
        dz = s[2] - p[2]
        short = sp.sqrt((tangents + R * (phi - ap - as_)) ** 2 + dz ** 2)
        if surf.length:
            # OpenSim's end test: no wrap if both tangent points lie beyond the cylinder's
            # ends (the geodesic climbs evenly: a tangent point's height is the end point's
            # plus its share of the planar length)
            tp, ts = sp.sqrt(np2 - R ** 2), sp.sqrt(ns2 - R ** 2)
            lp = tp + ts + R * (phi_c - ap_c - as_c)
            z1, z2 = p[2] + tp / lp * dz, s[2] - ts / lp * dz
            h = sp.Float(surf.length / 2)
            wraps = wraps & ((z1 ** 2 < h ** 2) | (z2 ** 2 < h ** 2))
        if active is None:
            return [(short, wraps)]
        long_ = sp.sqrt((tangents + R * (2 * sp.pi - phi - ap - as_)) ** 2 + dz ** 2)
        # the middle of the short arc: P's direction turned toward S by the middle angle
        e1 = p2 / sp.sqrt(np2)
        toward = sp.Matrix([-e1[1], e1[0]]) * (cross / sp.sqrt(cross ** 2))
        mid = (ap_c + phi_c - as_c) / 2
        m = sp.cos(mid) * e1 + sp.sin(mid) * toward
        k, sign = active
        on_active = sign * m[k] > 0
        return [(short, wraps & on_active), (long_, wraps)]
    return _ellipsoid(surf, p, s, active)


def _ellipsoid(surf, p, s, active):
    """The ellipsoid: scaled by 1/a, 1/b, 1/c it is the unit sphere, and the plane through P,
    S and the centre cuts it in a great circle. The path is the shortest one in that plane:
    the short way round, or with a quadrant whose active half the short arc misses, the
    long way round. Tangents stay tangents under the scaling, so the mapped tangent points
    are the real ones; the arc's real length is the quadrature of its speed under the
    metric of the plane's images. (``planar`` takes any section circle, centre o and radius
    r; OpenSim's constrained wrap uses a plane through its flipped contact point instead,
    whose tape was measured too slow to build: more than 8 minutes.)"""
    D = sp.diag(*[sp.Float(v) for v in surf.size])
    Dinv = sp.diag(*[1 / sp.Float(v) for v in surf.size])
    ps, ss = Dinv * p, Dinv * s                                 # unit-sphere space
    np2, ns2, pds = (ps.T * ps)[0], (ss.T * ss)[0], (ps.T * ss)[0]
    # whether it wraps (unguarded quantities: NaN compares false)
    cr_c = sp.sqrt(np2 * ns2 - pds ** 2)
    phi_c = sp.atan2(cr_c, pds)
    ap_c, as_c = sp.acos(1 / sp.sqrt(np2)), sp.acos(1 / sp.sqrt(ns2))
    wraps = (phi_c - ap_c - as_c > 0) & (np2 > 1) & (ns2 > 1)

    def planar(o, r2):
        """The path in the plane through P', S' whose section circle has centre o (a point
        of the plane) and squared radius r2, the short way (the angle from P'' to S'' seen
        from o, in [0, pi]) and the long way."""
        P, S = ps - o, ss - o
        P2, S2, PS = (P.T * P)[0], (S.T * S)[0], (P.T * S)[0]
        nP, nS = sp.sqrt(_floor(P2, TINY)), sp.sqrt(_floor(S2, TINY))
        cr = sp.sqrt(_floor(P2 * S2 - PS ** 2, TINY))
        phi = sp.atan2(cr, PS)
        r = sp.sqrt(_floor(r2, TINY))
        ap, as_ = _acos_guarded(r, P2), _acos_guarded(r, S2)
        e1 = P / nP
        e2 = (S - (PS / nP ** 2) * P) * (nP / cr)
        De1, De2 = D * e1, D * e2
        A, B, C = (De1.T * De1)[0], (De2.T * De2)[0], (De1.T * De2)[0]

        def metric(x, y):
            return sp.sqrt(A * x ** 2 + 2 * C * x * y + B * y ** 2)

        def path(t1, t2, sense):
            arc = r * _arc_integral(lambda t: metric(-sp.sin(t), sp.cos(t)), t1, t2)
            return (metric(r * sp.cos(t1) - nP, r * sp.sin(t1)) + sense * arc
                    + metric(nS * sp.cos(phi) - r * sp.cos(t2),
                             nS * sp.sin(phi) - r * sp.sin(t2)))

        return path(ap, phi - as_, 1), path(-ap, phi + as_ - 2 * sp.pi, -1)

    short, long_ = planar(sp.zeros(3, 1), sp.Integer(1))
    if active is None:
        return [(short, wraps)]
    k, sign = active
    # the middle of the short great-circle arc (conditions: unguarded)
    e1_c = ps / sp.sqrt(np2)
    e2_c = (ss - (pds / np2) * ps) * (sp.sqrt(np2) / cr_c)
    mid = (ap_c + phi_c - as_c) / 2
    m = sp.cos(mid) * e1_c + sp.sin(mid) * e2_c                 # on the unit sphere
    on_active = sign * m[k] > 0
    return [(short, wraps & on_active), (long_, wraps)]


def surface_from_dict(raw, where="wrap"):
    """A WrapSurface from its YAML mapping (see the module docstring), errors naming
    ``where``."""
    if not isinstance(raw, dict):
        raise GraphError(f"{where}: a wrap surface is a mapping, got {raw!r}")
    known = {"name", "surface", "node", "radius", "radii", "translation", "rotation",
             "quadrant", "segments", "length", "__line__"}
    for k in raw:
        if k not in known:
            raise GraphError(f"{where}: unknown key {k!r} (a wrap surface has "
                             f"{', '.join(sorted(known - {'__line__'}))})")
    surface = raw.get("surface")
    if surface not in SURFACES:
        raise GraphError(f"{where}: surface must be one of {', '.join(SURFACES)}, got "
                         f"{surface!r}")
    size = raw.get("radius") if surface == "cylinder" else raw.get("radii")
    if size is None:
        raise GraphError(f"{where}: a {surface} needs "
                         f"{'radius' if surface == 'cylinder' else 'radii'}")
    try:
        return WrapSurface(name=str(raw.get("name", "wrap")), surface=surface,
                           node=raw.get("node"), size=size,
                           translation=raw.get("translation", (0.0, 0.0, 0.0)),
                           rotation=raw.get("rotation", (0.0, 0.0, 0.0)),
                           quadrant=str(raw.get("quadrant", "all")),
                           segments=raw.get("segments", ()),
                           length=raw.get("length", 0.0))
    except GraphError as exc:
        raise GraphError(f"{where}: {exc.reason}") from None
