"""The model's derived equations as CasADi functions (symbolic, exact derivatives of any order).

The numpy code of :mod:`arm_model.codegen` serves batches; optimal-control transcriptions that
hand a nonlinear program to IPOPT need the same equations as a CasADi graph, so that
Jacobians and Hessians of the whole program come from automatic differentiation of the very
expressions the model was derived with (no finite differences, no second implementation).

    cm = casadi_model(model)            # cached on the model
    xdot = cm.dynamics(x, u, p)         # [q'; M(q)^-1 F(q, q', u)]        (eq. 2.6, 2.10)
                                        # (+ da/dt with activation dynamics: x = [q, q', a])
    R = cm.reactions(x, u, p)           # joint reactions, (joints*3,)    (section 4.2.1)
    F = cm.forcing(x, u, p)             # F(q, q', u) of M(q) q'' = F       (eq. 2.6)
    pos, vel = cm.end_effector(x, p)    # phi of eq. 4.6

The conversion walks sympy's expression trees after common-subexpression elimination
(``sympy.cse``), so shared terms become shared CasADi nodes. One deliberate difference from
the numpy code: fractional powers of an absolute value, |z|^a, are taken of
max(|z|, 1e-24) (value changed by at most 1e-12 for a = 1/2), so that their derivatives
stay finite where eq. 2.1's slope is infinite (a gradient-based solver stops on NaN there).
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from .errors import ModelError
from .mechanics import dag
from .mechanics.wrap_functions import (WRAP_FUNCTIONS, WrapGrad, WrapHess, WrapLength,
                                       casadi_expand)

ABS_POWER_FLOOR = 1e-24
_WRAP_MEMO = ("wrap tapes",)    # the key of the converted wrap tapes in a conversion's env

_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.Abs: ca.fabs, sp.sign: ca.sign, sp.tanh: ca.tanh, sp.asin: ca.asin,
    sp.acos: ca.acos, sp.atan: ca.atan, sp.sinh: ca.sinh, sp.cosh: ca.cosh,
}


def _convert(expr, env):
    """One sympy expression -> CasADi, symbols looked up in ``env`` (sympy Symbol -> SX)."""
    if expr in env:
        return env[expr]
    if expr.is_Symbol:
        raise ModelError(f"symbol {expr} has no value in the CasADi conversion")
    if expr.is_Number:
        return float(expr)
    if expr is sp.true:
        return 1.0
    if expr is sp.false:
        return 0.0
    if expr.is_NumberSymbol:
        return float(expr)
    args = [_convert(a, env) for a in expr.args] if not expr.is_Piecewise else None
    if expr.is_Add:
        out = args[0]
        for a in args[1:]:
            out = out + a
        return out
    if expr.is_Mul:
        out = args[0]
        for a in args[1:]:
            out = out * a
        return out
    if expr.is_Pow:
        base, exponent = args
        e = expr.args[1]
        if e == sp.Rational(1, 2):
            return ca.sqrt(base)
        if e.is_Integer:
            return ca.constpow(base, float(e)) if int(e) != -1 else 1.0 / base
        return ca.power(base, exponent)
    func = expr.func
    if isinstance(expr, (WrapLength, WrapGrad, WrapHess)):
        return casadi_expand(expr, args[-6:], _convert, env.setdefault(_WRAP_MEMO, {}))
    if func in _UNARY:
        return _UNARY[func](args[0])
    if func is sp.atan2:
        return ca.atan2(args[0], args[1])
    if func is sp.Heaviside:
        return ca.if_else(args[0] > 0, 1.0, ca.if_else(args[0] < 0, 0.0, 0.5))
    if func is sp.Max:
        out = args[0]
        for a in args[1:]:
            out = ca.fmax(out, a)
        return out
    if func is sp.Min:
        out = args[0]
        for a in args[1:]:
            out = ca.fmin(out, a)
        return out
    if isinstance(expr, (sp.And, sp.Or)):
        op = ca.logic_and if isinstance(expr, sp.And) else ca.logic_or
        out = args[0]
        for a in args[1:]:
            out = op(out, a)
        return out
    if isinstance(expr, sp.Not):
        return ca.logic_not(args[0])
    if expr.is_Relational:
        a, b = args
        return {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b,
                "==": a == b, "!=": a != b}[expr.rel_op]
    if expr.is_Piecewise:
        out = None
        for value, cond in reversed(expr.args):
            v = _convert(value, env)
            out = v if out is None or cond is sp.true else ca.if_else(_convert(cond, env),
                                                                     v, out)
        return out
    raise ModelError(f"the CasADi backend cannot convert {func.__name__} (in {expr})")


def _floor_abs_powers(expr, abs_symbols):
    """|z|^a with a fractional (eq. 2.1's force-length and force-velocity factors) has an
    infinite slope at z = 0, where its chain rule gives inf * 0 = NaN: taken of
    max(|z|, FLOOR) it has the same value to FLOOR^a and a finite derivative everywhere.
    ``abs_symbols``: definition symbols that stand for terms holding an absolute value."""
    def floored(z):
        if not z.is_Pow or z.args[1].is_Integer:
            return False
        base = z.args[0]
        return base.has(sp.Abs) or bool(base.free_symbols & abs_symbols)

    return sp.sympify(expr).replace(floored, lambda z: sp.Pow(
        sp.Max(z.args[0], sp.Float(ABS_POWER_FLOOR), evaluate=False), z.args[1]))


def sympy_to_casadi(exprs, env, definitions=()):
    """A list of sympy expressions -> list of CasADi expressions over the symbols of ``env``.
    ``definitions``: (symbol, expression) pairs in order (arm_model.mechanics.dag.unpack)
    that the expressions and later definitions refer to; each becomes one shared node."""
    env = dict(env)
    abs_symbols = set()
    for sym, e in definitions:
        if e.has(sp.Abs) or e.free_symbols & abs_symbols:
            abs_symbols.add(sym)
        env[sym] = _convert(_floor_abs_powers(e, abs_symbols), env)
    exprs = [_floor_abs_powers(e, abs_symbols) for e in exprs]
    replacements, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_cse"),
                                   order="none")
    for sym, e in replacements:
        env[sym] = _convert(e, env)
    return [_convert(e, env) for e in reduced]


class CasadiModel:
    """CasADi functions of one :class:`arm_model.model.ArmModel` (inputs x (2n,), u (m,),
    p (the model's parameter vector, ``model.parameter_names`` order))."""

    def __getstate__(self):
        """Pickled as CasADi's own serialisation of its functions: a worker process that
        receives the model gets them without re-parsing the expressions (0.2 s for the
        planar arm in every worker of every solve)."""
        return {k: (v.serialize() if isinstance(v, ca.Function) else v)
                for k, v in self.__dict__.items()}

    def __setstate__(self, state):
        self.__dict__.update({k: (ca.Function.deserialize(v)
                                  if k in self._FUNCTIONS and v is not None else v)
                              for k, v in state.items()})

    _FUNCTIONS = ("dynamics", "reactions", "end_effector", "forcing")

    def __init__(self, model):
        ex = model._art.get("expressions")
        if ex is None or "packed" not in ex:
            raise ModelError(f"model {model.name} was generated without packed expressions; "
                             "clear the model cache (ARM_MODEL_CACHE)")

        def parse(texts):
            return [sp.sympify(t, locals=WRAP_FUNCTIONS) for t in texts]

        n, m, n_a = model.n_q, model.n_u, model.n_a
        q, qd, qdd, u, p = (parse(ex[key]) for key in ("q", "qd", "qdd", "u", "p"))
        definitions, groups = dag.unpack(ex["packed"], WRAP_FUNCTIONS)
        # with activation dynamics (arm_model.mechanics.activation) x = [q, q', a], the
        # controls are excitations, the equations see the activations in their place, and the
        # parameter vector has the law's parameters after the mechanics' (model.parameter_names)
        n_p = len(model.parameter_names)
        self.n_q, self.n_x, self.n_u, self.n_p = n, 2 * n + n_a, m, n_p
        x_s = ca.SX.sym("x", 2 * n + n_a)
        u_s = ca.SX.sym("u", m)
        p_s = ca.SX.sym("p", n_p)
        qdd_s = ca.SX.sym("qdd", n)
        inputs = [u_s[i] for i in range(m)]
        for j, col in enumerate(model._act_cols):
            inputs[int(col)] = x_s[2 * n + j]
        env = {s: x_s[i] for i, s in enumerate(q)}
        env.update({s: x_s[n + i] for i, s in enumerate(qd)})
        env.update({s: inputs[i] for i, s in enumerate(u)})
        env.update({s: p_s[i] for i, s in enumerate(p)})
        env.update({s: qdd_s[i] for i, s in enumerate(qdd)})
        # every group at once: the definitions they share become shared CasADi nodes
        names = [k for k in ("mass_matrix", "forcing", "reactions", "end_effector")
                 if groups.get(k)]
        flat = sympy_to_casadi([e for k in names for e in groups[k]], env, definitions)
        out, k = {}, 0
        for name in names:
            out[name] = flat[k:k + len(groups[name])]
            k += len(groups[name])
        M_flat, F_list = out["mass_matrix"], out["forcing"]
        M = ca.vertcat(*[ca.horzcat(*M_flat[i * n:(i + 1) * n]) for i in range(n)])
        F = ca.vertcat(*F_list)
        acc = ca.solve(M, F) if n > 1 else F / M
        parts = [x_s[n:2 * n], acc]
        if n_a:
            parts.append(self._activation_rates(model, x_s[2 * n:], u_s, p_s))
        xdot = ca.vertcat(*parts)
        # F(q, q', u) of M q'' = F (with activation dynamics, of the activation states)
        self.forcing = ca.Function("forcing", [x_s, u_s, p_s], [F], ["x", "u", "p"], ["F"])
        self.dynamics = ca.Function("dynamics", [x_s, u_s, p_s], [xdot],
                                    ["x", "u", "p"], ["xdot"])
        reactions = out.get("reactions", [])
        self.n_reactions = len(reactions) // 3
        if reactions:
            R = ca.substitute(ca.vertcat(*reactions), qdd_s, acc)
        else:
            R = ca.SX.zeros(0, 1)
        self.reactions = ca.Function("reactions", [x_s, u_s, p_s], [R],
                                     ["x", "u", "p"], ["reactions"])
        self.end_effector = None
        if out.get("end_effector"):
            pos = ca.vertcat(*out["end_effector"])
            vel = ca.jtimes(pos, x_s[:n], x_s[n:2 * n])
            self.end_effector = ca.Function("end_effector", [x_s, p_s], [pos, vel],
                                            ["x", "p"], ["position", "velocity"])

    @staticmethod
    def _activation_rates(model, a, u_s, p_s):
        """da/dt of the activation states ``a`` (De Groote et al. 2016: the same sympy
        expression as the generated numpy code, arm_model.mechanics.activation)."""
        from .mechanics.activation import PARAMETERS, activation_rate

        names = model.parameter_names
        tau_a, tau_d, b = (p_s[names.index(name)] for name in PARAMETERS)
        a_sym, e_sym = sp.Symbol("a", real=True), sp.Symbol("e", real=True)
        ta, td, bs = (sp.Symbol(name, real=True) for name in PARAMETERS)
        rate = activation_rate(e_sym, a_sym, ta, td, bs)
        args = [ca.SX.sym(str(s)) for s in (a_sym, e_sym, ta, td, bs)]
        env = dict(zip((a_sym, e_sym, ta, td, bs), args))
        law = ca.Function("activation_rate", args, [sympy_to_casadi([rate], env)[0]])
        # converted once, applied per muscle (an SX call inlines it)
        return ca.vertcat(*[law(a[j], u_s[int(col)], tau_a, tau_d, b)
                            for j, col in enumerate(model._act_cols)])


def casadi_model(model):
    """The :class:`CasadiModel` of ``model``, built once per model object."""
    cm = getattr(model, "_casadi", None)
    if cm is None:
        cm = CasadiModel(model)
        model._casadi = cm
    return cm
