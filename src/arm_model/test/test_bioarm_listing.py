"""Consistency tests for arm_model/reference/bioarm_listing.py (thesis listing A.2.2).

Everything "independent" here is built only from the graph A.2.1 geometry (point
positions of the nodes, from the numeric constants) and numerical differentiation:
no formula of the listing is re-used.
"""

import importlib.util
import pathlib

import numpy as np
import pytest

_MOD_PATH = (pathlib.Path(__file__).resolve().parents[1]
             / "arm_model" / "reference" / "bioarm_listing.py")
_spec = importlib.util.spec_from_file_location("bioarm_listing", _MOD_PATH)
bl = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bl)

ALL = bl.ALL_ERRATA
P = bl.PARAMETERS


# ---------------------------------------------------------------------------
# Independent graph geometry (A.2.1)
# ---------------------------------------------------------------------------
def vec(name, P=P):
    return np.array([P[name + "x"], P[name + "y"]])


def rot(th):
    c, s = np.cos(th), np.sin(th)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (..., 2, 2)


def humerus_point(q, r, P=P):
    """Global position of a humerus point with humerus-frame coords r rel. COM node 3.

    Shoulder joint node 2 (at the ground origin, RV edge 14 from datum) is at r2 from
    node 3 (edge 2 [3,2]), so a point at r is at Rot(q1) (r - r2) from the shoulder.
    """
    return np.einsum("bij,j->bi", rot(q[:, 0]), r - vec("r2", P))


def forearm_point(q, r, P=P):
    """Forearm point with forearm-frame coords r rel. COM node 6 (elbow node 5 at r4)."""
    elbow = humerus_point(q, vec("r3", P), P)  # node 4 at r3 from node 3
    return elbow + np.einsum("bij,j->bi", rot(q[:, 0] + q[:, 1]), r - vec("r4", P))


ZERO = np.zeros(2)


def com_positions(q, P=P):
    return {
        "m1": humerus_point(q, ZERO, P),          # node 3
        "m2": forearm_point(q, ZERO, P),          # node 6
        "m3": forearm_point(q, vec("r5", P), P),  # node 8 welded to wrist node 7
    }


def muscle_endpoints(q, P=P):
    """(origin, insertion) global points of the five LSD edges 20..24."""
    B = q.shape[0]
    ground = lambda r: np.broadcast_to(r, (B, 2))
    return [
        (ground(vec("r1", P)), humerus_point(q, vec("r6", P), P)),           # edge 20 [16,12]
        (ground(vec("r8", P)), forearm_point(q, vec("r9", P), P)),           # edge 21 [17,10]
        (humerus_point(q, vec("r11", P), P), forearm_point(q, vec("r10", P), P)),  # 22 [11,18]
        (humerus_point(q, vec("r12", P), P), forearm_point(q, vec("r13", P), P)),  # 23 [14,9]
        (ground(vec("r28", P)), humerus_point(q, vec("r7", P), P)),          # edge 24 [15,13]
    ]


def lengths(q, P=P):
    # sqrt of the sum of squares (not np.linalg.norm) so that complex steps propagate
    return np.stack([np.sqrt(np.sum((b - a) ** 2, axis=-1)) for a, b in muscle_endpoints(q, P)],
                    axis=1)


# Numerical differentiation.  Complex-step first derivatives (exact to round-off)
# for analytic functions of q, and a 5-point central stencil for derivatives of
# quantities that are themselves computed by complex steps.
CS = 1e-30


def cstep(fun, q, dq):
    """Directional derivative d/ds fun(q + s dq) at s = 0 (complex step)."""
    return np.imag(fun(q + 1j * CS * dq)) / CS


def d5(fun, q, dq, h=1e-3):
    """Directional derivative by the 5-point central stencil (O(h^4))."""
    return (-fun(q + 2 * h * dq) + 8 * fun(q + h * dq) - 8 * fun(q - h * dq)
            + fun(q - 2 * h * dq)) / (12 * h)


def grad(fun, q, method=cstep):
    """d fun / dq  for fun: (B,2) -> (B, ...) ; returns (B, ..., 2)."""
    cols = []
    for j in range(2):
        e = np.zeros_like(q)
        e[:, j] = 1.0
        cols.append(method(fun, q, e))
    return np.stack(cols, axis=-1)


