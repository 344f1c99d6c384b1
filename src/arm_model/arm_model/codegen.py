"""Code generation: symbolic equations of motion to numpy functions vectorised over a batch.

Each group of expressions is reduced by common-subexpression elimination (sympy.cse) and
printed as the body of a plain Python function whose inputs are arrays of shape (B,) per
state/control component and scalars per parameter, so one call evaluates a whole batch of
states (a GA population, a trajectory). The generated source is kept (``.source``) for
inspection and so that the functions survive pickling into worker processes.
"""
from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from .mechanics import wrap_functions


class _Printer(NumPyPrinter):
    """NumPy printer that names symbols by ``names`` (sympy Symbol -> text): renaming the
    inputs at print time, not by substitution, keeps the expressions' DAG intact (a tree walk
    of arm26's reactions takes minutes, see arm_model.mechanics.dag)."""

    def __init__(self, names=None):
        super().__init__({"fully_qualified_modules": False, "inline": True,
                          "allow_unknown_functions": False})
        self._names = dict(names or {})

    def _print_Symbol(self, expr):
        name = self._names.get(expr)
        return name if name is not None else super()._print_Symbol(expr)

    # the wrapped-segment functions (arm_model.mechanics.wrap_functions): calls of the
    # helper functions generate() puts in front of the source
    def _print_WrapLength(self, expr):
        k, *x = expr.args
        return f"_wrapL_{int(k)}({', '.join(self._print(a) for a in x)})"

    def _print_WrapGrad(self, expr):
        k, i, *x = expr.args
        return f"_wrapG_{int(k)}({', '.join(self._print(a) for a in x)})[{int(i)}]"

    def _print_WrapHess(self, expr):
        k, i, j, *x = expr.args
        return (f"_wrapH_{int(k)}({', '.join(self._print(a) for a in x)})"
                f"[({int(i)}, {int(j)})]")

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.as_base_exp()
        if exp == sp.Rational(1, 2):
            return f"np.sqrt({self._print(base)})"
        if exp == -1:
            return f"(1.0/{self.parenthesize(base, 0)})"
        if exp == 2 and not base.is_Atom:
            b = self._print(base)
            return f"(({b})*({b}))"
        if exp == 2:
            return f"({self._print(base)}*{self._print(base)})"
        return super()._print_Pow(expr, rational=rational)


def generate(name, inputs, outputs, cse=True):
    """Source of ``def name(<inputs>): return (<outputs>)``.

    ``inputs``: list of (argument name, list of sympy symbols); an argument whose list has
    more than one symbol (or a list marked as vector) is unpacked column-wise: ``x[..., i]``.
    Scalar-parameter arguments are passed as a 1-D array ``p`` and unpacked ``p[i]``.
    ``outputs``: list of (shape tuple, flat list of expressions). Each output is returned as
    an array of shape (B, *shape).
    """
    lines = [f"def {name}({', '.join(arg for arg, _ in inputs)}):"]
    rename = {}
    for arg, symbols in inputs:
        for i, s in enumerate(symbols):
            safe = f"{arg}_{i}"
            rename[s] = safe
            lines.append(f"    {safe} = {arg}[..., {i}]" if arg != "p" else
                         f"    {safe} = {arg}[{i}]")
    printer = _Printer(rename)
    flat = []
    for _, exprs in outputs:
        flat += [sp.sympify(e) for e in exprs]
    batch_ref = next((f"{arg}[..., 0]" for arg, symbols in inputs if arg != "p" and symbols),
                     None)
    if cse:
        replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("_c"), order="none")
    else:
        replacements, reduced = [], flat
    for sym, expr in replacements:
        lines.append(f"    {sym} = {printer.doprint(expr)}")
    lines.append(f"    _shape = np.shape({batch_ref})" if batch_ref else "    _shape = ()")
    k = 0
    names = []
    for j, (shape, exprs) in enumerate(outputs):
        out = f"_out{j}"
        names.append(out)
        lines.append(f"    {out} = np.empty(_shape + {tuple(shape)!r})")
        for idx in np.ndindex(*shape) if shape else [()]:
            expr = reduced[k]
            k += 1
            sub = ", ".join(str(i) for i in idx)
            target = f"{out}[..., {sub}]" if sub else f"{out}[...]"
            lines.append(f"    {target} = {printer.doprint(expr)}")
    lines.append(f"    return ({', '.join(names)},)")
    helpers = [wrap_functions.numpy_source(k, _Printer())
               for k in wrap_functions.used_surfaces(flat)]
    return "".join(helpers) + "\n".join(lines) + "\n"


def compile_source(source, name):
    """Execute generated source and return the function object ``name``."""
    namespace = {k: v for k, v in vars(np).items() if not k.startswith("_")}
    namespace["np"] = np
    exec(compile(source, f"<arm_model generated {name}>", "exec"), namespace)
    return namespace[name]
