"""Wrapping surfaces of muscle paths (issue 9): the path lengths against independent
computations (a numerical shortest path over the cylinder, the closed form on a sphere,
OpenSim's own wrapping of arm26's TRI cylinder), the tape's derivatives against finite
differences, the graph's YAML form and bad input."""
from __future__ import annotations

import pathlib
import sys

import numpy as np
import pytest
from scipy.optimize import minimize

from arm_model import codegen
from arm_model.errors import GraphError
from arm_model.graph.opensim_import import document_to_yaml, osim_to_document
from arm_model.graph.wrapping import WrapSurface, surface_from_dict
from arm_model.graph.yaml_format import graph_to_yaml, parse_yaml_graph
from arm_model.mechanics import wrap_functions as wf
from arm_model.model import MODELS_DIR

ARM26 = (MODELS_DIR / "arm26.osim").read_text()


#: a surface of each kind the tapes differentiate
TAPE_SURFACES = [WrapSurface("c", "cylinder", 1, (0.016,)),
                 WrapSurface("cq", "cylinder", 1, (0.01,), quadrant="x", length=0.05),
                 WrapSurface("e", "ellipsoid", 1, (0.025, 0.02, 0.015))]
TAPE_IDS = ["cylinder", "cylinder_quadrant_x", "ellipsoid"]


def _functions(surface):
    k = wf.register(surface)
    ns = {n: v for n, v in vars(np).items() if not n.startswith("_")}
    ns["np"] = np
    exec(wf.numpy_source(k, codegen._Printer()), ns)
    return ns[f"_wrapL_{k}"], ns[f"_wrapG_{k}"], ns[f"_wrapH_{k}"]


def _points(rng, n, scale):
    return rng.normal(0.0, scale, (n, 6))


def _cylinder_brute_force(p, s, R):
    """Shortest P -> cylinder surface -> S path over an infinite cylinder (axis z, radius R)
    by numerical minimisation over the two contact points (angle, height), the helix
    between them, straight parts that must stay outside (penalised where they enter)."""
    u = np.linspace(0.0, 1.0, 101)[:, None]

    def inside(x, y):
        seg = x + u * (y - x)
        return np.clip(R - np.hypot(seg[:, 0], seg[:, 1]), 0.0, None).max()

    def length(v):
        t1, z1, t2, z2 = v
        a = np.array([R * np.cos(t1), R * np.sin(t1), z1])
        b = np.array([R * np.cos(t2), R * np.sin(t2), z2])
        helix = np.hypot(R * (t2 - t1), z2 - z1)
        return (np.linalg.norm(a - p) + helix + np.linalg.norm(s - b)
                + 1e3 * (inside(p, a) + inside(b, s)))
    best = np.inf
    ap, as_ = np.arctan2(p[1], p[0]), np.arctan2(s[1], s[0])
    for turn in (-2 * np.pi, 0.0, 2 * np.pi):
        for sense in (-1, 1):
            v0 = [ap + sense * 0.3, p[2], as_ + turn - sense * 0.3, s[2]]
            r = minimize(length, v0, method="Nelder-Mead",
                         options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 20000})
            best = min(best, r.fun)
    return best


def test_cylinder_path_is_the_shortest_path_round_it():
    """Where it wraps, the closed-form length equals a numerical minimisation over the
    tangent points; where it does not, the straight line (which then misses the
    cylinder)."""
    L, _, _ = _functions(WrapSurface("c", "cylinder", 1, (0.02,)))
    rng = np.random.default_rng(9)
    X = _points(rng, 400, 0.06)
    X = X[(np.hypot(X[:, 0], X[:, 1]) > 0.021) & (np.hypot(X[:, 3], X[:, 4]) > 0.021)]
    ours = L(*X.T)
    straight = np.linalg.norm(X[:, 3:] - X[:, :3], axis=1)
    wrapped = ours > straight + 1e-12
    assert 0.1 < wrapped.mean() < 0.9
    for x in X[wrapped][:25]:
        assert _cylinder_brute_force(x[:3], x[3:], 0.02) == pytest.approx(
            L(*[np.array([v]) for v in x])[0], abs=1e-6)   # 1 um: the sampled penalty
    # a straight segment that is not wrapped stays clear of the cylinder
    t = np.linspace(0, 1, 201)[:, None]
    for x in X[~wrapped][:50]:
        line = x[:3] + t * (x[3:] - x[:3])
        assert np.hypot(line[:, 0], line[:, 1]).min() >= 0.02 - 1e-9


