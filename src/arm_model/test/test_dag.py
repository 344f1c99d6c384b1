"""arm_model.mechanics.dag: substitution and storage over the expression DAG give the same
expressions as sympy's tree walks, and stay small where the tree is exponential."""
import random

import sympy as sp

from arm_model.mechanics import dag

x, y, z, t = sp.symbols("x y z t", real=True)


def _random_expression(rng, depth):
    if depth == 0:
        return rng.choice([x, y, z, sp.Float(rng.uniform(-2, 2)), sp.Integer(rng.randint(1, 4))])
    a, b = _random_expression(rng, depth - 1), _random_expression(rng, depth - 1)
    op = rng.randrange(6)
    if op == 0:
        return a + b
    if op == 1:
        return a * b
    if op == 2:
        return sp.sin(a) + sp.cos(b)
    if op == 3:
        return sp.sqrt(a * a + 1) * b
    if op == 4:
        return sp.Piecewise((a, b > 0), (b, True))
    return sp.Abs(a) ** sp.Rational(1, 3) - b


def test_xreplace_equals_sympy_xreplace():
    rng = random.Random(5)
    memo = {}
    mapping = {x: t + 1, z: sp.cos(t)}
    for _ in range(60):
        e = _random_expression(rng, rng.randint(1, 5))
        assert dag.xreplace(e, mapping, memo) == e.xreplace(mapping)
    M = sp.Matrix([[x * y, sp.sin(z)], [x + z, 3]])
    assert dag.xreplace_matrix(M, mapping) == M.xreplace(mapping)


def test_free_symbols_equal_sympy_free_symbols():
    rng = random.Random(7)
    exprs = [_random_expression(rng, rng.randint(0, 5)) for _ in range(40)]
    for e in exprs:
        assert dag.free_symbols([e]) == e.free_symbols
    assert dag.free_symbols(exprs) == set().union(*(e.free_symbols for e in exprs))


def test_pack_round_trip():
    """Unpacked and substituted back, every group's expressions equal the originals."""
    rng = random.Random(6)
    groups = {"a": [_random_expression(rng, 4) for _ in range(5)],
              "b": [_random_expression(rng, 3) for _ in range(3)], "empty": []}
    definitions, back = dag.unpack(dag.pack(groups))
    assert set(back) == set(groups)
    values = {}
    for sym, e in definitions:
        values[sym] = e.xreplace(values)
    for name, exprs in groups.items():
        assert len(back[name]) == len(exprs)
        for original, packed in zip(exprs, back[name]):
            assert sp.simplify(packed.xreplace(values) - original) == 0


def test_shared_expression_stays_small():
    """e_{k+1} = e_k^2 + sin(e_k): a tree that doubles per level over a DAG that grows by a
    few nodes. The DAG walks agree with a direct evaluation, and the packed text is a small
    fraction of sympy's srepr of the tree."""
    import math

    e, v = x, 0.1
    for _ in range(14):
        e = e * e + sp.sin(e)
        v = v * v + math.sin(v)
    r = dag.xreplace(e, {x: sp.Float(0.1)})
    assert abs(float(r) - v) < 1e-9 * max(1.0, abs(v))
    packed = dag.pack({"e": [e]})
    text = sum(len(t) for _, t in packed["definitions"]) + len(packed["groups"]["e"][0])
    assert len(packed["definitions"]) <= 14
    assert text * 100 < len(sp.srepr(e))


def test_jacobian_equals_sympys_derivatives():
    """dag.jacobian against sympy's diff, entry by entry, on random expressions with sums,
    products, powers, functions, Abs (sympy's own rule) and Piecewise: equal at random
    points (the forms may differ, the values may not)."""
    import numpy as np

    rng = random.Random(11)
    exprs = [_random_expression(rng, rng.randint(1, 4)) for _ in range(40)]
    exprs += [x ** y, sp.exp(x * z) / (1 + y * y), sp.atan2(y, x + 3), sp.Integer(4)]
    J = dag.jacobian(exprs, [x, y, z])
    assert J.shape == (len(exprs), 3)
    ref = sp.Matrix(exprs).jacobian([x, y, z])
    f = sp.lambdify((x, y, z), J, "numpy")
    g = sp.lambdify((x, y, z), ref, "numpy")
    pts = np.random.default_rng(2).uniform(0.2, 1.5, (25, 3))
    with np.errstate(all="ignore"):
        a = np.array([np.asarray(f(*p), dtype=float) for p in pts])
        b = np.array([np.asarray(g(*p), dtype=float) for p in pts])
    assert np.isfinite(b).mean() > 0.9
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12, equal_nan=True)
    assert dag.jacobian([x * y], [t]) == sp.Matrix([[0]])


def test_jacobian_stays_small_where_the_tree_is_exponential():
    """A chain where each level uses the previous one twice: the tree doubles per level,
    the DAG grows by one node. Forty levels: sympy's tree walks would visit 2^40 nodes."""
    e = x
    for _ in range(40):
        e = sp.sin(e) * sp.cos(e) + y
    J = dag.jacobian([e], [x, y])
    assert len(list(dag.subexpressions(list(J)))) < 2000
