"""Derived expressions as DAGs: substitution and storage that visit each distinct
subexpression once.

sympy's ``xreplace``, ``srepr`` and ``str`` walk an expression as a *tree*. The equations of
a model with long muscle paths over tilted axes (arm26: 32 path points behind two rotations
with float axes, reactions that hold second derivatives of every point) share their
subexpressions so heavily that the tree is orders of magnitude larger than the DAG of
distinct subexpressions: arm26's reactions print to gigabytes of ``srepr`` text, and the
tree walks took 20 of the 25 minutes of its derivation. The functions here work on the DAG:

- :func:`xreplace` substitutes with a memo of every subexpression already rebuilt, and
  :func:`subexpressions` visits each distinct subexpression once (:func:`free_symbols`,
  the wrap surfaces an expression uses);
- :func:`jacobian` differentiates with a memo of every subexpression already
  differentiated, and of the variables each one contains (sympy's ``diff`` walks the tree
  and recomputes ``free_symbols`` at every node: with arm26's wrapping surfaces the
  reactions' Jacobians took half of its derivation);
- :func:`pack` stores groups of expressions as a common-subexpression form (``sympy.cse``,
  which is DAG-aware) of small ``srepr`` texts, and :func:`unpack` reads it back.

This module owns that stored layout (the ``expressions`` of a model's artefacts, read by
:mod:`arm_model.casadi_backend`).
"""
from __future__ import annotations

import sympy as sp

#: prefix of the common-subexpression symbols of :func:`pack`
DEFINITION_PREFIX = "_dag"


def xreplace(expr, mapping, memo=None):
    """``expr.xreplace(mapping)`` for scalar expressions, each distinct subexpression rebuilt
    once (``memo``: a dict shared between calls over expressions that share terms)."""
    memo = {} if memo is None else memo

    def walk(e):
        out = memo.get(e)
        if out is not None:
            return out
        if e in mapping:
            out = mapping[e]
        elif not e.args:
            out = e
        else:
            args = tuple(walk(a) for a in e.args)
            out = e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e
        memo[e] = out
        return out

    return walk(sp.sympify(expr))


def xreplace_matrix(matrix, mapping, memo=None):
    """:func:`xreplace` over every entry of a sympy Matrix (one memo for all entries)."""
    memo = {} if memo is None else memo
    M = sp.Matrix(matrix)
    return M.applyfunc(lambda e: xreplace(e, mapping, memo))


def subexpressions(exprs):
    """Every distinct subexpression of a list of expressions, each yielded once (a walk of
    the DAG, not of the tree)."""
    seen = set()
    stack = [sp.sympify(e) for e in exprs]
    while stack:
        e = stack.pop()
        if e in seen:
            continue
        seen.add(e)
        yield e
        stack.extend(e.args)


def free_symbols(exprs):
    """The free symbols of a list of expressions, each distinct subexpression visited once
    (``expr.free_symbols`` unions over the tree)."""
    return {e for e in subexpressions(exprs) if e.is_Symbol}


def jacobian(exprs, variables):
    """The matrix d(exprs[i])/d(variables[j]) (a list of scalar expressions, a list of
    symbols), each distinct subexpression differentiated once per variable. The rules are
    sympy's own (sum, product, power, Piecewise branch by branch with its conditions kept,
    a function's ``fdiff`` by the chain rule); a kind of node with a rule of its own
    (``_eval_derivative``: Abs, Derivative, ...) is differentiated by sympy."""
    exprs = [sp.sympify(e) for e in exprs]
    variables = list(variables)
    deps = _dependencies(exprs, set(variables))
    columns = []
    for v in variables:
        memo = {}
        columns.append([_diff(e, v, deps, memo) for e in exprs])
    return sp.Matrix(len(exprs), len(variables), lambda i, j: columns[j][i])


def _dependencies(exprs, variables):
    """{subexpression: frozenset of the ``variables`` in it}, each visited once."""
    deps = {}
    stack = [(e, False) for e in exprs]
    while stack:
        e, ready = stack.pop()
        if e in deps:
            continue
        if ready:
            inside = {e} if e in variables else set()
            for a in e.args:
                inside |= deps[a]
            deps[e] = frozenset(inside)
        else:
            stack.append((e, True))
            stack.extend((a, False) for a in e.args if a not in deps)
    return deps


_SYMPY_RULE = sp.Function._eval_derivative


def _diff(e, v, deps, memo):
    if v not in deps[e]:
        return sp.S.Zero
    if e == v:
        return sp.S.One
    out = memo.get(e)
    if out is not None:
        return out
    args = e.args
    if e.is_Add:
        out = sp.Add(*[_diff(a, v, deps, memo) for a in args])
    elif e.is_Mul:
        out = sp.Add(*[sp.Mul(*args[:i], _diff(a, v, deps, memo), *args[i + 1:])
                       for i, a in enumerate(args) if v in deps[a]])
    elif e.is_Pow:
        base, exp = args
        out = e * (_diff(exp, v, deps, memo) * sp.log(base)
                   + _diff(base, v, deps, memo) * exp / base)
    elif isinstance(e, sp.Piecewise):
        out = sp.Piecewise(*[(_diff(x, v, deps, memo), c) for x, c in args])
    elif isinstance(e, sp.Function) and type(e)._eval_derivative is _SYMPY_RULE:
        terms = []
        for i, a in enumerate(args):
            if v not in deps[a]:
                continue
            try:
                partial = e.fdiff(i + 1)
            except sp.ArgumentIndexError:
                partial = sp.Function.fdiff(e, i + 1)
            terms.append(partial * _diff(a, v, deps, memo))
        out = sp.Add(*terms)
    else:
        out = e.diff(v)
    memo[e] = out
    return out


def pack(groups):
    """Groups of expressions (name -> list) as ``{"definitions": [[symbol, srepr], ...],
    "groups": {name: [srepr, ...]}}``: the definitions in order of use (each may refer to
    earlier ones), the groups' expressions in terms of them."""
    names = list(groups)
    flat, sizes = [], []
    for name in names:
        exprs = [sp.sympify(e) for e in groups[name]]
        flat += exprs
        sizes.append(len(exprs))
    replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols(DEFINITION_PREFIX),
                                   order="none")
    out, k = {}, 0
    for name, size in zip(names, sizes):
        out[name] = [sp.srepr(e) for e in reduced[k:k + size]]
        k += size
    return {"definitions": [[s.name, sp.srepr(e)] for s, e in replacements], "groups": out}


def unpack(packed, local_names=None):
    """:func:`pack`'s layout back as ``(definitions, groups)``: a list of (Symbol, expr) in
    order, and name -> list of expressions (in terms of the definition symbols).
    ``local_names``: extra names for parsing (e.g. the wrap functions)."""
    local_names = dict(local_names or {})

    def parse(text):
        return sp.sympify(text, locals=local_names)

    definitions = [(sp.Symbol(name), parse(text)) for name, text in packed["definitions"]]
    groups = {name: [parse(t) for t in texts] for name, texts in packed["groups"].items()}
    return definitions, groups
