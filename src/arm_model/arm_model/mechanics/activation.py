"""First-order activation dynamics: muscle excitation e (the control) -> activation a (a
state), so that a muscle's force follows its neural drive with a delay instead of at once.

The law is the activation dynamics of De Groote, Kinney, Rao and Fregly (2016), Ann. Biomed.
Eng. 44(10):2922-2936 (after Raasch et al. 1997; the switch between the two time constants
blended by a tanh, which makes it C-infinity), as sympy's physics.biomechanics and OpenSim's
DeGrooteFregly2016Muscle have it (the expression is sympy's):

    da/dt = [ f / (tau_a (0.5 + 1.5 a)) + (1 - f) (0.5 + 1.5 a) / tau_d ] (e - a),
    f = (1 + tanh(b (e - a))) / 2,

activation time constant tau_a (15 ms), deactivation tau_d (60 ms), smoothing b (10). For e
and a in [0, 1] the rate's factor is positive, so a stays in [0, 1]: e = a is the only rest.

The rate and its exact partial derivatives (diagonal: muscle i's rate depends only on e_i,
a_i) are derived with sympy and generated as vectorised numpy code like the equations of
motion (arm_model.codegen). The model (arm_model.model.ArmModel) appends the activations to
the state, x = [q, q', a], and takes the excitations as its controls in their place.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.physics.biomechanics import FirstOrderActivationDeGroote2016

from .. import codegen
from ..errors import ModelError

#: the parameters the law adds to a model, with their defaults (De Groote et al. 2016)
PARAMETERS = {"activation_time": 0.015, "deactivation_time": 0.060,
              "activation_smoothing": 10.0}
#: model-file keys of ``activation_dynamics:`` -> parameter name
_KEYS = {"activation_time": "activation_time", "deactivation_time": "deactivation_time",
         "smoothing": "activation_smoothing"}


def activation_rate(e, a, tau_a, tau_d, b):
    """da/dt of De Groote et al. (2016) (module docstring) in the symbols e, a: sympy's
    ``physics.biomechanics.FirstOrderActivationDeGroote2016``, its time functions a(t), e(t)
    replaced by the symbols."""
    law = FirstOrderActivationDeGroote2016("m", activation_time_constant=tau_a,
                                           deactivation_time_constant=tau_d,
                                           smoothing_rate=b)
    (rate,) = law.rhs()
    return rate.xreplace({law.a: a, law.e: e})


@dataclass
class ActivationDynamics:
    """Which controls get activation dynamics and the parameter definitions it adds.

    ``controls``: names of the model's controls that are muscle activations (in the control
    order); ``definitions``: parameter name -> value or expression text."""

    controls: list
    definitions: dict

    @classmethod
    def from_spec(cls, value, muscle_activations, where="activation_dynamics"):
        """From a model file's ``activation_dynamics:`` (true, or a mapping with
        activation_time, deactivation_time, smoothing) and the muscle-activation controls."""
        if value is True:
            value = {}
        if not isinstance(value, dict):
            raise ModelError(f"{where} must be true or a mapping of "
                             f"{', '.join(_KEYS)}, not {value!r}")
        unknown = set(value) - set(_KEYS) - {"__line__"}
        if unknown:
            raise ModelError(f"{where}: unknown keys {sorted(map(str, unknown))} (known: "
                             f"{', '.join(_KEYS)})")
        if not muscle_activations:
            raise ModelError(f"{where}: the model has no muscles whose activation is a "
                             "control")
        definitions = dict(PARAMETERS)
        for key, name in _KEYS.items():
            if key in value:
                definitions[name] = value[key]
        return cls(list(muscle_activations), definitions)

    def source(self, parameter_names):
        """Generated ``activation_dynamics(a, e, p) -> (da/dt, d(da/dt)/da, d(da/dt)/de)``,
        each (B, k); ``p`` is the model's whole parameter vector (``parameter_names``)."""
        k = len(self.controls)
        a = [sp.Symbol(f"a{i}", real=True) for i in range(k)]
        e = [sp.Symbol(f"e{i}", real=True) for i in range(k)]
        p = [sp.Symbol(n, real=True) for n in parameter_names]
        tau_a, tau_d, b = (sp.Symbol(n, real=True) for n in PARAMETERS)
        rates = [activation_rate(e[i], a[i], tau_a, tau_d, b) for i in range(k)]
        return codegen.generate(
            "activation_dynamics", [("a", a), ("e", e), ("p", p)],
            [((k,), rates), ((k,), [r.diff(a[i]) for i, r in enumerate(rates)]),
             ((k,), [r.diff(e[i]) for i, r in enumerate(rates)])])