def kinetic_energy(q, qd, P=P):
    """T from the point velocities of the COMs (derivatives of positions along qd)."""
    T = np.zeros(q.shape[0])
    for k in ("m1", "m2", "m3"):
        v = cstep(lambda qq: com_positions(qq, P)[k], q, qd)
        T += 0.5 * P[k] * np.sum(v * v, axis=-1)
    w1, w12 = qd[:, 0], qd[:, 0] + qd[:, 1]
    T += 0.5 * P["J1"] * w1 ** 2 + 0.5 * (P["J2"] + P["J3"]) * w12 ** 2
    return T


def potential_energy(q, P=P):
    """V with gravity force (0, m g), g = -9.81: V = -sum m_i g y_i."""
    pos = com_positions(q, P)
    return -sum(P[k] * P["g"] * pos[k][:, 1] for k in ("m1", "m2", "m3"))


def lagrangian_mass_matrix(q, P=P):
    """M_ij = d^2 T / dqd_i dqd_j by polarisation (T is quadratic in qd)."""
    B = q.shape[0]
    e = np.eye(2)
    T = lambda v: kinetic_energy(q, np.broadcast_to(v, (B, 2)).copy(), P)
    T1, T2, T12 = T(e[0]), T(e[1]), T(e[0] + e[1])
    M11, M22 = 2 * T1, 2 * T2
    M12 = T12 - T1 - T2
    return np.stack([np.stack([M11, M12], -1), np.stack([M12, M22], -1)], axis=1)


def lagrangian_F(q, qd, f, P=P):
    """F of 'M qdd + F = 0' from the Lagrangian and muscle virtual work.

    d/dt dT/dqd - dT/dq + dV/dq = Q,  Q_j = -sum_i f_i dR_i/dq_j
    => F = Mdot qd - dT/dq + dV/dq + sum_i f_i dR_i/dq.
    """
    Mfun = lambda qq: lagrangian_mass_matrix(qq, P)
    Mdot_qd = np.einsum("bij,bj->bi", d5(Mfun, q, qd), qd)
    dM = grad(Mfun, q, d5)  # (B,2,2,2)
    dT_dq = 0.5 * np.einsum("bi,bijk,bj->bk", qd, dM, qd)
    dV_dq = grad(lambda qq: potential_energy(qq, P), q)  # (B,2)
    dR_dq = grad(lambda qq: lengths(qq, P), q)           # (B,5,2)
    muscle = np.einsum("bi,bij->bj", f, dR_dq)
    return Mdot_qd - dT_dq + dV_dq + muscle


# ---------------------------------------------------------------------------
# Random states
# ---------------------------------------------------------------------------
@pytest.fixture
def states():
    rng = np.random.default_rng(1999)
    B = 64
    x = np.column_stack([
        rng.uniform(-np.pi, np.pi / 2, B),   # shoulder
        rng.uniform(0.05, np.pi - 0.05, B),  # elbow within 0..pi
        rng.uniform(-6, 6, B),
        rng.uniform(-6, 6, B),
    ])
    u = rng.uniform(0, 1, (B, 5))
    return x, u


def close(a, b, rtol=1e-6, atol=1e-7):
    np.testing.assert_allclose(a, b, rtol=rtol, atol=atol)


# ---------------------------------------------------------------------------
# Parameters / API
# ---------------------------------------------------------------------------
def test_parameters():
    keys = ([f"r{i}{c}" for i in list(range(1, 14)) + [28] for c in "xy"]
            + ["rc1o1", "rc2o2", "l1", "l2", "vmax", "alpha", "beta", "m1", "m2", "m3",
               "J1", "J2", "J3", "g", "X1_0", "X2_0", "X1_f", "X2_f"]
            + [f"lo{i}" for i in range(1, 6)] + [f"FM{i}" for i in range(1, 6)])
    for k in keys:
        assert k in P, k
    assert P["g"] == -9.81
    assert P["r7x"] == pytest.approx(-0.145) and P["r10x"] == P["r5x"]
    # l1, l2 agree with the joint geometry of the graph
    assert P["l1"] == pytest.approx(P["r3x"] - P["r2x"])
    assert P["l2"] == pytest.approx(P["r5x"] - P["r4x"])
    assert P["J1"] == pytest.approx(2.7 / 12 * (3 * 0.03 ** 2 + 0.33 ** 2))
    assert P["J2"] == pytest.approx(1.8 / 12 * (3 * 0.015 ** 2 + 0.28 ** 2))
    P5 = bl.parameters(5.0)
    assert P5["m3"] == pytest.approx(5.4) and P5["m23"] == pytest.approx(7.2)
    assert P5["J3"] == pytest.approx(0.5 * 5.4 * 0.004 ** 2)