def test_sphere_is_the_great_circle_closed_form():
    """An ellipsoid with equal semi-axes: tangents plus the great-circle arc, exactly."""
    R = 0.02
    L, _, _ = _functions(WrapSurface("s", "ellipsoid", 1, (R, R, R)))
    X = _points(np.random.default_rng(2), 2000, 0.05)
    P, S = X[:, :3], X[:, 3:]
    nP, nS = np.linalg.norm(P, axis=1), np.linalg.norm(S, axis=1)
    ok = (nP > R) & (nS > R)
    phi = np.arccos(np.clip(np.sum(P * S, 1) / (nP * nS), -1, 1))
    with np.errstate(invalid="ignore"):
        dth = phi - np.arccos(R / nP) - np.arccos(R / nS)
    with np.errstate(invalid="ignore"):
        closed = np.where(dth > 0, np.sqrt(nP ** 2 - R ** 2) + np.sqrt(nS ** 2 - R ** 2) + R * dth,
                          np.linalg.norm(S - P, axis=1))
    assert (dth[ok] > 0).mean() > 0.05
    np.testing.assert_allclose(L(*X.T)[ok], closed[ok], atol=1e-14)


@pytest.mark.parametrize("surface", TAPE_SURFACES, ids=TAPE_IDS)
def test_tape_derivatives_equal_finite_differences(surface):
    """The gradient and the Hessian the generated code evaluates (forward-mode over the
    tape) against central differences of the length and of the gradient; finite
    everywhere, also for points inside the surface."""
    L, G, H = _functions(surface)
    X = _points(np.random.default_rng(4), 1500, 0.05)
    g = np.array(G(*X.T))
    h = H(*X.T)
    assert np.isfinite(L(*X.T)).all() and np.isfinite(g).all()
    assert all(np.isfinite(v).all() for v in h.values())
    eps = 1e-7
    for i in range(6):
        e = np.zeros(6)
        e[i] = eps
        fd = (L(*(X + e).T) - L(*(X - e).T)) / (2 * eps)
        # away from the switch (where a difference quotient straddles the two branches)
        assert np.percentile(np.abs(fd - g[i]), 99) < 1e-8
        gp, gm = np.array(G(*(X + e).T)), np.array(G(*(X - e).T))
        for j in range(6):
            a, b = sorted((i, j))
            fdh = (gp[j] - gm[j]) / (2 * eps)
            assert np.percentile(np.abs(fdh - h[(a, b)]), 98) < 1e-6


@pytest.mark.parametrize("surface", TAPE_SURFACES, ids=TAPE_IDS)
def test_casadi_expansion_equals_numpy(surface):
    """The CasADi backend's expansion of the wrap functions (one converted tape shared by
    the length, gradient and Hessian) gives the generated numpy code's values, with no
    NaN, also for points inside the surface."""
    import casadi as ca
    import sympy as sp

    from arm_model.casadi_backend import sympy_to_casadi

    L, G, H = _functions(surface)
    k = sp.Integer(wf.register(surface))
    a = sp.symbols("a0:6", real=True)
    pairs = [(i, j) for i in range(6) for j in range(i, 6)]
    exprs = ([wf.WrapLength(k, *a)] + [wf.WrapGrad(k, sp.Integer(i), *a) for i in range(6)]
             + [wf.WrapHess(k, sp.Integer(i), sp.Integer(j), *a) for i, j in pairs])
    xs = ca.SX.sym("x", 6)
    f = ca.Function("f", [xs], [ca.vertcat(*sympy_to_casadi(exprs, {a[i]: xs[i]
                                                                     for i in range(6)}))])
    X = _points(np.random.default_rng(8), 400, 0.03)
    h = H(*X.T)
    expected = np.vstack([L(*X.T), np.array(G(*X.T))] + [h[ij] for ij in pairs])
    got = np.array(f.map(len(X))(X.T))
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


