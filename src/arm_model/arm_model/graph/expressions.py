"""Expressions in graph files, turned into sympy.

Both graph formats write component data as Maple-like expressions: ``r1``, ``-r2``, ``r1[x]``,
``T[1](t)``, ``f20(t)``, ``0.5*m1``. Indexed names become plain symbols (``r1[x]`` -> ``r1x``,
``T[1]`` -> ``T1``); a name applied to ``t`` is a time function, i.e. a control input of the
model (``T[1](t)`` -> control ``T1``). Every identifier becomes a real sympy Symbol (so that
names such as ``beta`` or ``E`` are never taken for sympy's functions and constants).
"""
from __future__ import annotations

import math
import re

import sympy as sp
from sympy.parsing.sympy_parser import parse_expr

_INDEXED = re.compile(r"([A-Za-z_]\w*)\s*\[\s*(\w+)\s*\]")
_TIME_FUNCTION = re.compile(r"([A-Za-z_]\w*)\s*\(\s*t\s*\)")
_IDENT = re.compile(r"[A-Za-z_]\w*")
_ALLOWED = re.compile(r"^[\w\s\.\+\-\*/\^\(\)]*$")
_FUNCTIONS = {"sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "sqrt": sp.sqrt, "exp": sp.exp,
              "abs": sp.Abs, "Pi": sp.pi, "pi": sp.pi}


def symbol(name):
    """The graph's symbol called ``name`` (all graph quantities are real)."""
    return sp.Symbol(name, real=True)


def to_sympy(text, controls=None):
    """Convert one expression of a graph file to sympy.

    ``controls``, when given, is a set that collects the names of time functions found.
    Raises ValueError with the offending text when it is not an expression.
    """
    if isinstance(text, bool):
        raise ValueError(f"{text!r} is not an expression (a number or a formula expected)")
    if isinstance(text, (int, float)):
        if isinstance(text, float) and not math.isfinite(text):
            raise ValueError(f"{text!r} is not a finite number")
        return sp.Integer(text) if isinstance(text, int) else sp.Float(text)
    if isinstance(text, sp.Basic):
        return text
    src = str(text).strip()
    if not src:
        raise ValueError("empty expression")
    src = _INDEXED.sub(lambda m: m.group(1) + m.group(2), src)

    def time_function(m):
        if controls is not None:
            controls.add(m.group(1))
        return m.group(1)

    src = _TIME_FUNCTION.sub(time_function, src)
    if not _ALLOWED.match(src):
        raise ValueError(f"not an expression: {text!r}")
    if len(src) > MAX_LENGTH:
        raise ValueError(f"expression of {len(src)} characters (at most {MAX_LENGTH}): "
                         f"{src[:40]!r}...")
    names = {n: (_FUNCTIONS[n] if n in _FUNCTIONS else symbol(n)) for n in _IDENT.findall(src)
             if not n[0].isdigit()}
    try:
        # parsed without evaluation first: 9^9^9 would otherwise be computed (for ever)
        tree = parse_expr(src.replace("^", "**"), local_dict=names, evaluate=False)
    except Exception as exc:  # sympy raises many types on bad syntax
        raise ValueError(f"not an expression: {text!r} ({exc.__class__.__name__})") from None
    _check_powers(tree, text)
    try:
        value = parse_expr(src.replace("^", "**"), local_dict=names, evaluate=True)
    except Exception as exc:  # noqa: BLE001
        raise ValueError(f"not an expression: {text!r} ({exc.__class__.__name__})") from None
    if not isinstance(value, sp.Expr) or value.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise ValueError(f"not a finite expression: {text!r}")
    return value


MAX_LENGTH = 4000        # characters of one expression
MAX_DIGITS = 400         # digits of an exact power of numbers (|exponent| * log10|base|)


def _check_powers(tree, text):
    """Refuse exact powers of numbers whose value would have more than ``MAX_DIGITS`` digits
    (innermost first, so that every exponent evaluated here is already known to be small);
    powers with symbols or floats stay symbolic or floating-point, and are bounded."""
    for node in sp.postorder_traversal(tree):
        if not isinstance(node, sp.Pow):
            continue
        base, exp = node.args
        if not (base.is_number and exp.is_number):
            continue
        b, e = base.doit(), exp.doit()
        if not (e.is_Rational and b.is_Rational) or b == 0:
            continue
        digits = abs(float(e)) * abs(math.log10(abs(float(b)))) if abs(e) < 10 ** 300 \
            else math.inf
        if digits > MAX_DIGITS:
            raise ValueError(f"power too large in {text!r}: {base}^{exp} has about "
                             f"{digits:.3g} digits (at most {MAX_DIGITS})")