def test_unknown_flag_rejected(states):
    x, u = states
    with pytest.raises(ValueError):
        bl.muscle_forces(x, u, errata=("no_such_flag",))
    assert set(bl.ERRATA) == set(ALL)
    for name in ("R3x", "G5"):
        assert name in bl.RECONSTRUCTED_LINES


def test_shapes(states):
    x, u = states
    B = x.shape[0]
    geo = bl.muscle_geometry(x)
    assert geo["R"].shape == (B, 5) and geo["d"].shape == (B, 5, 2) and geo["v"].shape == (B, 5)
    assert bl.muscle_forces(x, u).shape == (B, 5)
    assert bl.mass_matrix(x).shape == (B, 2, 2)
    assert bl.generalized_forces(x, u).shape == (B, 2)
    assert bl.state_derivative(x, u, p=0.5).shape == (B, 4)
    r = bl.joint_reactions(x, u, p=0.5)
    for k in ("A_X", "A_Y", "B_X", "B_Y", "Ax", "Ay", "Bx", "By"):
        assert r[k].shape == (B,)
    assert bl.reaction_cost_L(x, u, p=0.5).shape == (B,)
    # single state accepted
    assert bl.state_derivative(x[0], u[0]).shape == (1, 4)


# ---------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------
def test_connection_vectors_match_graph(states):
    x, _ = states
    geo = bl.muscle_geometry(x)
    for i, (a, b) in enumerate(muscle_endpoints(x[:, :2])):
        close(geo["Rxy"][:, i], b - a, rtol=1e-12, atol=1e-14)
    close(np.linalg.norm(geo["d"], axis=-1), 1.0, rtol=1e-12)


def test_G_subexpressions_are_lengths(states):
    x, _ = states
    R = bl.muscle_geometry(x)["R"]
    G = bl.sub_expressions(x)
    close(G["G1"], R[:, 0], rtol=1e-12)
    close(G["G6"], R[:, 1], rtol=1e-12)
    close(G["G4"], R[:, 2], rtol=1e-12)
    close(G["G5"], R[:, 3], rtol=1e-12)  # reconstructed head of G5
    close(G["G2"], R[:, 4], rtol=1e-12)


def test_velocities_are_time_derivatives(states):
    x, _ = states
    h = 1e-6
    geo = bl.muscle_geometry(x)
    xp, xm = x.copy(), x.copy()
    xp[:, :2] += h * x[:, 2:]
    xm[:, :2] -= h * x[:, 2:]
    gp, gm = bl.muscle_geometry(xp), bl.muscle_geometry(xm)
    close(geo["v"], (gp["R"] - gm["R"]) / (2 * h), rtol=1e-6, atol=1e-8)
    close(geo["vxy"], (gp["Rxy"] - gm["Rxy"]) / (2 * h), rtol=1e-6, atol=1e-8)


# ---------------------------------------------------------------------------
# Muscle forces
# ---------------------------------------------------------------------------
def hill(P, FM, a, R, lo, v):
    # eq. 2.1 with v_shortening = -v_lengthening
    return FM * a * (1 - (np.abs(R - lo) / lo) ** P["alpha"]) * ((P["vmax"] + v) / P["vmax"]) ** P["beta"]


