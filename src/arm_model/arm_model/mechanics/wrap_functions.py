"""A wrapped segment's length as an opaque function of the equations (issue 9).

The path over a surface (arm_model.graph.wrapping) is a long expression of the segment's
two end points in the surface frame; written out in every equation that uses it, and
differentiated there twice (moment arms, then the Jacobians of the dynamics), it would make
the derivation of a model with four surfaces take hours. So the equations hold

    WrapLength(k, p_x, p_y, p_z, s_x, s_y, s_z)          the segment's length,
    WrapGrad(k, i, p..., s...)                          dL/dx_i,
    WrapHess(k, i, j, p..., s...)                       d2L/dx_i dx_j,

sympy functions whose derivatives are one another (``fdiff``), so sympy's chain rule through
the surface frame's placement stays exact and compact. ``k`` names the surface (a content
hash of its record, the same in every process). Their values come from one *tape* per
surface: the length's common-subexpression form, differentiated forward-mode assignment by
assignment (two passes: gradient, then Hessian), printed as numpy code (vectorised over a
batch, like the rest of the generated code) and expanded into CasADi expressions by the
CasADi backend. Derivatives of third order are never needed (the Jacobians of the
dynamics take the second) and are refused.
"""
from __future__ import annotations

import hashlib
import json

import sympy as sp

from ..errors import GraphError
from . import dag

_SURFACES = {}       # id -> WrapSurface
_TAPES = {}          # id -> Tape


def surface_id(surface):
    """A stable integer name of a surface: the first 12 hex digits of the SHA-1 of its
    record (geometry only)."""
    d = surface.to_dict()
    d.pop("name", None)
    d.pop("node", None)
    d.pop("segments", None)
    text = json.dumps(d, sort_keys=True)
    return int(hashlib.sha1(text.encode()).hexdigest()[:12], 16)


def register(surface):
    """Make a surface known to the wrap functions (in this process); returns its id."""
    k = surface_id(surface)
    _SURFACES.setdefault(k, surface)
    return k


def registered(k):
    k = int(k)
    if k not in _SURFACES:
        raise GraphError(f"wrap surface {k} is not registered in this process (a model's "
                         "artefacts carry their surfaces: load the model to register them)")
    return _SURFACES[k]


class WrapLength(sp.Function):
    """The length of a path segment over surface k (see the module docstring)."""

    nargs = 7

    def fdiff(self, argindex=1):
        if argindex == 1:
            raise GraphError("a wrap length is not a function of its surface's name")
        k, *x = self.args
        return WrapGrad(k, sp.Integer(argindex - 2), *x)

    def _eval_is_real(self):
        return True


class WrapGrad(sp.Function):
    """dL/dx_i of WrapLength(k, x)."""

    nargs = 8

    def fdiff(self, argindex=1):
        if argindex <= 2:
            raise GraphError("a wrap gradient is not a function of its surface's name or "
                             "index")
        k, i, *x = self.args
        a, b = sorted((int(i), argindex - 3))
        return WrapHess(k, sp.Integer(a), sp.Integer(b), *x)

    def _eval_is_real(self):
        return True


class WrapHess(sp.Function):
    """d2L/dx_i dx_j of WrapLength(k, x), i <= j."""

    nargs = 9

    def fdiff(self, argindex=1):
        raise GraphError("third derivatives of a wrapped path length are not provided (the "
                         "equations of motion and their Jacobians need two)")

    def _eval_is_real(self):
        return True


WRAP_FUNCTIONS = {"WrapLength": WrapLength, "WrapGrad": WrapGrad, "WrapHess": WrapHess}


