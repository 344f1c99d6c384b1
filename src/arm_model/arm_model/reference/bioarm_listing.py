"""Faithful numpy transcription of the thesis listing A.2.2 ("bioArm input for Dynopt").

Source: Ajay Seth (1999), "A Predictive Control Method for Human Upper-Limb Motion",
Appendix A.2.2 (the Dynopt input file of the 2-DOF, 5-muscle planar arm), checked
against Appendix A.2.1 (the DynaFlex graph ``BioArm.graph``), eq. 2.1 (Hill muscle law)
and eq. 4.26 (joint-reaction cost).

What this module is
-------------------
*  With ``errata=()`` every function reproduces the listing **as printed** (OCR noise
   removed: ``pow`` for ``рон/por/ров``, ``l1``/``l2`` for ``11``/``12``, ``rc1o1`` for
   ``rc101``, ``vmax`` for ``max``, ``X1_0`` for ``x1_0``, spaces inside identifiers
   dropped).  Lines that are absent from the OCR are reconstructed, see
   :data:`RECONSTRUCTED_LINES`.
*  Each flag of :data:`ERRATA` switches one printed line (or one family of lines with
   the same defect, as documented) to what the graph A.2.1 / eq. 2.1 imply, so that an
   independent derivation can be compared line by line.  ``errata=ALL_ERRATA`` gives
   the corrected model.

Conventions (as in the listing)
-------------------------------
``x = [x1, x2, x3, x4]``: ``x1`` shoulder angle (absolute angle of the humerus axis
from the global +x axis, counter-clockwise), ``x2`` elbow angle (forearm relative to
humerus), ``x3 = dx1/dt``, ``x4 = dx2/dt`` in *physical* time.  ``u = [u1..u5]``
activations.  ``p`` is the final-time parameter: Dynopt integrates over normalised
time ``tau = t/p`` so that the printed ``dx_i = p * (d x_i / dt)``.
Gravity acts along global y with ``g = -9.81``.
Muscle ``i`` connection vector ``R_i`` points from origin to insertion; ``v_i`` is its
lengthening velocity (+ve = lengthening).

All functions are vectorised: ``x`` has shape (B, 4) (or (4,), treated as B = 1),
``u`` has shape (B, 5); ``p`` may be a scalar or shape (B,).

Graph geometry used for the errata (A.2.1)
------------------------------------------
Node 1 datum (scapula, ground); shoulder RV joint edge 14 [1,2] puts node 2 at the
ground origin.  Humerus: COM node 3, edge 2 [3,2] coords r2 -> shoulder at ``r2`` from
the COM in the humerus frame, i.e. the COM is at ``-r2 = (0.155, 0)`` from the
shoulder; edge 3 [3,4] r3 -> elbow at ``r3 - r2 = (l1, 0)``, ``l1 = 0.33``.  Forearm:
COM node 6; edge 4 [6,5] r4 -> elbow joint point at ``r4``, so the forearm COM is at
``-r4 = (+0.11, 0)`` from the elbow along the forearm; edge 5 [6,7] r5 -> wrist at
``r5 - r4 = (l2, 0)``, ``l2 = 0.28``; the hand mass m3 (node 8) is welded to the
wrist (edge 16).  Masses: BE_R edges 17/18/19 (m1, J1 / m2, J2 / m3, J3).  Gravity:
PD edges 25/26/27 apply (0, W_i = m_i g) at nodes 3/6/8.  Muscles (LSD edges, origin
-> insertion):  1 = edge 20 [16,12] ground r1 -> humerus r6;  2 = edge 21 [17,10]
ground r8 -> forearm r9 (bi-articular);  3 = edge 22 [11,18] humerus r11 -> forearm
r10;  4 = edge 23 [14,9] humerus r12 -> forearm r13 (triceps);  5 = edge 24 [15,13]
ground r28 -> humerus r7.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PARAMETERS",
    "parameters",
    "RECONSTRUCTED_LINES",
    "ERRATA",
    "ALL_ERRATA",
    "NOTES",
    "muscle_geometry",
    "sub_expressions",
    "muscle_forces",
    "mass_matrix",
    "generalized_forces",
    "state_derivative",
    "joint_reactions",
    "reaction_cost_L",
]


# ---------------------------------------------------------------------------
# Parameters, exactly as printed
# ---------------------------------------------------------------------------
def parameters(eff_load=0.0):
    """Every numeric constant of the listing, computed by the printed formulas.

    ``eff_load`` is the end-effector load (printed ``eff_load = 0.0  # or 5.0``);
    it enters ``m3 = 0.4 + eff_load`` (and therefore m23 and J3).
    """
    P = {}
    P["eff_load"] = float(eff_load)
    P["pi"] = 3.14159265358975  # as printed (true pi ends ...58979)
    pi = P["pi"]
    P["g"] = -9.81
    P["X1_0"] = -pi / 1.8
    P["X2_0"] = pi / 10
    P["X1_f"] = -pi / 2.1
    P["X2_f"] = 0.9 * pi
    # Muscle parameters: rest lengths, maximum velocity and shaping parameters
    P["lo1"] = 0.15
    P["lo2"] = 0.2845
    P["lo3"] = 0.3257
    P["lo4"] = 0.31
    P["lo5"] = 0.065
    P["vmax"] = 20.0
    P["alpha"] = 0.5
    P["beta"] = 0.5
    # Rigid arm elements
    P["r1x"] = 0.005
    P["r1y"] = 0.03
    P["r2x"] = -0.155
    P["r2y"] = 0.0
    P["r3x"] = 0.175
    P["r3y"] = 0.0
    P["r4x"] = -0.11
    P["r4y"] = 0.0
    P["r5x"] = 0.17
    P["r5y"] = 0.0
    P["r6x"] = -0.02
    P["r6y"] = 0.015
    P["r7x"] = P["r2x"] + 0.01
    P["r7y"] = -0.0567
    P["r8x"] = 0.005
    P["r8y"] = 0.02
    P["r9x"] = -0.085
    P["r9y"] = 0.007
    P["r10x"] = P["r5x"]
    P["r10y"] = 0.01
    P["r11x"] = 0.12
    P["r11y"] = 0.015
    P["r12x"] = -0.135
    P["r12y"] = -0.015
    P["r13x"] = -0.135
    P["r13y"] = -0.019
    P["r28x"] = -0.065
    P["r28y"] = 0.0
    P["rc1o1"] = 0.15
    P["rc2o2"] = 0.11
    P["l1"] = 0.33
    P["l2"] = 0.28
    # Masses and inertias
    P["m1"] = 2.7
    P["m2"] = 1.8
    P["m3"] = 0.4 + float(eff_load)
    P["m23"] = P["m2"] + P["m3"]
    P["J1"] = (1.0 / 12.0) * P["m1"] * (
        3.0 * (2.0 * P["r11y"]) ** 2 + (P["r3x"] - P["r2x"]) ** 2
    )
    P["J2"] = (1.0 / 12.0) * P["m2"] * (
        3.0 * (1.5 * P["r10y"]) ** 2 + (P["r5x"] - P["r4x"]) ** 2
    )
    P["J3"] = (1.0 / 2.0) * P["m3"] * 0.004 ** 2
    # Maximum isometric forces
    P["FM1"] = 1800.0
    P["FM2"] = 1500.0
    P["FM3"] = 600.0
    P["FM4"] = 2600.0
    P["FM5"] = 4400.0
    return P


PARAMETERS = parameters(0.0)


# ---------------------------------------------------------------------------
# Reconstructed lines
# ---------------------------------------------------------------------------
RECONSTRUCTED_LINES = {
    "R3x": (
        "Absent from the OCR (page break between R2y and R3y).  Reconstructed from "
        "its sibling R3y and from R4x (same humerus->forearm structure, edge 22 "
        "[11,18]: origin r11 on the humerus, insertion r10 on the forearm): "
        "R3x = c1*(-r2x+r3x)-s1*(-r2y+r3y)+c12*(-r4x+r10x)-s12*(-r4y+r10y)"
        "-(c1*(-r2x+r11x)-s1*(-r2y+r11y)).  Its time derivative is exactly the printed "
        "v3x, which confirms it."
    ),
    "G5": (
        "The line 'G5 = sqrt(...' and its first continuation are absent (page break "
        "after G4); only the tail '(r13x*r13x+r13y*r13y)+(-2*r4x+2*r3x*c2)*r13x"
        "-2*r3x*r13y*s2+(r12x*r12x+r12y*r12y)+r4x*r4x+r3x*r3x-2*r3x*r4x*c2)' is "
        "printed.  G5 is used in F2 as the length R4 of muscle 4 (edge 23 [14,9], "
        "r12 on the humerus -> r13 on the forearm), exactly as G4 = R3 for muscle 3 "
        "(r11 -> r10).  Expanding |R4|^2 = |(r3x-r12x, -r12y) + Rot(x2)(r13x-r4x, "
        "r13y)|^2 (r2y=r3y=r4y=0 substituted, as in G1..G6) and removing the printed "
        "tail leaves the missing head: "
        "G5 = sqrt((-2*r3x+2*r4x*c2-2*r13x*c2+2*r13y*s2)*r12x"
        "+(2*r4x*s2-2*r13x*s2-2*r13y*c2)*r12y+ <printed tail>.  "
        "So G5 == R4 identically (checked numerically in the tests)."
    ),
    "G2_closing_paren": (
        "The printed G2 lacks its final ')' (OCR); the sqrt argument is otherwise "
        "complete and equals |R5|^2."
    ),
    "R2x": (
        "Not missing: R2x is printed (before the page break) and agrees with the "
        "graph (ground r8 -> forearm r9 through the elbow).  Listed here only because "
        "the brief queried it; it is transcribed as printed."
    ),
}


# ---------------------------------------------------------------------------
# Errata
# ---------------------------------------------------------------------------
ERRATA = {
    "f4_length": (
        "Printed: f4 = (FM4*u4)*(1-pow(abs(R3-lo4)/lo4,alpha))*pow(abs(vmax+v4)/vmax,"
        "beta).  f4 is the force of muscle 4 (edge 23 [14,9], triceps, rest length "
        "lo4) and is applied along d4 with moment arm G5 = R4 in F2, so eq. 2.1 "
        "requires its own length R4: (1-pow(abs(R4-lo4)/lo4,alpha)).  Copy-paste slip "
        "from the f3 line."
    ),
    "f5_length": (
        "Printed: f5 = ...(1-pow(abs(R4-lo5)/lo5,alpha))...  f5 is muscle 5 (edge 24 "
        "[15,13], ground -> humerus, lo5 = 0.065, applied along d5 with moment arm "
        "via G2 = R5), so eq. 2.1 requires R5.  With R4 (~0.3 m) the printed length "
        "factor 1-sqrt(|R4-0.065|/0.065) is ~ -1 (negative force)."
    ),
    "M11_r4x_sign": (
        "Printed: M_11 = m2*(l1*l1+r4x*r4x+2.0*r4x*l1*c2)+...  Graph: the forearm COM "
        "(node 6) is at -r4 = (-r4x, 0) = (+0.11, 0) from the elbow along the forearm "
        "(edge 4 [6,5] coords r4), so |v6|^2 = l1^2 x3^2 + r4x^2 w^2 - 2*r4x*l1*c2*x3*w "
        "(w = x3+x4) and the term is -2.0*r4x*l1*c2.  The printed F1/F2 Coriolis terms "
        "(coefficient (r2x-r3x)*(r4x*m23-m3*r5x) = l1*(m3*l2 - m2*r4x), i.e. the c2 "
        "coefficient of the corrected M_12) are the Christoffel terms of the corrected "
        "M, not of the printed one."
    ),
    "M12_r4x_sign": (
        "Printed: M_12 = m3*(l1*l2*c2+l2*l2)+m2*(r4x*l1*c2+r4x*r4x)+J2+J3.  Same "
        "geometry as M11_r4x_sign: the coupling term is m2*(-r4x*l1*c2 + r4x*r4x).  "
        "Because the printed line 'M_21 = M_12' is kept, M_21 follows automatically."
    ),
    "A_Y_a1y": (
        "Printed: A_Y = m1*(a1x-g)-(-B_Y)-f1*(-d1y)-f5*(-d5y)-f3*d3y-f4*d4y.  The y "
        "Newton equation of the humerus needs its y COM acceleration: m1*(a1y-g) "
        "(cf. the x line m1*a1x and the B_Y line m2*(a2y-g))."
    ),
    "rc1o1_value": (
        "Printed: rc1o1 = 0.15 (distance shoulder -> humerus COM used in a1x, a1y).  "
        "Graph edge 2 [3,2] coords [r2,0,0] with r2x = -0.155 puts the humerus COM at "
        "|r2x| = 0.155 from the shoulder, and the printed M_11 (m1*r2x*r2x) and F1 "
        "gravity (c1*m1*r2x) use 0.155.  Flag: rc1o1 = -r2x = 0.155.  (rc2o2 = 0.11 "
        "= |r4x| is consistent with the graph and needs no flag.)"
    ),
    "accel_physical_time": (
        "Printed: a1x = (c1*(-dx1*dx1)-s1*dx3)*rc1o1 etc. (all eight a1x..a3y lines), "
        "where dx1 = x3*p and dx3 = p*(d x3/dt) are the normalised-time (tau) "
        "derivatives.  The centripetal term then scales as p^2 and the tangential "
        "term as p, so the result is neither the physical acceleration nor d^2/dtau^2 "
        "(which would need p^2 on both) - yet it is multiplied by physical masses and "
        "added to physical muscle forces and weights.  Flag: use the physical rates "
        "x3, x4 and accelerations dx3/p, dx4/p in all eight lines (identical to the "
        "printed lines when p = 1)."
    ),
    "forearm_absolute_rates": (
        "Printed: a2x = ajx+(c12*(-dx2*dx2)-s12*dx4)*rc2o2 (and a2y, a3x, a3y).  The "
        "forearm/hand points rotate with the ABSOLUTE forearm angle x1+x2 (they are "
        "written with c12, s12), so the relative-to-elbow acceleration is "
        "rc*(-(w)^2*e12 + dw*e12_perp) with w = x3+x4, dw = d(x3+x4)/dt; the printed "
        "lines use the relative elbow rate dx2 and acceleration dx4 only.  Flag: "
        "dx2 -> dx1+dx2 and dx4 -> dx3+dx4 in a2x, a2y, a3x, a3y."
    ),
}

ALL_ERRATA = tuple(ERRATA)

NOTES = {
    "checked_correct": (
        "Verified by hand and numerically (tests): R1x..R5y (incl. reconstructed "
        "R3x) follow the graph; v1..v5 = dR_i/dt; G1=R1, G2=R5, G4=R3, G5=R4, G6=R2; "
        "every muscle term of F1, F2 equals +f_i*dR_i/dq_j (virtual work of a tension "
        "f_i >= 0 shortening R_i, moved to the left side of M qdd + F = 0), with no f3/f4 "
        "term in F1 (R3, R4 depend on x2 only) and no f1/f5 term in F2; gravity terms "
        "equal dV/dq with V = -sum m_i*g*y_i; Coriolis terms equal those of the "
        "corrected M; M_22, the m3 terms, m1*r2x*r2x and J1+J2+J3 placement are "
        "right; dx3/dx4 are the 2x2 inverse; B_X/B_Y and A_X (muscle-direction "
        "terms: -f_i d_i on the insertion body, +f_i d_i on the origin body; muscles "
        "3 and 4 originate on the humerus, 2 on the ground) follow Newton's law for "
        "forearm+hand and humerus; Ax, Ay, Bx, By are the components along/across "
        "the distal body's long axis (x axis of humerus/forearm frames points "
        "distally, so negative Ax/Bx = tension, as eq. 4.26 says)."
    ),
    "hill_velocity_sign": (
        "eq. 2.1 has ((vmax - v)/vmax)^beta with v the concentric (shortening) "
        "velocity; the listing's v_i is +ve lengthening, so vmax+v_i is the same "
        "thing.  The extra abs() only matters for shortening faster than vmax=20 m/s. "
        "No flag."
    ),
    "L_vs_eq_4_26": (
        "eq. 4.26 is linear, zeta = mu1*(|A1|-A1)/2 + mu2*A2 + nu1*(|B1|-B1)/2 + "
        "nu2*B2 (signed shear - unbounded below as a cost), while the printed L squares "
        "each term without the 1/2: 1e-5*(|Ax|-Ax)^2 + 4e-5*Ay^2 + 1.5e-5*(|Bx|-Bx)^2 "
        "+ 1e-4*By^2.  The listing is the well-posed version and is kept; no flag."
    ),
    "inertias": (
        "J1, J2 are uniform-cylinder values (1/12)m(3r^2+L^2) with L = r3x-r2x = l1, "
        "r5x-r4x = l2 and radii 2*r11y, 1.5*r10y; J3 = (1/2)*m3*0.004^2 (disc of "
        "radius 4 mm).  The graph only names J1..J3, so these are parameter choices, "
        "not errata.  They are evaluated here with real division."
    ),
    "c_translation_hazards": (
        "Dynopt turns this file into C.  If translated literally, '(1/12)' and "
        "'(1/2)' are integer divisions (= 0, i.e. J1=J2=J3=0) and 'abs()' is the "
        "integer abs of <stdlib.h> (truncating |R-lo|/... and |Ax| to integers).  "
        "Whether the original executable suffered from this cannot be decided from "
        "the thesis; this module uses the mathematical meaning (real division, "
        "fabs)."
    ),
    "outside_scope": (
        "The last inequality constraint is printed 'd = -(1-u4)*u5' (u4 where u5 is "
        "expected); not implemented here."
    ),
}


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def _check_errata(errata):
    if isinstance(errata, str):
        errata = (errata,)
    errata = frozenset(errata)
    unknown = errata - set(ERRATA)
    if unknown:
        raise ValueError(f"unknown errata flags: {sorted(unknown)}; known: {sorted(ERRATA)}")
    return errata


def _as_batch(a, n):
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != n:
        raise ValueError(f"expected shape (B, {n}), got {a.shape}")
    return a


def _trig(x):
    x1, x2 = x[:, 0], x[:, 1]
    return (np.cos(x1), np.sin(x1), np.cos(x2), np.sin(x2), np.cos(x1 + x2), np.sin(x1 + x2))


# ---------------------------------------------------------------------------
# Muscle geometry
# ---------------------------------------------------------------------------
def muscle_geometry(x, errata=(), eff_load=0.0):
    """Printed R1x..R5y, R1..R5, d1x..d5y, v1x..v5y, v1..v5.

    Returns a dict with ``R`` (B,5) lengths, ``d`` (B,5,2) unit vectors,
    ``v`` (B,5) lengthening velocities, plus ``Rxy`` (B,5,2) and ``vxy`` (B,5,2).
    No erratum touches these lines (they agree with the graph).
    """
    _check_errata(errata)
    x = _as_batch(x, 4)
    P = parameters(eff_load)
    r1x, r1y, r2x, r2y, r3x, r3y = (P[k] for k in ("r1x", "r1y", "r2x", "r2y", "r3x", "r3y"))
    r4x, r4y, r6x, r6y, r7x, r7y = (P[k] for k in ("r4x", "r4y", "r6x", "r6y", "r7x", "r7y"))
    r8x, r8y, r9x, r9y, r10x, r10y = (P[k] for k in ("r8x", "r8y", "r9x", "r9y", "r10x", "r10y"))
    r11x, r11y, r12x, r12y, r13x, r13y = (
        P[k] for k in ("r11x", "r11y", "r12x", "r12y", "r13x", "r13y")
    )
    r28x, r28y = P["r28x"], P["r28y"]
    c1, s1, c2, s2, c12, s12 = _trig(x)
    x3, x4 = x[:, 2], x[:, 3]

    # Get global vector connecting origin to insertion points
    R1x = c1 * (-r2x + r6x) - s1 * (-r2y + r6y) - r1x
    R1y = s1 * (-r2x + r6x) + c1 * (-r2y + r6y) - r1y
    R2x = c1 * (-r2x + r3x) - s1 * (-r2y + r3y) + c12 * (-r4x + r9x) - s12 * (-r4y + r9y) - r8x
    R2y = s1 * (-r2x + r3x) + c1 * (-r2y + r3y) + s12 * (-r4x + r9x) + c12 * (-r4y + r9y) - r8y
    # R3x: RECONSTRUCTED (see RECONSTRUCTED_LINES["R3x"])
    R3x = (c1 * (-r2x + r3x) - s1 * (-r2y + r3y) + c12 * (-r4x + r10x) - s12 * (-r4y + r10y)
           - (c1 * (-r2x + r11x) - s1 * (-r2y + r11y)))
    R3y = (s1 * (-r2x + r3x) + c1 * (-r2y + r3y) + s12 * (-r4x + r10x) + c12 * (-r4y + r10y)
           - (s1 * (-r2x + r11x) + c1 * (-r2y + r11y)))
    R4x = (c1 * (-r2x + r3x) - s1 * (-r2y + r3y) + c12 * (-r4x + r13x) - s12 * (-r4y + r13y)
           - (c1 * (-r2x + r12x) - s1 * (-r2y + r12y)))
    R4y = (s1 * (-r2x + r3x) + c1 * (-r2y + r3y) + s12 * (-r4x + r13x) + c12 * (-r4y + r13y)
           - (s1 * (-r2x + r12x) + c1 * (-r2y + r12y)))
    R5x = c1 * (-r2x + r7x) - s1 * (-r2y + r7y) - r28x
    R5y = s1 * (-r2x + r7x) + c1 * (-r2y + r7y) - r28y
    # Their magnitudes (lengths)
    R1 = np.sqrt(R1x * R1x + R1y * R1y)
    R2 = np.sqrt(R2x * R2x + R2y * R2y)
    R3 = np.sqrt(R3x * R3x + R3y * R3y)
    R4 = np.sqrt(R4x * R4x + R4y * R4y)
    R5 = np.sqrt(R5x * R5x + R5y * R5y)
    # Corresponding unit (direction) vectors
    d1x, d1y = R1x / R1, R1y / R1
    d2x, d2y = R2x / R2, R2y / R2
    d3x, d3y = R3x / R3, R3y / R3
    d4x, d4y = R4x / R4, R4y / R4
    d5x, d5y = R5x / R5, R5y / R5
    # Velocity of insertion points relative to origin points
    w = x3 + x4
    v1x = (-s1 * (-r2x + r6x) - c1 * (-r2y + r6y)) * x3
    v1y = (c1 * (-r2x + r6x) - s1 * (-r2y + r6y)) * x3
    v2x = (-s1 * (-r2x + r3x) - c1 * (-r2y + r3y)) * x3 + (-s12 * (-r4x + r9x) - c12 * (-r4y + r9y)) * w
    v2y = (c1 * x3 * (-r2x + r3x) - s1 * x3 * (-r2y + r3y) + c12 * w * (-r4x + r9x)
           - s12 * w * (-r4y + r9y))
    v3x = (-s1 * x3 * (-r2x + r3x) - c1 * x3 * (-r2y + r3y) - s12 * w * (-r4x + r10x)
           - c12 * w * (-r4y + r10y) + s1 * x3 * (-r2x + r11x) + c1 * x3 * (-r2y + r11y))
    v3y = (c1 * x3 * (-r2x + r3x) - s1 * x3 * (-r2y + r3y) + c12 * w * (-r4x + r10x)
           - s12 * w * (-r4y + r10y) - c1 * x3 * (-r2x + r11x) + s1 * x3 * (-r2y + r11y))
    v4x = (-s1 * x3 * (-r2x + r3x) - c1 * x3 * (-r2y + r3y) - s12 * w * (-r4x + r13x)
           - c12 * w * (-r4y + r13y) + s1 * x3 * (-r2x + r12x) + c1 * x3 * (-r2y + r12y))
    v4y = (c1 * x3 * (-r2x + r3x) - s1 * x3 * (-r2y + r3y) + c12 * w * (-r4x + r13x)
           - s12 * w * (-r4y + r13y) - c1 * x3 * (-r2x + r12x) + s1 * x3 * (-r2y + r12y))
    v5x = -s1 * x3 * (-r2x + r7x) - c1 * x3 * (-r2y + r7y)
    v5y = c1 * x3 * (-r2x + r7x) - s1 * x3 * (-r2y + r7y)
    # Project velocities on to connecting lines (+ve = lengthening)
    v1 = v1x * d1x + v1y * d1y
    v2 = v2x * d2x + v2y * d2y
    v3 = v3x * d3x + v3y * d3y
    v4 = v4x * d4x + v4y * d4y
    v5 = v5x * d5x + v5y * d5y

    Rxy = np.stack([np.stack([R1x, R1y], -1), np.stack([R2x, R2y], -1), np.stack([R3x, R3y], -1),
                    np.stack([R4x, R4y], -1), np.stack([R5x, R5y], -1)], axis=1)
    d = np.stack([np.stack([d1x, d1y], -1), np.stack([d2x, d2y], -1), np.stack([d3x, d3y], -1),
                  np.stack([d4x, d4y], -1), np.stack([d5x, d5y], -1)], axis=1)
    vxy = np.stack([np.stack([v1x, v1y], -1), np.stack([v2x, v2y], -1), np.stack([v3x, v3y], -1),
                    np.stack([v4x, v4y], -1), np.stack([v5x, v5y], -1)], axis=1)
    return {
        "R": np.stack([R1, R2, R3, R4, R5], axis=1),
        "d": d,
        "v": np.stack([v1, v2, v3, v4, v5], axis=1),
        "Rxy": Rxy,
        "vxy": vxy,
    }


def sub_expressions(x, eff_load=0.0):
    """Printed G1, G2, G4, G5 (reconstructed head), G6 -> dict of (B,) arrays."""
    x = _as_batch(x, 4)
    P = parameters(eff_load)
    r1x, r1y, r2x, r3x, r4x = P["r1x"], P["r1y"], P["r2x"], P["r3x"], P["r4x"]
    r6x, r6y, r7x, r7y, r8x, r8y = P["r6x"], P["r6y"], P["r7x"], P["r7y"], P["r8x"], P["r8y"]
    r9x, r9y, r10x, r10y, r11x, r11y = P["r9x"], P["r9y"], P["r10x"], P["r10y"], P["r11x"], P["r11y"]
    r12x, r12y, r13x, r13y, r28x, r28y = P["r12x"], P["r12y"], P["r13x"], P["r13y"], P["r28x"], P["r28y"]
    c1, s1, c2, s2, c12, s12 = _trig(x)

    G1 = np.sqrt((2 * s1 * r2x - 2 * s1 * r6x - 2 * c1 * r6y) * r1y
                 + (2 * c1 * r2x + 2 * s1 * r6y - 2 * c1 * r6x) * r1x
                 + (r6x * r6x + r6y * r6y) - 2 * r2x * r6x + (r1x * r1x + r1y * r1y) + r2x * r2x)
    G2 = np.sqrt((-2 * r2x - 2 * c1 * r28x - 2 * s1 * r28y) * r7x
                 + (-2 * c1 * r28y + 2 * s1 * r28x) * r7y + (r28x * r28x + r28y * r28y)
                 + 2 * c1 * r2x * r28x + 2 * s1 * r2x * r28y + (r7x * r7x + r7y * r7y) + r2x * r2x)
    G4 = np.sqrt((-2 * r4x - 2 * r11y * s2 + 2 * r3x * c2 - 2 * r11x * c2) * r10x
                 + (-2 * r11y * c2 - 2 * r3x * s2 + 2 * r11x * s2) * r10y
                 + (r11x * r11x + r11y * r11y) + 2 * r4x * r11y * s2 + (2 * r4x * c2 - 2 * r3x) * r11x
                 + (r10x * r10x + r10y * r10y) + r4x * r4x + r3x * r3x - 2 * r3x * r4x * c2)
    # G5: first line RECONSTRUCTED (see RECONSTRUCTED_LINES["G5"]); remainder as printed
    G5 = np.sqrt((-2 * r3x + 2 * r4x * c2 - 2 * r13x * c2 + 2 * r13y * s2) * r12x
                 + (2 * r4x * s2 - 2 * r13x * s2 - 2 * r13y * c2) * r12y
                 + (r13x * r13x + r13y * r13y) + (-2 * r4x + 2 * r3x * c2) * r13x
                 - 2 * r3x * r13y * s2 + (r12x * r12x + r12y * r12y)
                 + r4x * r4x + r3x * r3x - 2 * r3x * r4x * c2)
    G6 = np.sqrt((2 * s12 * r4x + 2 * s1 * r2x - 2 * s12 * r9x - 2 * c12 * r9y - 2 * s1 * r3x) * r8y
                 + (2 * c1 * r2x + 2 * s12 * r9y + 2 * c12 * r4x - 2 * c12 * r9x - 2 * c1 * r3x) * r8x
                 + (r9x * r9x + r9y * r9y)
                 + (-2 * r2x * c2 - 2 * r4x + 2 * r3x * c2) * r9x + (2 * r2x * s2 - 2 * r3x * s2) * r9y
                 + (r8x * r8x + r8y * r8y)
                 + 2 * r2x * r4x * c2 - 2 * r2x * r3x + r2x * r2x + r4x * r4x
                 - 2 * r3x * r4x * c2 + r3x * r3x)
    return {"G1": G1, "G2": G2, "G4": G4, "G5": G5, "G6": G6}


# ---------------------------------------------------------------------------
# Muscle forces (Hill, eq. 2.1, as printed)
# ---------------------------------------------------------------------------
def muscle_forces(x, u, errata=(), eff_load=0.0):
    """Printed f1..f5 -> (B,5).

    As printed, f4 uses R3 and f5 uses R4; flags ``f4_length`` / ``f5_length``
    switch them to R4 / R5.
    """
    errata = _check_errata(errata)
    x = _as_batch(x, 4)
    u = _as_batch(u, 5)
    if u.shape[0] != x.shape[0]:
        u = np.broadcast_to(u, (x.shape[0], 5))
    P = parameters(eff_load)
    geo = muscle_geometry(x, eff_load=eff_load)
    R1, R2, R3, R4, R5 = geo["R"].T
    v1, v2, v3, v4, v5 = geo["v"].T
    vmax, alpha, beta = P["vmax"], P["alpha"], P["beta"]
    lo1, lo2, lo3, lo4, lo5 = (P[f"lo{i}"] for i in range(1, 6))
    u1, u2, u3, u4, u5 = u.T

    def hill(FM, ui, Ri, lo, vi):
        return (FM * ui) * (1 - np.power(np.abs(Ri - lo) / lo, alpha)) * np.power(
            np.abs(vmax + vi) / vmax, beta)

    f1 = hill(P["FM1"], u1, R1, lo1, v1)
    f2 = hill(P["FM2"], u2, R2, lo2, v2)
    f3 = hill(P["FM3"], u3, R3, lo3, v3)
    f4 = hill(P["FM4"], u4, R4 if "f4_length" in errata else R3, lo4, v4)  # printed: R3
    f5 = hill(P["FM5"], u5, R5 if "f5_length" in errata else R4, lo5, v5)  # printed: R4
    return np.stack([f1, f2, f3, f4, f5], axis=1)


# ---------------------------------------------------------------------------
# Mass matrix and generalized forces
# ---------------------------------------------------------------------------
def mass_matrix(x, errata=(), eff_load=0.0):
    """Printed M_11, M_12, M_21 = M_12, M_22 -> (B,2,2)."""
    errata = _check_errata(errata)
    x = _as_batch(x, 4)
    P = parameters(eff_load)
    m1, m2, m3 = P["m1"], P["m2"], P["m3"]
    J1, J2, J3 = P["J1"], P["J2"], P["J3"]
    l1, l2, r2x, r4x = P["l1"], P["l2"], P["r2x"], P["r4x"]
    c2 = np.cos(x[:, 1])
    s11 = -2.0 if "M11_r4x_sign" in errata else 2.0  # printed: +2.0*r4x*l1*c2
    s12 = -1.0 if "M12_r4x_sign" in errata else 1.0  # printed: +r4x*l1*c2
    M_11 = (m2 * (l1 * l1 + r4x * r4x + s11 * r4x * l1 * c2)
            + m3 * (l2 * l2 + l1 * l1 + 2.0 * l1 * l2 * c2) + m1 * r2x * r2x + J1 + J2 + J3)
    M_12 = m3 * (l1 * l2 * c2 + l2 * l2) + m2 * (s12 * r4x * l1 * c2 + r4x * r4x) + J2 + J3
    M_21 = M_12
    M_22 = m2 * r4x * r4x + m3 * l2 * l2 + J2 + J3 + 0.0 * c2
    return np.stack([np.stack([M_11, M_12], -1), np.stack([M_21, M_22], -1)], axis=1)


def generalized_forces(x, u, errata=(), eff_load=0.0):
    """Printed F1, F2 (DynaFlex convention M qdd + F = 0), BEFORE 'F = -F' -> (B,2).

    Errata enter only through the muscle forces (``f4_length``, ``f5_length``); the
    F1/F2 lines themselves agree with the graph (see NOTES['checked_correct']).
    """
    errata = _check_errata(errata)
    x = _as_batch(x, 4)
    P = parameters(eff_load)
    f1, f2, f3, f4, f5 = muscle_forces(x, u, errata, eff_load).T
    G = sub_expressions(x, eff_load)
    G1, G2, G4, G5, G6 = G["G1"], G["G2"], G["G4"], G["G5"], G["G6"]
    g, m1, m3, m23 = P["g"], P["m1"], P["m3"], P["m23"]
    r1x, r1y, r2x, r3x, r4x, r5x = P["r1x"], P["r1y"], P["r2x"], P["r3x"], P["r4x"], P["r5x"]
    r6x, r6y, r7x, r7y, r8x, r8y = P["r6x"], P["r6y"], P["r7x"], P["r7y"], P["r8x"], P["r8y"]
    r9x, r9y, r10x, r10y, r11x, r11y = P["r9x"], P["r9y"], P["r10x"], P["r10y"], P["r11x"], P["r11y"]
    r12x, r12y, r13x, r13y, r28x, r28y = P["r12x"], P["r12y"], P["r13x"], P["r13y"], P["r28x"], P["r28y"]
    c1, s1, c2, s2, c12, s12 = _trig(x)
    x3, x4 = x[:, 2], x[:, 3]

    F1 = (((-r7x + r2x) * (r28y * c1 - r28x * s1) + (r28x * c1 + r28y * s1) * r7y) * f5 / G2
          - x4 * s2 * (2.0 * x3 + x4) * (r2x - r3x) * (r4x * m23 - m3 * r5x)
          + g * ((c12 * r4x + c1 * (r2x - r3x)) * m23 + c1 * m1 * r2x - m3 * c12 * r5x)
          + (((-r9x + r4x) * r8y + r8x * r9y) * c12 + ((r9x - r4x) * r8x + r8y * r9y) * s12
             - (-r8y * c1 + r8x * s1) * (r2x - r3x)) * f2 / G6
          + ((r1x * r6y + r1y * (r2x - r6x)) * c1 + (-r1x * (r2x - r6x) + r1y * r6y) * s1) * f1 / G1)
    F2 = (f4 * ((r12x * r13x - r3x * r13x + r12y * r13y + r4x * r3x - r12x * r4x) * s2
                + c2 * (r12y * r4x - r3x * r13y + r12x * r13y - r12y * r13x)) / G5
          + x3 * x3 * s2 * (r2x - r3x) * (r4x * m23 - m3 * r5x) + g * c12 * (r4x * m23 - m3 * r5x)
          + ((r11y * (r4x - r10x) + r10y * (-r3x + r11x)) * c2
             + (r11y * r10y - (-r3x + r11x) * (r4x - r10x)) * s2) * f3 / G4
          + (((-r9x + r4x) * r8y + r8x * r9y) * c12 + ((r9x - r4x) * r8x + r8y * r9y) * s12
             - (r2x - r3x) * ((-r9x + r4x) * s2 - r9y * c2)) * f2 / G6)
    return np.stack([F1, F2], axis=1)


def state_derivative(x, u, p=1.0, eff_load=0.0, errata=()):
    """Printed dx1..dx4 (normalised time: includes '*p' and the F = -F flip) -> (B,4)."""
    errata = _check_errata(errata)
    x = _as_batch(x, 4)
    p = np.asarray(p, dtype=float)
    M = mass_matrix(x, errata, eff_load)
    F = generalized_forces(x, u, errata, eff_load)
    # Remember Dynaflex: [M]{qdotdot}+{F_col}=0 thus, {qdotdot}=inv([M])*{-F_col}
    F1, F2 = -F[:, 0], -F[:, 1]
    M_11, M_12, M_21, M_22 = M[:, 0, 0], M[:, 0, 1], M[:, 1, 0], M[:, 1, 1]
    detM = M_11 * M_22 - M_12 * M_21
    dx1 = x[:, 2] * p
    dx2 = x[:, 3] * p
    dx3 = (1 / detM) * (M_22 * F1 - M_12 * F2) * p
    dx4 = (1 / detM) * (-M_21 * F1 + M_11 * F2) * p
    return np.stack([dx1, dx2, dx3, dx4], axis=1)


# ---------------------------------------------------------------------------
# Cost functional: joint reactions and L
# ---------------------------------------------------------------------------
def joint_reactions(x, u, p=1.0, errata=(), eff_load=0.0):
    """Printed a1x..a3y, B_X, B_Y, A_X, A_Y, Ax, Ay, Bx, By -> dict of (B,) arrays.

    A_X, A_Y: force on the humerus from the ground at the shoulder (global frame);
    B_X, B_Y: force on the forearm from the humerus at the elbow (global frame);
    Ax, Ay / Bx, By: the same in the humerus / forearm body frame (x along the
    segment, pointing distally).
    """
    errata = _check_errata(errata)
    x = _as_batch(x, 4)
    P = parameters(eff_load)
    p = np.asarray(p, dtype=float) * np.ones(x.shape[0])
    dx = state_derivative(x, u, p, eff_load, errata)
    f1, f2, f3, f4, f5 = muscle_forces(x, u, errata, eff_load).T
    dd = muscle_geometry(x, eff_load=eff_load)["d"]
    d1x, d2x, d3x, d4x, d5x = dd[:, :, 0].T
    d1y, d2y, d3y, d4y, d5y = dd[:, :, 1].T
    g, m1, m2, m3 = P["g"], P["m1"], P["m2"], P["m3"]
    l1, l2, rc2o2 = P["l1"], P["l2"], P["rc2o2"]
    rc1o1 = -P["r2x"] if "rc1o1_value" in errata else P["rc1o1"]
    c1, s1, _, _, c12, s12 = _trig(x)

    dx1, dx2, dx3, dx4 = dx.T
    if "accel_physical_time" in errata:
        # physical rates/accelerations instead of the tau-derivatives
        dx1, dx2, dx3, dx4 = x[:, 2], x[:, 3], dx3 / p, dx4 / p
    if "forearm_absolute_rates" in errata:
        w, dw = dx1 + dx2, dx3 + dx4
    else:
        w, dw = dx2, dx4  # printed

    # Accelerations of the centres of mass in global coords
    a1x = (c1 * (-dx1 * dx1) - s1 * dx3) * rc1o1
    a1y = (s1 * (-dx1 * dx1) + c1 * dx3) * rc1o1
    ajx = (c1 * (-dx1 * dx1) - s1 * dx3) * l1
    ajy = (s1 * (-dx1 * dx1) + c1 * dx3) * l1
    a2x = ajx + (c12 * (-w * w) - s12 * dw) * rc2o2
    a2y = ajy + (s12 * (-w * w) + c12 * dw) * rc2o2
    a3x = ajx + (c12 * (-w * w) - s12 * dw) * l2
    a3y = ajy + (s12 * (-w * w) + c12 * dw) * l2
    # Joint reaction forces in global coords
    B_X = m2 * a2x + m3 * a3x - f2 * (-d2x) - f3 * (-d3x) - f4 * (-d4x)
    B_Y = m2 * (a2y - g) + m3 * (a3y - g) - f2 * (-d2y) - f3 * (-d3y) - f4 * (-d4y)
    A_X = m1 * a1x - (-B_X) - f1 * (-d1x) - f5 * (-d5x) - f3 * d3x - f4 * d4x
    a1_in_AY = a1y if "A_Y_a1y" in errata else a1x  # printed: a1x
    A_Y = m1 * (a1_in_AY - g) - (-B_Y) - f1 * (-d1y) - f5 * (-d5y) - f3 * d3y - f4 * d4y
    # Rotate back into local body coordinates
    Ax = c1 * A_X + s1 * A_Y
    Ay = -s1 * A_X + c1 * A_Y
    Bx = c12 * B_X + s12 * B_Y
    By = -s12 * B_X + c12 * B_Y
    return {
        "A_X": A_X, "A_Y": A_Y, "B_X": B_X, "B_Y": B_Y,
        "Ax": Ax, "Ay": Ay, "Bx": Bx, "By": By,
        "a1x": a1x, "a1y": a1y, "ajx": ajx, "ajy": ajy,
        "a2x": a2x, "a2y": a2y, "a3x": a3x, "a3y": a3y,
    }


def reaction_cost_L(x, u, p=1.0, errata=(), eff_load=0.0):
    """Printed L = 1e-5*(|Ax|-Ax)^2 + 4e-5*Ay^2 + 1.5e-5*(|Bx|-Bx)^2 + 1e-4*By^2 -> (B,)."""
    r = joint_reactions(x, u, p, errata, eff_load)
    Ax, Ay, Bx, By = r["Ax"], r["Ay"], r["Bx"], r["By"]
    return (1.0e-5 * np.power(np.abs(Ax) - Ax, 2) + 4.0e-5 * np.power(Ay, 2)
            + 1.5e-5 * np.power(np.abs(Bx) - Bx, 2) + 1.0e-4 * np.power(By, 2))
