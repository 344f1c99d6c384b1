"""Muscle laws: the actuator force of a spring-damper-actuator (LSD) edge as a function of the
path length l, its lengthening rate l' and an activation (a control).

Three laws, each a small checked record whose ``force(l, l')`` is a sympy expression, so the
equations of motion stay symbolic and their derivatives exact:

``hill`` (:class:`ThesisHill`, eq. 2.1)
    The thesis's law, kept to reproduce it. Its force-length factor 1 - (|l - l0|/l0)^alpha has
    an infinite slope at the rest length (alpha = 1/2): not C1, so a gradient-based solver can
    meet an infinite derivative there and a fixed-step integrator loses its order crossing it.

``hill_smooth`` (:class:`SmoothHill`)
    Eq. 2.1 with |z|^alpha replaced by (z^2 + delta^2)^(alpha/2) - delta^alpha, z the strain
    (l - l0)/l0: C-infinity, equal to eq. 2.1's term at z = 0 and within delta^alpha of it
    everywhere else (0.1 for the default delta = 0.01, alpha = 1/2; the gap closes as |z| grows:
    1e-3 at |z| = 0.3). Activations outside [0, 1] push, as in the thesis.

``degroote2016`` (:class:`DeGroote2016`)
    A Hill muscle that only pulls, with a rigid tendon: the curves of De Groote, Kinney, Rao and
    Fregly (2016), "Evaluation of direct collocation optimal control problem formulations for
    solving the muscle redundancy problem", Ann. Biomed. Eng. 44(10):2922-2936, Supplementary
    Material: active force-length as a sum of three Gaussians, passive force-length exponential,
    force-velocity as a scaled arcsinh. Fibre kinematics with constant fibre width
    (l_m sin(a) = l_opt sin(a_opt)), tendon length = tendon slack length. Tension along the path

        T = F_max cos(a) [A f_L(l~) f_V(v~) + f_PE(l~)],   l~ = l_m/l_opt,
        v~ = l_m' / (v_max l_opt),

    Two deliberate, documented changes keep T >= 0 at every state for A in [0, 1] (the curves
    as published go negative at extreme states):
      * f_V is taken through a softplus of width 0.01, eps*log(1 + exp(f_V/eps)): f_V < 0
        (shortening faster than v_max) becomes a small positive force; where f_V > 0.1 the
        change is below 5e-7;
      * f_PE = exp(kPE (l~ - 1 - e0)/e0), without the published "- 1" offset (which makes it
        negative below l~ = 0.2): larger by at most 9e-5 (OpenSim's DeGrooteFregly2016Muscle
        subtracts exp(kPE(0.2 - 1)/e0) instead; the difference is the same bound);
      * the fibre length along the tendon, l - l_ts, goes through a softplus of width
        0.01 l_opt before the pennation, so cos(a) > 0 even where l < l_ts (change below
        5e-7 l_opt once l - l_ts > 0.15 l_opt).
    Fibre damping is zero (as OpenSim's default). ``passive`` scales f_PE: 1 as published, 0
    for a muscle without parallel elasticity (the thesis's: eq. 2.1 has none, bio_arm_3pt).

Every law names its ``activation`` symbol; which controls exist is the model file's business.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, fields

import sympy as sp

from ..errors import GraphError
from .expressions import to_sympy


def softplus(x, width):
    """width * log(1 + exp(x / width)): C-infinity, >= 0, -> max(x, 0) as width -> 0."""
    return width * sp.log(1 + sp.exp(x / width))


@dataclass
class ThesisHill:
    """Hill-type contractile force of eq. 2.1,

        f_m = F_max * A * [1 - (|l - l0| / l0)^alpha] * ((v_max - v) / v_max)^beta,

    with v the contraction (shortening) velocity, v = -dl/dt. As in the Appendix A.2.2 listing
    the velocity factor is taken in absolute value so that it stays real for v > v_max.
    """

    activation: sp.Symbol
    max_force: sp.Expr
    rest_length: sp.Expr
    max_velocity: sp.Expr
    alpha: sp.Expr
    beta: sp.Expr

    law = "hill"

    def strain_power(self, strain):
        """|z|^alpha of eq. 2.1."""
        return sp.Abs(strain) ** self.alpha

    def force(self, length, lengthening_velocity):
        """Contractile tension for path length ``length`` and lengthening rate (eq. 2.1)."""
        shortening = -lengthening_velocity
        strain = (length - self.rest_length) / self.rest_length
        return (self.max_force * self.activation * (1 - self.strain_power(strain))
                * (sp.Abs(self.max_velocity - shortening) / self.max_velocity) ** self.beta)


@dataclass
class SmoothHill(ThesisHill):
    """Eq. 2.1 with a C-infinity force-length term: |z|^alpha -> (z^2 + delta^2)^(alpha/2) -
    delta^alpha (see the module docstring for how far it is from eq. 2.1)."""

    smoothing: sp.Expr = sp.Float(0.01)
    law = "hill_smooth"

    def strain_power(self, strain):
        d = self.smoothing
        return (strain ** 2 + d ** 2) ** (self.alpha / 2) - d ** self.alpha


# De Groote et al. (2016), Supplementary Material, eq. S1-S4; the constants as OpenSim's
# DeGrooteFregly2016Muscle uses them (the published b11, d1..d4 adjusted so that
# f_L(1) = 1 and f_V(0) = 1 exactly)
_FL_GAUSSIANS = (
    (0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
    (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
    (0.1, 1.0, 0.353553390593274, 0.0),
)
_FV = (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912)
_KPE, _E0 = 4.0, 0.6
FV_SOFTPLUS_WIDTH = 0.01
LENGTH_SOFTPLUS_WIDTH = 0.01   # times the optimal fibre length


def degroote_active_force_length(l):
    """f_L(l~) of De Groote et al. (2016), eq. S2: sum of three Gaussians."""
    return sum(b1 * sp.exp(-sp.Rational(1, 2) * (l - b2) ** 2 / (b3 + b4 * l) ** 2)
               for b1, b2, b3, b4 in _FL_GAUSSIANS)


def degroote_passive_force_length(l):
    """f_PE(l~): De Groote et al. (2016), eq. S3, without its offset (module docstring)."""
    return sp.exp(_KPE * (l - 1 - _E0) / _E0)


def degroote_force_velocity(v):
    """f_V(v~) of De Groote et al. (2016), eq. S4 (v~ > 0 lengthening, in v_max units)."""
    d1, d2, d3, d4 = _FV
    w = d2 * v + d3
    return d1 * sp.log(w + sp.sqrt(w ** 2 + 1)) + d4


@dataclass
class DeGroote2016:
    """Rigid-tendon Hill muscle that only pulls (De Groote et al. 2016; module docstring).

    ``max_velocity`` is in optimal fibre lengths per second (10 as in OpenSim);
    ``pennation`` is the pennation angle at the optimal fibre length (rad); ``passive`` scales
    the passive force-length curve (1 as published).
    """

    activation: sp.Symbol
    max_force: sp.Expr
    optimal_fiber_length: sp.Expr
    tendon_slack_length: sp.Expr = sp.Integer(0)
    pennation: sp.Expr = sp.Integer(0)
    max_velocity: sp.Expr = sp.Integer(10)
    passive: sp.Expr = sp.Integer(1)

    law = "degroote2016"

    def fiber_state(self, length, lengthening_velocity):
        """Fibre length l_m, cos of the pennation angle and fibre lengthening rate."""
        l_opt = self.optimal_fiber_length
        stretch = length - self.tendon_slack_length
        width_sp = LENGTH_SOFTPLUS_WIDTH * l_opt
        along = softplus(stretch, width_sp)
        width = l_opt * sp.sin(self.pennation)
        fiber = sp.sqrt(along ** 2 + width ** 2) if width != 0 else along
        cos_pennation = along / fiber
        d_along = 1 / (1 + sp.exp(-stretch / width_sp))   # softplus' = logistic
        # d(l_m)/dt = cos(a) d(along)/dt (constant fibre width)
        return fiber, cos_pennation, cos_pennation * d_along * lengthening_velocity

    def force(self, length, lengthening_velocity):
        """Tension along the path (module docstring), >= 0 for activation in [0, 1]."""
        fiber, cos_pennation, fiber_velocity = self.fiber_state(length, lengthening_velocity)
        l_opt = self.optimal_fiber_length
        lt = fiber / l_opt
        vt = fiber_velocity / (self.max_velocity * l_opt)
        f_v = softplus(degroote_force_velocity(vt), FV_SOFTPLUS_WIDTH)
        return self.max_force * cos_pennation * (
            self.activation * degroote_active_force_length(lt) * f_v
            + self.passive * degroote_passive_force_length(lt))


#: law name -> record type
LAWS = {cls.law: cls for cls in (ThesisHill, SmoothHill, DeGroote2016)}


def muscle_law(spec, source=None, where="actuator"):
    """A law record from its model-file mapping, e.g.
    ``{law: degroote2016, activation: u1, max_force: 1000, optimal_fiber_length: 0.1}``."""
    if not isinstance(spec, dict):
        raise GraphError(f"{where}: a muscle law must be a mapping, not {spec!r}", source=source)
    name = spec.get("law")
    if not isinstance(name, str) or name not in LAWS:
        raise GraphError(f"{where}: unknown muscle law {name!r:.60} (known: "
                         f"{', '.join(LAWS)})", source=source)
    cls = LAWS[name]
    allowed = {f.name: f for f in fields(cls)}
    required = [f.name for f in fields(cls) if f.default is MISSING]
    unknown = set(spec) - set(allowed) - {"law", "__line__"}
    if unknown:
        raise GraphError(f"{where}: {name} law has no {sorted(unknown)} (it takes "
                         f"{', '.join(allowed)})", source=source)
    missing = [k for k in required if k not in spec]
    if missing:
        raise GraphError(f"{where}: {name} law is missing {missing}", source=source)
    values = {}
    for key in allowed:
        if key in spec:
            try:
                values[key] = to_sympy(spec[key])
            except ValueError as exc:
                raise GraphError(f"{where}.{key}: {exc}", source=source) from None
    return cls(**values)


def with_law(law, name, **extra):
    """The same muscle under another law of the eq. 2.1 family ('hill' <-> 'hill_smooth'),
    for reproducing the thesis or smoothing it (model option ``muscle_law``)."""
    if name == law.law:
        return law
    if not isinstance(law, ThesisHill) or name not in ("hill", "hill_smooth"):
        raise GraphError(f"cannot turn a {law.law} muscle into {name!r}; only hill and "
                         "hill_smooth are interchangeable")
    base = {f.name: getattr(law, f.name) for f in fields(ThesisHill)}
    return LAWS[name](**base, **extra)