class Tape:
    """The length of one surface's segment and its first two derivatives as a list of
    assignments (symbol, expression) over the inputs x0..x5 = p_x, p_y, p_z, s_x, s_y, s_z
    (the segment's end points in the surface frame)."""

    def __init__(self, surface):
        self.inputs = list(sp.symbols("x0:6", real=True))
        p, s = sp.Matrix(self.inputs[:3]), sp.Matrix(self.inputs[3:])
        straight = sp.sqrt(((s - p).T * (s - p))[0, 0])
        L = sp.Piecewise(*surface.wrapped(p, s), (straight, True))
        names = sp.numbered_symbols("_v", real=True)
        repl, (out,) = sp.cse([L], symbols=names, order="none")
        self.assignments = [(v, e) for v, e in repl]
        self.length = out
        d1, grad_tape = self._forward(self.assignments, names)   # d/dx_i of every symbol
        # the gradient's totals are assignments too, so that the second forward pass carries
        # their derivatives: the Hessian is read off it (every entry a symbol or 0), never a
        # long expression to differentiate or print again
        grad_totals = []
        self.gradient = []
        for i in range(6):
            total = self._total(out, d1, i)
            if total.is_Symbol or total.is_Number:
                self.gradient.append(total)
            else:
                name = next(names)
                grad_totals.append((name, total))
                self.gradient.append(name)
        tape2 = self.assignments + grad_tape + grad_totals
        d2, hess_tape = self._forward(tape2, names)
        zero = [sp.Integer(0)] * 6
        self.hessian = {}
        for i in range(6):
            g = self.gradient[i]
            row = d2.get(g, zero) if g.is_Symbol else zero
            for j in range(i, 6):
                self.hessian[(i, j)] = row[j]
        self.assignments = tape2 + hess_tape

    def _forward(self, tape, names):
        """Forward-mode derivatives of every assigned symbol in the 6 input directions:
        ({symbol: [d/dx_0, ..., d/dx_5]} (0 or a new symbol), the new assignments)."""
        extra = []
        d = {x: [sp.Integer(1) if i == j else sp.Integer(0) for j in range(6)]
             for i, x in enumerate(self.inputs)}
        for v, e in tape:
            if e.is_Boolean or e.is_Relational:
                d[v] = [sp.Integer(0)] * 6
                continue
            deps = [a for a in e.free_symbols if a in d]
            partial = {a: _partial(e, a) for a in deps}
            row = []
            for i in range(6):
                de = sp.Add(*[_times(partial[a], d[a][i]) for a in deps if d[a][i] != 0])
                if de == 0:
                    row.append(sp.Integer(0))
                elif de.is_Symbol or de.is_Number:
                    row.append(de)
                else:
                    name = next(names)
                    extra.append((name, de))
                    row.append(name)
            d[v] = row
        return d, extra

    def _total(self, expr, d, i):
        """d(expr)/dx_i by the chain rule over the tape's symbols (a new assignment)."""
        deps = [a for a in expr.free_symbols if a in d]
        return sp.Add(*[_times(_partial(expr, a), d[a][i]) for a in deps if d[a][i] != 0])


def _partial(expr, symbol):
    """d(expr)/d(symbol), piecewise: the derivative of sign() (DiracDelta, from a second
    derivative of an absolute value) is 0 away from the switch, as every other switch of the
    path is differentiated (module docstring)."""
    d = sp.diff(expr, symbol)
    return d.replace(sp.DiracDelta, lambda *args: sp.Integer(0)) if d.has(sp.DiracDelta) else d


def _times(partial, derivative):
    """partial * derivative, the product taken inside a Piecewise partial's branches: a
    branch whose partial is 0 then gives 0 even where the derivative is NaN (numpy evaluates
    every branch; the NaN of a branch not taken, e.g. acos outside [-1, 1] for a point
    inside the surface, must not reach the one taken)."""
    if isinstance(partial, sp.Piecewise):
        return sp.Piecewise(*[(_times(e, derivative), c) for e, c in partial.args])
    return partial * derivative


def tape(k):
    """The tape of surface k (built once per process)."""
    k = int(k)
    if k not in _TAPES:
        _TAPES[k] = Tape(registered(k))
    return _TAPES[k]


