"""Checked inputs of the model's requests (``arm-model eval``/``simulate``, the model server's
``evaluate_dynamics`` and ``simulate``): one place that turns untrusted numbers into arrays.

The numeric core (model.py) evaluates whatever it is given, NaN included: the optimizer
relies on that for diverged individuals. A request from outside is different: a NaN state,
an infinite control or a parameter given as Infinity is a mistake to be named, not a number
to be propagated into the answer (``Infinity`` is not even JSON)."""
from __future__ import annotations

import math

import numpy as np

from .errors import ModelError


def finite_array(name, values, count=None, what="values"):
    """``values`` as a float array, every entry finite; ``count`` entries if given."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers, got {str(values)[:80]}") from None
    if count is not None and a.size != count:
        raise ModelError(f"{name} has {a.size} values; {count} {what} expected")
    bad = np.flatnonzero(~np.isfinite(a.ravel()))
    if bad.size:
        raise ModelError(f"{name}[{bad[0]}] is {a.ravel()[bad[0]]}: every value must be "
                         "finite")
    return a


def dynamics_inputs(model, x, u, params=None, batch=None):
    """(x (B, 2n), u (B, m), params) of a state-derivative request, checked: shapes for
    ``model``, every number finite, parameters by name. ``u`` may be left out (None) only
    by a model without controls."""
    x = finite_array("x", x)
    B = int(batch) if batch is not None else (x.shape[0] if x.ndim == 2 else 1)
    if x.size != B * model.n_x:
        raise ModelError(f"x has {x.size} values; batch {B} x {model.n_x} states = "
                         f"{B * model.n_x} expected for model {model.name}")
    x = x.reshape(B, model.n_x)
    if u is None:
        if model.n_u:
            raise ModelError(f"u is missing: model {model.name} has {model.n_u} controls "
                             f"({', '.join(model.controls)}) per state")
        u = np.zeros((B, 0))
    u = finite_array("u", u)
    if u.size != B * model.n_u:
        raise ModelError(f"u has {u.size} values; batch {B} x {model.n_u} controls = "
                         f"{B * model.n_u} expected for model {model.name}")
    return x, u.reshape(B, model.n_u), checked_params(params)


def checked_params(params):
    """Parameter overrides {name: finite number} (None if empty)."""
    if not params:
        return None
    if not isinstance(params, dict):
        raise ModelError(f"params must be a mapping of names to numbers, got {params!r}")
    out = {}
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"parameter {k!r} must be a finite number, got {v!r}")
        out[str(k)] = float(v)
    return out


def finite_result(name, a):
    """``a`` if every entry is finite, else a ModelError naming the first bad row (a state
    where the model is singular, say)."""
    a = np.asarray(a, dtype=float)
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        raise ModelError(f"{name} is not finite at row {bad[0][0]} (a singular state?)")
    return a