def test_muscle_forces_printed_and_errata(states):
    x, u = states
    geo = bl.muscle_geometry(x)
    R, v = geo["R"], geo["v"]
    fp = bl.muscle_forces(x, u)
    fc = bl.muscle_forces(x, u, errata=ALL)
    for i in range(3):
        exp = hill(P, P[f"FM{i+1}"], u[:, i], R[:, i], P[f"lo{i+1}"], v[:, i])
        close(fp[:, i], exp, rtol=1e-12)
        close(fc[:, i], exp, rtol=1e-12)
    # printed: f4 uses R3, f5 uses R4
    close(fp[:, 3], hill(P, P["FM4"], u[:, 3], R[:, 2], P["lo4"], v[:, 3]), rtol=1e-12)
    close(fp[:, 4], hill(P, P["FM5"], u[:, 4], R[:, 3], P["lo5"], v[:, 4]), rtol=1e-12)
    close(fc[:, 3], hill(P, P["FM4"], u[:, 3], R[:, 3], P["lo4"], v[:, 3]), rtol=1e-12)
    close(fc[:, 4], hill(P, P["FM5"], u[:, 4], R[:, 4], P["lo5"], v[:, 4]), rtol=1e-12)
    # each flag touches only its own muscle
    f4 = bl.muscle_forces(x, u, errata=("f4_length",))
    assert np.allclose(f4[:, [0, 1, 2, 4]], fp[:, [0, 1, 2, 4]])
    assert not np.allclose(f4[:, 3], fp[:, 3])


# ---------------------------------------------------------------------------
# Mass matrix and generalized forces vs. an independent Lagrangian
# ---------------------------------------------------------------------------
def test_mass_matrix_corrected_matches_lagrangian(states):
    x, _ = states
    Mind = lagrangian_mass_matrix(x[:, :2])
    close(bl.mass_matrix(x, errata=ALL), Mind, rtol=1e-7, atol=1e-9)
    # the printed M does not (sign of the r4x*l1*c2 terms)
    assert not np.allclose(bl.mass_matrix(x), Mind, rtol=1e-4)
    M11only = bl.mass_matrix(x, errata=("M11_r4x_sign",))
    close(M11only[:, 0, 0], Mind[:, 0, 0], rtol=1e-7)
    assert not np.allclose(M11only[:, 0, 1], Mind[:, 0, 1], rtol=1e-4)
    M12only = bl.mass_matrix(x, errata=("M12_r4x_sign",))
    close(M12only[:, 0, 1], Mind[:, 0, 1], rtol=1e-7)
    close(M12only[:, 1, 0], Mind[:, 1, 0], rtol=1e-7)  # via printed 'M_21 = M_12'
    close(bl.mass_matrix(x)[:, 1, 1], Mind[:, 1, 1], rtol=1e-7)  # M_22 right as printed


def test_generalized_forces_match_lagrangian(states):
    x, u = states
    f = bl.muscle_forces(x, u, errata=ALL)
    Find = lagrangian_F(x[:, :2], x[:, 2:], f)
    close(bl.generalized_forces(x, u, errata=ALL), Find, rtol=1e-6, atol=1e-6)


def test_moment_arms_are_minus_dR_dq(states):
    """F is linear in f_i: F(u=e_i)-F(u=0) = f_i dR_i/dq = -f_i * (moment arm)."""
    x, _ = states
    B = x.shape[0]
    dR_dq = grad(lengths, x[:, :2])  # (B,5,2)
    F0 = bl.generalized_forces(x, np.zeros((B, 5)), errata=ALL)
    for i in range(5):
        ui = np.zeros((B, 5))
        ui[:, i] = 1.0
        fi = bl.muscle_forces(x, ui, errata=ALL)[:, i]
        dF = bl.generalized_forces(x, ui, errata=ALL) - F0
        moment_arm = -dR_dq[:, i, :]
        close(-dF / fi[:, None], moment_arm, rtol=1e-6, atol=1e-9)
    # single-joint muscles: 1, 5 only shoulder; 3, 4 only elbow
    assert np.allclose(dR_dq[:, [0, 4], 1], 0, atol=1e-9)
    assert np.allclose(dR_dq[:, [2, 3], 0], 0, atol=1e-9)


