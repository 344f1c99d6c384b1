"""Forward simulation with controls given at nodes in normalised time (eq. 3.25).

The controls are known at N nodes evenly spaced in tau = t / t_f in [0, 1] and linearly
interpolated between them; the state equations are integrated in normalised time,
dx/dtau = t_f f(x, u(tau)) (the time parameterisation of section 3.5), by the classical
fourth-order Runge-Kutta method with a fixed number of steps per control interval. Every
array carries a leading batch axis, so a whole population is integrated as one array.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from arm_records.values import LIMITS

from .errors import ModelError


def interpolate_controls(controls, tau):
    """Linear interpolation of node controls (P, N, m) at normalised times tau (S,) (eq. 3.25).

    Returns (P, S, m)."""
    controls = np.asarray(controls, dtype=float)
    n_nodes = controls.shape[1]
    s = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0) * (n_nodes - 1)
    k = np.minimum(np.floor(s).astype(int), n_nodes - 2)
    w = (s - k)[None, :, None]
    return controls[:, k, :] * (1 - w) + controls[:, k + 1, :] * w


def rk4_step(f, x, u0, um, u1, h):
    """One classical fourth-order Runge-Kutta step of dx/ds = f(x, u) with step ``h``, the
    controls at the step's start ``u0``, middle ``um`` and end ``u1`` (the one RK4 of the
    project: simulation here, the optimizer's single shooting and multiple shooting). Only
    arithmetic: ``x`` and ``h`` may be numpy batches (h broadcast against x) or CasADi
    expressions. Returns x_next, the stage points (X2, X3, X4) and slopes (k1, k2, k3, k4)
    (the costate sweep of the single-shooting problem differentiates through them)."""
    k1 = f(x, u0)
    X2 = x + 0.5 * h * k1
    k2 = f(X2, um)
    X3 = x + 0.5 * h * k2
    k3 = f(X3, um)
    X4 = x + h * k3
    k4 = f(X4, u1)
    return x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4), (X2, X3, X4), (k1, k2, k3, k4)


def integrate(model, x0, final_time, controls, steps_per_interval=8, params=None):
    """RK4 integration of a batch of trajectories.

    x0 (P, 2n), final_time (P,) or scalar, controls (P, N, m). Returns (tau (K,), x (P, K, 2n),
    xdot (P, K, 2n)) on the integration grid of K = (N - 1) * steps_per_interval + 1 points,
    with xdot = dx/dt in physical time.
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    controls = np.asarray(controls, dtype=float)
    if controls.ndim == 2:
        controls = controls[None]
    P = x0.shape[0]
    tf = np.broadcast_to(np.asarray(final_time, dtype=float), (P,)).copy()
    n_nodes = controls.shape[1]
    K = (n_nodes - 1) * steps_per_interval + 1
    tau = np.linspace(0.0, 1.0, K)
    h = 1.0 / (K - 1)
    mid = interpolate_controls(controls, tau[:-1] + h / 2)
    at = interpolate_controls(controls, tau)
    p = model._pvec(params)

    def f(x, u):
        return model.state_derivative(x, u, _p=p)

    xs = np.empty((P, K, model.n_x))
    xds = np.empty((P, K, model.n_x))
    x = x0.copy()
    scale = tf[:, None]
    for k in range(K - 1):
        xs[:, k] = x
        x, _, (k1, _, _, _) = rk4_step(f, x, at[:, k], mid[:, k], at[:, k + 1], h * scale)
        xds[:, k] = k1
    xs[:, -1], xds[:, -1] = x, f(x, at[:, -1])
    return tau, xs, xds


@dataclass
class Trajectory:
    """A simulated motion at output samples: time t (S,), states x (S, 2n), accelerations
    qdd (S, n), controls u (S, m), muscle forces (S, k) and joint reactions (S, joints, 3)."""

    t: np.ndarray
    x: np.ndarray
    qdd: np.ndarray
    u: np.ndarray
    muscle_forces: np.ndarray
    joint_reactions: np.ndarray


MAX_SAMPLES = LIMITS["batch"]      # output points of one simulation (arm_records.values)


# below this the integration grid's times are not distinct doubles (5e-324 s was accepted
# and failed in the interpolation: found by bench/fuzz.py --target requests)
MIN_FINAL_TIME = 1e-6


def simulate(model, x0, final_time, controls, samples=0, params=None, steps_per_interval=8):
    """Simulate one motion from ``x0`` over ``final_time`` with ``controls`` (N, m) at N nodes
    (eq. 3.25). ``samples`` output points including both ends (0: one per node)."""
    x0 = np.asarray(x0, dtype=float).ravel()
    controls = np.asarray(controls, dtype=float)
    if x0.shape != (model.n_x,):
        raise ModelError(f"x0 must have {model.n_x} values [q, q'] for model {model.name}, "
                         f"got {x0.size}")
    if controls.ndim != 2 or controls.shape[1] != model.n_u:
        raise ModelError(f"controls must be nodes x {model.n_u} for model {model.name}, got "
                         f"shape {controls.shape}")
    if controls.shape[0] < 2:
        raise ModelError(f"at least 2 control nodes are needed, got {controls.shape[0]}")
    if not np.isfinite(final_time) or final_time < MIN_FINAL_TIME:
        raise ModelError(f"final_time must be a finite time of at least {MIN_FINAL_TIME:g} s, "
                         f"got {final_time}")
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(controls))):
        raise ModelError("x0 and controls must be finite numbers")
    if samples < 0 or samples == 1 or samples > MAX_SAMPLES:
        raise ModelError(f"samples must be 0 or 2..{MAX_SAMPLES}, got {samples}")
    tau, xs, xds = integrate(model, x0[None], final_time, controls[None], steps_per_interval,
                             params)
    xs, xds = xs[0], xds[0]
    if not np.all(np.isfinite(xs)):
        raise ModelError("the simulation diverged (non-finite state); check the controls "
                         "and final time")
    S = controls.shape[0] if samples == 0 else samples
    tau_s = np.linspace(0.0, 1.0, S)
    t_grid = tau * final_time
    spline = CubicHermiteSpline(t_grid, xs, xds, axis=0)
    t = tau_s * final_time
    x = spline(t)
    u = interpolate_controls(controls[None], tau_s)[0]
    qdd, _ = model.accelerations(x, u, params)
    forces = (model.muscle_state(x, u, params)["forces"] if model.muscles
              else np.zeros((S, 0)))
    reactions = model.joint_reactions(x, u, params, qdd=qdd)
    return Trajectory(t=t, x=x, qdd=qdd, u=u, muscle_forces=forces, joint_reactions=reactions)