def test_arm26_tri_cylinder_equals_opensim():
    """arm26's TRI cylinder (on the humerus at the elbow, quadrant all) wraps TRIlat, TRImed
    and BRA: their lengths equal OpenSim's with only that surface active."""
    bench = pathlib.Path(__file__).resolve().parents[3] / "bench"
    sys.path.insert(0, str(bench))
    import opensim_reference as orf
    from wrap_crosscheck import lengths_function
    if not orf.available():
        pytest.skip("opensim is in requirements.txt")
    rng = np.random.default_rng(26)
    Q = np.column_stack([rng.uniform(-1.5707963, 3.14159265, 300),
                         rng.uniform(0.0, 2.26892803, 300)])
    out = orf.OpenSimReference(MODELS_DIR / "arm26.osim", wraps=["TRI"]).evaluate(
        Q, np.zeros_like(Q), np.full((len(Q), 6), 0.5))
    ref0 = orf.OpenSimReference(MODELS_DIR / "arm26.osim", wraps=False).evaluate(
        Q, np.zeros_like(Q), np.full((len(Q), 6), 0.5))
    ours = lengths_function({"TRI"})[0](Q)
    cols = [1, 2, 5]                                   # TRIlat, TRImed, BRA
    assert (out["lengths"][:, cols] > ref0["lengths"][:, cols] + 1e-6).mean() > 0.2
    np.testing.assert_allclose(ours[:, cols], out["lengths"][:, cols], atol=1e-4)


def test_wrap_surfaces_in_the_yaml_form_and_bad_ones():
    doc = osim_to_document(ARM26, source="arm26.osim")
    bic = next(e for e in doc["edges"] if e.get("wraps") and
               e["wraps"][0]["name"] == "BIClonghh")
    assert bic["wraps"][0]["surface"] == "ellipsoid" and bic["wraps"][0]["segments"] == [2]
    assert bic["wraps"][0]["quadrant"] == "-y"
    graph, controls, _ = parse_yaml_graph(document_to_yaml(doc))
    again, _, _ = parse_yaml_graph(graph_to_yaml(graph, controls))
    before = [e.component.wraps for e in graph.edges if hasattr(e.component, "wraps")]
    after = [e.component.wraps for e in again.edges if hasattr(e.component, "wraps")]
    assert before == after and any(before)
    ok = {"name": "w", "surface": "cylinder", "node": 2, "radius": 0.01}
    assert surface_from_dict(ok).size == (0.01,)
    for change, message in (({"radius": -1}, "radius must be > 0"),
                            ({"surface": "torus"}, "surface must be one of"),
                            ({"quadrant": "q"}, "quadrant must be one of"),
                            ({"quadrant": "z"}, "cannot be along its axis"),
                            ({"colour": "red"}, "unknown key 'colour'"),
                            ({"rotation": [0, "a", 0]}, "rotation must be a number"),
                            ({"rotation": [2 ** 70, 0, 0]}, None),
                            ({"rotation": [0, 0]}, "rotation must be 3 finite"),
                            ({"translation": [0, float("nan"), 0]},
                             "translation must be a finite number"),
                            ({"radius": [1, 2]}, "a cylinder needs radius"),
                            ({"length": 2 ** 70}, None),
                            ({"length": -1}, r"length \(0: infinite\) must be >= 0"),
                            ({"node": 2 ** 70}, "node must be an integer from 0 to"),
                            ({"segments": [0]}, "segments must be an integer from 1"),
                            ({"quadrant": ["x"]}, "quadrant must be one of")):
        if message is None:        # a large but finite number is a number: accepted
            surface_from_dict({**ok, **change}, "wraps[0]")
            continue
        with pytest.raises(GraphError, match=message):
            surface_from_dict({**ok, **change}, "wraps[0]")
    text = document_to_yaml(doc).replace('"node": ', '"node": ')
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if "BIClonghh" in line)
    lines[i] = lines[i].replace("segments: [2]", "segments: [20]")
    with pytest.raises(GraphError, match="wrap surface 'BIClonghh': segment 20, but the path "
                                         "has 8"):
        parse_yaml_graph("\n".join(lines))[0].spanning_tree()


def test_osim_wrap_objects_refused_or_ignored():
    torus = ARM26.replace("<WrapCylinder name=\"TRI\">", "<WrapTorus name=\"TRI\">", 1)
    i = torus.index("<WrapTorus name=\"TRI\">")
    j = torus.index("</WrapCylinder>", i)
    torus = torus[:j] + "</WrapTorus>" + torus[j + len("</WrapCylinder>"):]
    with pytest.raises(GraphError, match="WrapTorus TRI on r_humerus: wrap type WrapTorus is "
                                         "not supported"):
        osim_to_document(torus, source="arm26.osim")
    doc = osim_to_document(torus, source="arm26.osim", wrap="ignore")
    assert "wrapping ignored: TRIlong/TRI" in doc["model"]["description"]
    assert not any(e.get("wraps") for e in doc["edges"])
    bad = ARM26.replace("<range>2 3</range>", "<range>3 30</range>")
    with pytest.raises(GraphError, match="range 3 30 is not a span of the path's 9 points"):
        osim_to_document(bad, source="arm26.osim")
