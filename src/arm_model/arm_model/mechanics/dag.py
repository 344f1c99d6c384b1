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