def used_surfaces(exprs):
    """Ids of the surfaces whose wrap functions occur in ``exprs``: a walk of the expression
    DAG that visits each distinct subexpression once (sympy's atoms() walks the tree, which
    for a derived model's shared subexpressions is exponentially larger)."""
    return sorted({int(e.args[0]) for e in dag.subexpressions(exprs)
                   if isinstance(e, (WrapLength, WrapGrad, WrapHess))})


def _needed(assignments, roots):
    """The assignments the expressions ``roots`` depend on, in tape order."""
    defined = {v: e for v, e in assignments}
    need, stack = set(), [s for r in roots for s in sp.sympify(r).free_symbols]
    while stack:
        s = stack.pop()
        if s in need or s not in defined:
            continue
        need.add(s)
        stack.extend(defined[s].free_symbols)
    return [(v, e) for v, e in assignments if v in need]


_NUMPY_SOURCES = {}  # id -> numpy source of its wrap functions


def numpy_source(k, printer):
    """Source of the numpy functions of surface k: ``_wrapL_k``, ``_wrapG_k`` and
    ``_wrapH_k`` of the end points' six coordinate arrays, returning the length, the
    gradient (a tuple of 6) and the Hessian (a dict (i, j) -> array, i <= j). Each keeps its
    last result for the same input arrays (one evaluation of the generated code asks for
    every component of the same call). Printed once per surface and process."""
    k = int(k)
    if k in _NUMPY_SOURCES:
        return _NUMPY_SOURCES[k]
    t = tape(k)
    args = ", ".join(str(x) for x in t.inputs)
    outs = {"L": [t.length], "G": list(t.gradient), "H": list(t.hessian.values())}
    lines = []
    for kind, roots in outs.items():
        body = _needed(t.assignments, roots)
        lines.append(f"def _wrap{kind}_{k}({args}, _memo=[]):")
        same = " and ".join(f"_memo[0][{i}] is {x}" for i, x in enumerate(t.inputs))
        lines.append(f"    if _memo and {same}:")       # (numpy's all() is in scope)
        lines.append("        return _memo[1]")
        lines.append(f"    _in = ({args},)")
        # a point fixed in the surface's frame is a number, not an array: broadcast
        lines.append(f"    {args} = broadcast_arrays({args})")
        lines.append("    with errstate(all='ignore'):")
        for v, e in body:
            lines.append(f"        {v} = {printer.doprint(e)}")
        if kind == "L":
            result = printer.doprint(t.length)
        elif kind == "G":
            result = "(" + ", ".join(printer.doprint(g) for g in t.gradient) + ",)"
        else:
            result = "{" + ", ".join(f"{key!r}: {printer.doprint(h)}"
                                     for key, h in t.hessian.items()) + "}"
        lines.append(f"        _r = {result}")
        lines.append("    _memo[:] = [_in, _r]")
        lines.append("    return _r")
    _NUMPY_SOURCES[k] = "\n".join(lines) + "\n"
    return _NUMPY_SOURCES[k]


def casadi_expand(f, args, convert, memo=None):
    """A wrap function ``f`` (WrapLength/WrapGrad/WrapHess) as a CasADi expression of its six
    converted end-point coordinates ``args``; ``convert(expr, env)`` converts sympy.
    ``memo`` (a dict kept by the caller for one conversion) holds each segment's converted
    tape, so that its length, 6 gradient and 21 Hessian entries share one copy of it."""
    k = int(f.args[0])
    key = (k, tuple(f.args[-6:]))
    memo = {} if memo is None else memo
    if key not in memo:
        t = tape(k)
        env = dict(zip(t.inputs, args))
        for v, e in t.assignments:
            env[v] = convert(e, env)
        memo[key] = (convert(t.length, env), [convert(g, env) for g in t.gradient],
                     {ij: convert(h, env) for ij, h in t.hessian.items()})
    length, gradient, hessian = memo[key]
    if isinstance(f, WrapLength):
        return length
    if isinstance(f, WrapGrad):
        return gradient[int(f.args[1])]
    return hessian[(int(f.args[1]), int(f.args[2]))]