def test_gravity_and_coriolis_terms(states):
    x, _ = states
    B = x.shape[0]
    u0 = np.zeros((B, 5))
    xs = x.copy()
    xs[:, 2:] = 0
    # static part = dV/dq
    close(bl.generalized_forces(xs, u0), grad(potential_energy, x[:, :2]), rtol=1e-7, atol=1e-8)
    # velocity part = Christoffel terms of the CORRECTED M ...
    vel = bl.generalized_forces(x, u0) - bl.generalized_forces(xs, u0)
    Find = lagrangian_F(x[:, :2], x[:, 2:], np.zeros((B, 5))) - grad(potential_energy, x[:, :2])
    close(vel, Find, rtol=1e-6, atol=1e-6)

    # ... and not those of the printed M
    def christoffel(Mfun):
        q, qd = x[:, :2], x[:, 2:]
        Mq = lambda qq: Mfun(np.column_stack([qq, qd]))
        Mdot = d5(Mq, q, qd)  # the module is real-valued: no complex steps through it
        dM = grad(Mq, q, d5)
        return np.einsum("bij,bj->bi", Mdot, qd) - 0.5 * np.einsum("bi,bijk,bj->bk", qd, dM, qd)

    close(christoffel(lambda xx: bl.mass_matrix(xx, errata=ALL)), vel, rtol=1e-6, atol=1e-6)
    assert not np.allclose(christoffel(bl.mass_matrix), vel, rtol=1e-3, atol=1e-3)


def test_state_derivative(states):
    x, u = states
    for p in (1.0, 0.37):
        for err in ((), ALL):
            dx = bl.state_derivative(x, u, p=p, errata=err)
            M = bl.mass_matrix(x, errata=err)
            F = bl.generalized_forces(x, u, errata=err)
            qdd = np.linalg.solve(M, -F[..., None])[..., 0]
            close(dx[:, :2], p * x[:, 2:], rtol=1e-14)
            close(dx[:, 2:], p * qdd, rtol=1e-10, atol=1e-10)
    p5 = bl.state_derivative(x, u, eff_load=5.0, errata=ALL)
    assert not np.allclose(p5, bl.state_derivative(x, u, errata=ALL))


# ---------------------------------------------------------------------------
# Joint reactions vs. independent Newton-Euler with FD accelerations
# ---------------------------------------------------------------------------
def independent_reactions(x, u, p, eff_load=0.0):
    Pe = bl.parameters(eff_load)
    q, qd = x[:, :2], x[:, 2:]
    qdd = bl.state_derivative(x, u, p=p, eff_load=eff_load, errata=ALL)[:, 2:] / p
    # a = d^2/dt^2 P(q(t)) = (dP/dq) qdd + (d/dq[(dP/dq) qd]) qd
    acc = {}
    for k in ("m1", "m2", "m3"):
        pos = lambda qq, k=k: com_positions(qq, Pe)[k]
        acc[k] = cstep(pos, q, qdd) + d5(lambda qq: cstep(pos, qq, qd), q, qd)
    f = bl.muscle_forces(x, u, errata=ALL, eff_load=eff_load)
    ends = muscle_endpoints(q, Pe)
    unit = [(b - a) / np.linalg.norm(b - a, axis=-1, keepdims=True) for a, b in ends]
    gvec = np.array([0.0, Pe["g"]])
    # forearm + hand: sum m a = B + weights + sum(-f_i unit_i) for insertions 2,3,4
    Bf = (Pe["m2"] * (acc["m2"] - gvec) + Pe["m3"] * (acc["m3"] - gvec)
          + sum(f[:, i, None] * unit[i] for i in (1, 2, 3)))
    # humerus: m1 a1 = A + W1 - B - f1 u1 - f5 u5 + f3 u3 + f4 u4
    Af = (Pe["m1"] * (acc["m1"] - gvec) + Bf + f[:, 0, None] * unit[0] + f[:, 4, None] * unit[4]
          - f[:, 2, None] * unit[2] - f[:, 3, None] * unit[3])
    return Af, Bf, acc, qdd, f, ends


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@pytest.mark.parametrize("p", [1.0, 0.6])
@pytest.mark.parametrize("eff_load", [0.0, 5.0])
def test_joint_reactions_all_errata_match_newton_euler(states, p, eff_load):
    x, u = states
    r = bl.joint_reactions(x, u, p=p, errata=ALL, eff_load=eff_load)
    Af, Bf, acc, _, _, _ = independent_reactions(x, u, p, eff_load)
    scale = 1 + np.abs(Af).max()
    close(r["A_X"], Af[:, 0], rtol=1e-8, atol=1e-9 * scale)
    close(r["A_Y"], Af[:, 1], rtol=1e-8, atol=1e-9 * scale)
    close(r["B_X"], Bf[:, 0], rtol=1e-8, atol=1e-9 * scale)
    close(r["B_Y"], Bf[:, 1], rtol=1e-8, atol=1e-9 * scale)
    close(r["a2x"], acc["m2"][:, 0], rtol=1e-8, atol=1e-7)
    close(r["a1y"], acc["m1"][:, 1], rtol=1e-8, atol=1e-7)
    e1 = np.column_stack([np.cos(x[:, 0]), np.sin(x[:, 0])])
    e12 = np.column_stack([np.cos(x[:, 0] + x[:, 1]), np.sin(x[:, 0] + x[:, 1])])
    close(r["Ax"], np.sum(Af * e1, -1), rtol=1e-8, atol=1e-9 * scale)
    close(r["By"], cross(e12, Bf), rtol=1e-8, atol=1e-9 * scale)


