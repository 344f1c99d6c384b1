"""Checked inputs of the model's requests (``arm-model eval``/``simulate``, the model server's
``evaluate_dynamics`` and ``simulate``): one place that turns untrusted numbers into arrays.

The numeric core (model.py) evaluates whatever it is given, NaN included: the optimizer
relies on that for diverged individuals. A request from outside is different: a NaN state,
an infinite control or a parameter given as Infinity is a mistake to be named, not a number
to be propagated into the answer (``Infinity`` is not even JSON)."""
from __future__ import annotations

import json
import math

import numpy as np

from arm_records.values import LIMITS

from .errors import ModelError


def finite_array(name, values, count=None, what="values"):
    """``values`` as a float array, every entry finite; ``count`` entries if given."""
    try:
        a = np.asarray(values, dtype=float)
    except OverflowError:
        raise ModelError(f"{name} holds a number too large for a float") from None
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
    if x.ndim > 2:
        raise ModelError(f"x must be one state or a list of states, got a {x.ndim}-D array "
                         f"{list(x.shape)}")
    B = int(batch) if batch is not None else (x.shape[0] if x.ndim == 2 else 1)
    if B > LIMITS["batch"]:
        raise ModelError(f"a batch of {B} states exceeds the limit of {LIMITS['batch']} "
                         "(arm_records.values.LIMITS)")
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
        if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                not math.isfinite(float(v) if abs(v) < 1e308 else math.inf):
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


def _no_constant(name):
    raise ModelError(f"{name} is not a JSON number (give finite numbers)")


def json_document(text, what="stdin"):
    """``text`` as strict JSON (NaN and Infinity refused), a ModelError naming ``what`` and
    the position otherwise."""
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ModelError(f"{what} is not UTF-8 text (byte {exc.start})") from None
    try:
        return json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise ModelError(f"{what} is not valid JSON: {exc.msg} at line {exc.lineno} "
                         f"column {exc.colno}") from None
    except RecursionError:
        raise ModelError(f"{what} is nested too deeply") from None


def evaluate_request(model, text):
    """``arm-model eval``: the JSON request ``{"x": [[..]], "u": [[..]], "params": {..},
    "jacobians": false}`` -> ``{"xdot": [[..]]}`` (plus ``dfdx``, ``dfdu`` with jacobians),
    every input and output checked finite."""
    req = json_document(text)
    if not isinstance(req, dict) or "x" not in req:
        raise ModelError('input must be a JSON object {"x": [[...]], "u": [[...]], '
                         '"params": {...}}')
    unknown = set(req) - {"x", "u", "params", "jacobians"}
    if unknown:
        raise ModelError(f"unknown fields {sorted(unknown)}; known: x, u, params, jacobians")
    jac = req.get("jacobians", False)
    if not isinstance(jac, bool):
        raise ModelError(f"jacobians must be true or false, got {jac!r}")
    x, u, params = dynamics_inputs(model, req["x"], req.get("u"), req.get("params"))
    out = {"xdot": finite_result("xdot", model.state_derivative(x, u, params)).tolist()}
    if jac:
        _, A, B = model.jacobians(x, u, params)
        out["dfdx"] = finite_result("dfdx", A).tolist()
        out["dfdu"] = finite_result("dfdu", B).tolist()
    return out


def simulation_controls(text, what="controls"):
    """The controls of ``arm-model simulate --controls FILE``: JSON finite numbers (their
    shape is simulate()'s to check)."""
    return finite_array(what, json_document(text, what))