def test_corrected_dynamics_satisfy_moment_balance(states):
    """Angular momentum balance of forearm+hand about the elbow, and of the whole arm
    about the (fixed) shoulder, with the corrected model: checks M, F and the muscle
    directions together."""
    x, u = states
    p = 0.8
    Pe = P
    _, Bf, acc, qdd, f, ends = independent_reactions(x, u, p)
    q = x[:, :2]
    pos = com_positions(q)
    elbow = humerus_point(q, vec("r3"))
    unit = [(b - a) / np.linalg.norm(b - a, axis=-1, keepdims=True) for a, b in ends]
    gvec = np.array([0.0, Pe["g"]])
    alpha1, alpha12 = qdd[:, 0], qdd[:, 0] + qdd[:, 1]
    # forearm about elbow (reaction B passes through the elbow)
    lhs = (cross(pos["m2"] - elbow, Pe["m2"] * gvec) + cross(pos["m3"] - elbow, Pe["m3"] * gvec)
           + sum(cross(ends[i][1] - elbow, -f[:, i, None] * unit[i]) for i in (1, 2, 3)))
    rhs = (cross(pos["m2"] - elbow, Pe["m2"] * acc["m2"]) + cross(pos["m3"] - elbow, Pe["m3"] * acc["m3"])
           + (Pe["J2"] + Pe["J3"]) * alpha12)
    close(lhs, rhs, rtol=1e-8, atol=1e-7)
    # whole arm about the shoulder (origin)
    ext = sum(cross(pos[k], Pe[k] * gvec) for k in ("m1", "m2", "m3"))
    ext += sum(cross(ends[i][1], -f[:, i, None] * unit[i]) for i in (0, 1, 4))  # ground muscles
    # muscles 3, 4 are internal to the arm: their torques about the shoulder cancel
    rhs = sum(cross(pos[k], Pe[k] * acc[k]) for k in ("m1", "m2", "m3"))
    rhs += Pe["J1"] * alpha1 + (Pe["J2"] + Pe["J3"]) * alpha12
    close(ext, rhs, rtol=1e-8, atol=1e-7)
    # and the whole-arm force balance is A + weights + ground-muscle forces
    r = bl.joint_reactions(x, u, p=p, errata=ALL)
    A = np.column_stack([r["A_X"], r["A_Y"]])
    net = A + sum(Pe[k] * gvec for k in ("m1", "m2", "m3")) + sum(
        -f[:, i, None] * unit[i] for i in (0, 1, 4))  # muscles 1, 2, 5 originate on the ground
    mom = sum(Pe[k] * acc[k] for k in ("m1", "m2", "m3"))
    close(net, mom, rtol=1e-8, atol=1e-9 * (1 + np.abs(A).max()))


def test_reaction_flags_individually(states):
    x, u = states
    p = 0.6
    base = bl.joint_reactions(x, u, p=p)
    # A_Y_a1y: printed A_Y uses a1x instead of a1y
    r = bl.joint_reactions(x, u, p=p, errata=("A_Y_a1y",))
    close(base["A_Y"] - r["A_Y"], P["m1"] * (base["a1x"] - base["a1y"]), rtol=1e-10, atol=1e-9)
    for k in ("A_X", "B_X", "B_Y"):
        close(r[k], base[k], rtol=1e-14)
    # rc1o1_value scales a1 by 0.155/0.15
    r = bl.joint_reactions(x, u, p=p, errata=("rc1o1_value",))
    close(r["a1x"], base["a1x"] * 0.155 / 0.15, rtol=1e-12)
    close(r["B_X"], base["B_X"], rtol=1e-14)
    # accel_physical_time is a no-op at p = 1, not otherwise
    r1 = bl.joint_reactions(x, u, p=1.0, errata=("accel_physical_time",))
    b1 = bl.joint_reactions(x, u, p=1.0)
    for k in b1:
        close(r1[k], b1[k], rtol=1e-14)
    r = bl.joint_reactions(x, u, p=p, errata=("accel_physical_time",))
    assert not np.allclose(r["a1x"], base["a1x"])
    # forearm_absolute_rates changes only the forearm/hand accelerations
    r = bl.joint_reactions(x, u, p=p, errata=("forearm_absolute_rates",))
    close(r["a1x"], base["a1x"], rtol=1e-14)
    close(r["ajy"], base["ajy"], rtol=1e-14)
    assert not np.allclose(r["a2x"], base["a2x"])
    # reaction flags never change the dynamics
    for flag in ("A_Y_a1y", "rc1o1_value", "accel_physical_time", "forearm_absolute_rates"):
        close(bl.state_derivative(x, u, p, errata=(flag,)), bl.state_derivative(x, u, p), rtol=1e-14)


def test_printed_cost_L(states):
    x, u = states
    for err in ((), ALL):
        r = bl.joint_reactions(x, u, p=0.7, errata=err)
        L = bl.reaction_cost_L(x, u, p=0.7, errata=err)
        tens_A = np.where(r["Ax"] < 0, -2 * r["Ax"], 0.0)
        tens_B = np.where(r["Bx"] < 0, -2 * r["Bx"], 0.0)
        exp = 1e-5 * tens_A ** 2 + 4e-5 * r["Ay"] ** 2 + 1.5e-5 * tens_B ** 2 + 1e-4 * r["By"] ** 2
        close(L, exp, rtol=1e-12, atol=1e-14)
        assert np.all(L >= 0)


def test_hanging_arm_static_tension():
    """Arm hanging straight down at rest with no muscle activity: the shoulder carries
    the whole weight as axial TENSION (Ax < 0), no shear; the elbow carries the
    forearm+hand weight, also in tension."""
    x = np.array([[-np.pi / 2, 0.0, 0.0, 0.0]])
    u = np.zeros((1, 5))
    dx = bl.state_derivative(x, u, errata=ALL)
    close(dx, 0.0, atol=1e-10)
    r = bl.joint_reactions(x, u, errata=ALL)
    W = -P["g"] * (P["m1"] + P["m2"] + P["m3"])
    close(r["Ax"], -W, rtol=1e-12)
    close(r["Ay"], 0.0, atol=1e-10)
    close(r["Bx"], P["g"] * (P["m2"] + P["m3"]), rtol=1e-12)
    # the printed A_Y (a1x) coincides here because a1 = 0
    close(bl.joint_reactions(x, u)["Ax"], -W, rtol=1e-12)


def test_every_flag_is_needed(states):
    """Dropping any single flag from ALL_ERRATA breaks agreement with the independent
    graph-based computation (so no flag is redundant)."""
    x, u = states
    p = 0.6
    Af, Bf, _, _, _, _ = independent_reactions(x, u, p)
    Mind = lagrangian_mass_matrix(x[:, :2])
    for flag in ALL:
        err = tuple(f for f in ALL if f != flag)
        if flag in ("M11_r4x_sign", "M12_r4x_sign"):
            assert not np.allclose(bl.mass_matrix(x, errata=err), Mind, rtol=1e-4), flag
        elif flag in ("f4_length", "f5_length"):
            i = 3 if flag == "f4_length" else 4
            fi = bl.muscle_forces(x, u, errata=err)
            assert not np.allclose(fi[:, i], bl.muscle_forces(x, u, errata=ALL)[:, i]), flag
        else:
            r = bl.joint_reactions(x, u, p=p, errata=err)
            got = np.column_stack([r["A_X"], r["A_Y"], r["B_X"], r["B_Y"]])
            exp = np.column_stack([Af, Bf])
            assert not np.allclose(got, exp, rtol=1e-4, atol=1e-3), flag
    # and the printed listing as a whole disagrees
    r = bl.joint_reactions(x, u, p=p)
    assert not np.allclose(r["B_X"], Bf[:, 0], rtol=1e-4)
