"""Inverse optimal control: the weights of chosen criteria under which the predicted motion
best matches observed trials (thesis section 6.4.4: "a recursive method of determining the
weightings of the individual objective function criteria such that the resulting model
movements best match the human movement observations", "cycling through many optimal control
problems").

Bilevel. The inner problem is the problem's optimal control with the objective

    J_theta = sum_i theta_i J_i / s_i,      theta on the simplex (theta_i >= 0, sum 1),

J_i a criterion (a goal of goals.py, unweighted) and s_i its scale: the criterion's value at
the base problem's own optimum (:func:`reference_scales`), so that every normalised criterion
is 1 there and the weights are comparable (docs/problem_file.md lists each criterion's
units). One NLP serves every theta: the weights are its parameters
(``transcribe(..., weights_as_parameters=True)``), compiled once; each inner solve starts
warm from the best solution so far.

The outer problem minimises the misfit of the inner solution to the observations,

    F(theta) = mean_j RMS_j^2 + (100 c (T - T_obs) / T_obs)^2,

RMS_j the RMS difference (deg) of joint j from the trials' mean in normalised time, T the
predicted and T_obs the trials' mean duration, c ``duration_weight`` (1: a 1 % error in
duration weighs as 1 deg of joint RMS). With the trials' own tasks (``Observations.tasks``,
what arm_compare gives by default) every trial k is predicted from its own start and end and
compared with itself alone, and F(theta) = mean_k F_k(theta): the mean of trials whose
starts and ends differ is not the optimal motion of the mean task (a sharp optimum moves
with its task), so fitting one prediction to it finds other weights. The inner problem
has several basins of nearly equal cost (a reach may fold the elbow on the way or keep it
straight): at the first weights every inner solve starts from the base optimum, a cold
guess and posture guesses (:func:`initial_guesses`), and each trial also from the other
trials' optima, the lowest objective kept; after that a solve is the better of the warm
start and the base optimum's, with the trials' own tasks the better of the warm start and
the trial's own observed motion (a warm start tracks its basin as the weights move, also
past where another basin has become the lower: on the synthetic subject that left trials in
a basin 28 deg from their motion and stopped the search at other weights). Gauss-Newton's
difference probes stay warm only (the same basin).
The search is a pattern search on the simplex: from the current
weights every move of mass ``step`` from one criterion to another is solved (in parallel on
the executor: processes, or Dask), the best move taken while it improves F, the step halved
when none does, until it is below ``min_step``; then Gauss-Newton on the residuals (their
Jacobian in the simplex's tangent directions by forward differences of warm inner solves, in
parallel; the step by least squares with the weights kept non-negative; a line search of
three lengths, in parallel). The search is deterministic; bootstrap resampling of the trials
(``seed``) gives the weights' spread.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import ProblemError

#: criteria an identification may choose from, with their goal settings when the base problem
#: has none (goals.GOALS; joint_reaction needs the base's joints and weights)
CRITERIA = {
    "final_time": {"power": 1},
    "joint_reaction": None,
    "effort": {"exponent": 2},
    "angle_jerk": {},
    "hand_jerk": {},
    "torque_change": {},
    "mechanical_work": {},
    "cost_of_time": {},
}


@dataclass
class Observations:
    """What the criterion is identified against: every trial's joint angles (rad) on the
    normalised-time grid ``tau`` (P,), ``q`` (trials, P, n), and durations (s).

    ``window``: how the trials' movements were cut, applied to a prediction alike:
    ``window(t, hand) -> (t_start, t_end)`` of a motion whose hand positions (K, 3) are at
    times t (K,) (arm_compare.subject: the hand-speed rule of section 5.6.2 that cut the
    trials); None: a prediction's whole motion, 0 to its final time.

    ``tasks``: each trial's own task, ``(x0, target_posture)`` (its start state, posture
    and rates, and its end posture): then every trial is predicted from its own start and
    end and compared with itself alone, and the misfit is the mean over the trials (module
    docstring). None: one prediction, of the problem's own task, against the trials' mean."""
    tau: np.ndarray
    q: np.ndarray
    durations: np.ndarray
    names: list
    joint_names: list
    window: object = None
    tasks: list = None

    def __post_init__(self):
        self.tau = np.asarray(self.tau, dtype=float)
        self.q = np.asarray(self.q, dtype=float)
        self.durations = np.asarray(self.durations, dtype=float).ravel()
        if self.q.ndim != 3 or self.q.shape[1] != self.tau.size:
            raise ProblemError(f"observations: q must be (trials, {self.tau.size}, joints), "
                               f"got {self.q.shape}")
        if self.q.shape[0] < 1 or self.durations.size != self.q.shape[0]:
            raise ProblemError(f"observations: {self.q.shape[0]} trials, "
                               f"{self.durations.size} durations")
        if not (np.all(np.isfinite(self.q)) and np.all(self.durations > 0)):
            raise ProblemError("observations: angles must be finite, durations positive")
        if len(self.names) != self.q.shape[0]:
            raise ProblemError("observations: one name per trial")
        if self.tasks is not None:
            self.tasks = [(np.asarray(x0, dtype=float), np.asarray(end, dtype=float))
                          for x0, end in self.tasks]
            if len(self.tasks) != self.q.shape[0] or not all(
                    np.all(np.isfinite(x0)) and np.all(np.isfinite(e)) and
                    e.size == self.q.shape[2] for x0, e in self.tasks):
                raise ProblemError("observations: one task (finite start state, end posture "
                                   f"of {self.q.shape[2]} joints) per trial")

    @property
    def mean(self):
        return self.q.mean(axis=0)

    @property
    def duration(self):
        return float(self.durations.mean())

    def subset(self, idx):
        idx = list(idx)
        return Observations(self.tau, self.q[idx], self.durations[idx],
                            [self.names[i] for i in idx], list(self.joint_names),
                            self.window,
                            None if self.tasks is None else [self.tasks[i] for i in idx])

    def trial(self, k):
        """Trial k alone, without its task: what its own prediction is compared with."""
        return Observations(self.tau, self.q[k:k + 1], self.durations[k:k + 1],
                            [self.names[k]], list(self.joint_names), self.window)

    def measured(self, tau, q, T, hand=None):
        """A prediction as the trials were measured: its joint angles on this grid over its
        movement (the window's, else the whole motion) and that movement's duration."""
        n = self.q.shape[2]
        lo, hi = 0.0, 1.0
        if self.window is not None and hand is not None:
            w = self.window(np.asarray(tau) * float(T), hand)
            if w is not None:
                lo, hi = w[0] / float(T), w[1] / float(T)
        tq = lo + self.tau * (hi - lo)
        qp = np.column_stack([np.interp(tq, tau, q[:, j]) for j in range(n)])
        return qp, float(T) * (hi - lo)


@dataclass
class Fit:
    """How well a predicted motion matches observations: RMS per joint (deg) against the
    trials' mean in normalised time, predicted and observed duration (s), and the loss F."""
    rms_deg: list
    duration: float
    observed_duration: float
    loss: float

    @property
    def duration_error(self):
        return (self.duration - self.observed_duration) / self.observed_duration


def fit(tau, q, T, obs, duration_weight=1.0, hand=None):
    """:class:`Fit` of the motion ``q`` (K, >= n) at normalised times ``tau`` (K,) with final
    time T (hand positions ``hand`` (K, 3), for the observations' window) against ``obs``
    (the first n coordinates are the observed joints), measured as the trials were
    (Observations.measured)."""
    qp, duration = obs.measured(tau, q, T, hand)
    err = np.degrees(qp - obs.mean)
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    d = (duration - obs.duration) / obs.duration
    loss = float(np.mean(rms ** 2) + (100.0 * duration_weight * d) ** 2)
    return Fit([float(v) for v in rms], float(duration), obs.duration, loss)


def residuals(tau, q, T, obs, duration_weight=1.0, hand=None):
    """The residual vector r with ||r||^2 = the loss F of :func:`fit`: the joint errors (deg)
    on the observations' grid over sqrt(joints x points), then the duration term."""
    qp, duration = obs.measured(tau, q, T, hand)
    err = np.degrees(qp - obs.mean).ravel() / math.sqrt(qp.size)
    d = 100.0 * duration_weight * (duration - obs.duration) / obs.duration
    return np.concatenate([err, [d]])


def inner_fit(r, obs, duration_weight=1.0):
    """:func:`fit` of an :class:`InnerResult`."""
    return fit(r.tau, r.q, r.final_time, obs, duration_weight, r.hand)


def trials_fit(results, obs, duration_weight=1.0):
    """The :class:`Fit` of per-trial predictions (``results``: one :class:`InnerResult` per
    trial of ``obs``, each from that trial's own task) and each trial's own: RMS per joint
    over all trials (sqrt of the mean of the squares), mean predicted and observed
    durations, the loss the mean of the trials' losses F_k."""
    fits = [inner_fit(r, obs.trial(k), duration_weight) for k, r in enumerate(results)]
    rms = np.sqrt(np.mean([np.square(f.rms_deg) for f in fits], axis=0))
    return Fit([float(v) for v in rms], float(np.mean([f.duration for f in fits])),
               obs.duration, float(np.mean([f.loss for f in fits]))), fits


def trials_residuals(results, obs, duration_weight=1.0):
    """The residual vector of per-trial predictions: each trial's (:func:`residuals`, against
    itself alone) over sqrt(trials), so that ||r||^2 is :func:`trials_fit`'s loss."""
    return np.concatenate([
        residuals(r.tau, r.q, r.final_time, obs.trial(k), duration_weight, r.hand)
        for k, r in enumerate(results)]) / math.sqrt(len(results))


def _solved(r):
    return r.success and r.violation <= 1e-6


def criteria_problem(spec, criteria, strict_bounds=True):
    """The problem of a problem file mapping ``spec`` (``extends`` resolved) with its
    objective replaced by ``criteria`` (names of :data:`CRITERIA`), each at weight 1 (the
    basis J_i of the module docstring), and the definition of ``spec`` itself (its own
    objective); with ``strict_bounds`` the file's strict control bounds where it states
    them."""
    import yaml

    from .definitions import build_problem, expand_extends, load_definition

    spec = expand_extends(dict(spec))
    own = dict(spec.get("objective") or {})
    objective = {}
    for name in criteria:
        if name not in CRITERIA:
            raise ProblemError(f"unknown criterion {name!r} (known: {', '.join(CRITERIA)})")
        settings = own.get(name, CRITERIA[name])
        if settings is None:
            raise ProblemError(f"criterion {name} needs its settings in the problem's "
                               f"objective ({spec.get('name', 'problem')} has none)")
        objective[name] = {**dict(settings), "weight": 1.0}
    if len(set(criteria)) != len(criteria) or len(criteria) < 2:
        raise ProblemError(f"identification needs two or more distinct criteria, got "
                           f"{list(criteria)}")
    strict = _strict(spec, strict_bounds)
    basis = build_problem({**spec, "objective": objective}, strict_bounds=strict)
    base = load_definition(problem_yaml=yaml.safe_dump(spec), strict_bounds=strict)
    return basis, base


def model_hand(spec):
    """The hand of the model of the problem file mapping ``spec`` (its end effector, m) as a
    function of its joint angles: ``hand(q)`` (K, n) -> (K, 3); None when the model has no
    end effector. The point a prediction's movement is cut on (Observations.window), and so
    the point the trials are cut on when they are compared with one
    (arm_compare.subject.model_cut)."""
    from .definitions import build_problem, expand_extends

    prob = build_problem(expand_extends(dict(spec)))
    if prob.model.spec.end_effector is None:
        return None
    n = prob.model.n_q

    def hand(q):
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[1] < n:
            raise ProblemError(f"the model's hand needs {n} joint angles, got {q.shape[1]}")
        return prob.model.end_effector(q[:, :n], prob.params)

    return hand


def _strict(spec, strict_bounds):
    """Strict control bounds when asked for and the problem states them."""
    return bool(strict_bounds) and "strict_lower" in (spec.get("controls") or {})


@dataclass
class InnerResult:
    theta: list
    w: np.ndarray
    success: bool
    violation: float
    objective: float
    final_time: float
    tau: np.ndarray
    q: np.ndarray
    iterations: int
    seconds: float
    hand: np.ndarray = None          # (K, 3) end-effector positions (m)


class WeightedProblem:
    """The inner problem (module docstring): ``problem`` (its goals the criteria, in order)
    transcribed once with its weights as parameters, solved for any theta. Shipped to the
    executor's workers as their context; the NLP is built (and compiled) in each lazily."""

    def __init__(self, problem, scales, steps_per_interval=None, compiled=True,
                 iterations=500):
        self.problem = problem
        self.criteria = list(problem.goals.names)
        self.scales = np.asarray(scales, dtype=float)
        if self.scales.shape != (len(self.criteria),) or not np.all(self.scales > 0):
            raise ProblemError(f"scales: one positive number per criterion "
                               f"{self.criteria}, got {scales}")
        self.spi = int(steps_per_interval or problem.steps_per_interval)
        self.compiled, self.iterations = bool(compiled), int(iterations)
        self._nlp = self._guesses = None

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_nlp"] = state["_guesses"] = None
        return state

    def nlp(self):
        if self._nlp is None:
            from .local_ipopt import LocalSolver
            from .transcription import transcribe

            t = transcribe(self.problem, self.spi, weights_as_parameters=True)
            self._nlp = (t, LocalSolver(t, compiled=self.compiled))
        return self._nlp

    def start(self):
        """An initial guess (:func:`initial_guess`) on this NLP's grid."""
        return initial_guess(self.problem, self.nlp()[0])

    def motion_guess(self, tau, q, T):
        """An NLP point whose positions are the motion ``q`` (P, n) at normalised times
        ``tau`` (P,), rates its slopes over ``T`` (s), controls and other states those of
        :meth:`start`: an observed trial as the inner problem's start (its basin is the one
        the subject's motion lies in)."""
        t, _ = self.nlp()
        X, U, _ = t.split(self.start())
        X = X.copy()
        q = np.asarray(q, dtype=float)
        tau = np.asarray(tau, dtype=float)
        dq = np.gradient(q, tau, axis=0) / float(T)
        for j in range(q.shape[1]):
            X[:, j] = np.interp(t.tau, tau, q[:, j])
            X[:, q.shape[1] + j] = np.interp(t.tau, tau, dq[:, j])
        return t.join(X, U, float(T))

    def transplant(self, tau, q, T, x0=None, target_posture=None):
        """:meth:`motion_guess` of a motion of another task (``tau`` (P,), ``q`` (P, n),
        ``T`` s: a training trial's) moved onto this problem's task (or the start state x0
        and end posture given): its angles with their ends shifted linearly in normalised
        time, q(tau) + (1 - tau) (q0' - q(0)) + tau (q1' - q(1)), its shape kept. A start for
        a task none of whose trials was seen (a held-out trial, another task) in the basin
        of the motions that were: on the synthetic subject's lift the cold and posture
        guesses all found optima of 2.5 times the objective of that basin's."""
        prob = self.problem
        tau, q = np.asarray(tau, dtype=float), np.asarray(q, dtype=float)
        n = q.shape[1]
        start = prob.x0[:n] if x0 is None else np.asarray(x0, dtype=float)[:n]
        end = prob.terminal.posture if target_posture is None else target_posture
        if end is None:
            return self.motion_guess(tau, q, T)
        end = np.asarray(end, dtype=float)[:n]
        moved = q + (1.0 - tau)[:, None] * (start - q[0]) + tau[:, None] * (end - q[-1])
        return self.motion_guess(tau, moved, T)

    def guesses(self):
        """:func:`initial_guesses` on this NLP's grid (built once)."""
        if self._guesses is None:
            self._guesses = initial_guesses(self.problem, self.nlp()[0])
        return self._guesses

    def task(self, x0=None, target_posture=None):
        """``(bounds, target)`` of another task on the same NLP: the initial state x0 (the
        problem's other states kept) and the terminal target of a posture (the hand where it
        puts it, for an end-effector terminal; None: the problem's own)."""
        from dataclasses import replace

        t, _ = self.nlp()
        prob = self.problem
        bounds, target = t.bounds, t.target_values
        if x0 is not None:
            x = prob.x0.copy()
            x[:len(x0)] = np.asarray(x0, dtype=float)
            lbw, ubw = bounds.lbw.copy(), bounds.ubw.copy()
            lbw[:t.n_x] = ubw[:t.n_x] = x
            bounds = replace(bounds, lbw=lbw, ubw=ubw)
        if target_posture is not None:
            if prob.terminal.kind != "end_effector":
                raise ProblemError("a target posture needs an end-effector terminal")
            q = np.asarray(target_posture, dtype=float)[None]
            target = prob.model.end_effector(q, prob.params)[0, :target.size]
        return bounds, target

    def solve(self, theta, w0, task=None):
        """The inner problem at weights ``theta`` from ``w0`` (warm, then cold if that
        fails); ``task``: :meth:`task`'s (bounds, target) instead of the problem's."""
        t, solver = self.nlp()
        theta = np.asarray(theta, dtype=float)
        bounds, target = task if task is not None else (t.bounds, t.target_values)
        p = np.concatenate([theta / self.scales, target])
        t0 = time.perf_counter()
        r = solver.solve(w0, max_iter=self.iterations, warm=True, p=p, bounds=bounds)
        iters = r.iterations
        if not (r.success and r.violation <= 1e-6):
            r2 = solver.solve(w0, max_iter=self.iterations, warm=False, p=p, bounds=bounds)
            iters += r2.iterations
            if r2.success or r2.objective < r.objective:
                r = r2
        tau, X, _ = t.trajectory(r.w)
        _, _, T = t.split(r.w)
        hand = None
        if self.problem.model.spec.end_effector is not None:
            hand = self.problem.model.end_effector(X[:, :t.n_q], self.problem.params)
        return InnerResult([float(v) for v in theta], r.w, bool(r.success),
                           float(r.violation), float(r.objective), float(T), tau,
                           X[:, :t.n_q], iters, time.perf_counter() - t0, hand)

    def best_of(self, theta, starts, task=None):
        """The inner problem at theta from each of ``starts`` (NLP points; the same point
        given twice is solved once): of the solutions that meet the constraints, the one of
        the lowest objective (a criterion's prediction is its optimum: of two local optima,
        the better), else the first's."""
        seen, results = [], []
        for w0 in starts:
            if any(w0 is v or (w0.shape == v.shape and np.array_equal(w0, v)) for v in seen):
                continue
            seen.append(w0)
            results.append(self.solve(theta, w0, task))
        ok = [r for r in results if _solved(r)]
        return min(ok, key=lambda r: r.objective) if ok else results[0]

    def terms(self, w):
        """The criteria's raw values J_i at an NLP point w (weights 1)."""
        t, _ = self.nlp()
        tau, X, u = t.trajectory(w)
        _, U, T = t.split(w)
        return self.problem.goals.terms(T, X, u, (t.D.T @ U) / T, tau, t.quadrature)


def initial_guess(problem, transcription):
    """Controls and final time at the middle of their bounds; the states interpolated to
    the target posture where the problem states one, else those controls simulated."""
    U = 0.5 * (problem.control_lower + problem.control_upper)
    y = np.concatenate([np.tile(U, problem.nodes), [np.mean(problem.time_bounds)]])
    states = "interpolate" if transcription.final_state_guess() is not None else "simulate"
    return transcription.from_designs(y[None], states=states)[0]


#: the posture guesses (:func:`initial_guesses`): one joint, halfway through the movement,
#: at these fractions of its range
GUESS_FRACTIONS = (0.5, 0.85)


def initial_guesses(problem, transcription, fractions=GUESS_FRACTIONS, final_time=None):
    """:func:`initial_guess`, and guesses whose positions pass, halfway, through the middle
    of the start and target postures with one joint moved to a fraction of its range (the
    joint limits, eq. 4.22), over ``final_time`` (default the middle of its bounds): starts
    in the several basins of an inner problem (a reach can fold the elbow on the way or
    keep it straight, at optima of nearly equal cost)."""
    from .transcription import InitialStates

    out = [initial_guess(problem, transcription)]
    xT = transcription.final_state_guess()
    if xT is None:
        return out
    n = problem.n_q
    U = 0.5 * (problem.control_lower + problem.control_upper)
    T = np.mean(problem.time_bounds) if final_time is None else float(final_time)
    y = np.concatenate([np.tile(U, problem.nodes), [T]])
    mid = 0.5 * (problem.x0[:n] + xT[:n])
    for c in problem.path_constraints:
        if c.index >= n or not (np.isfinite(c.lower) and np.isfinite(c.upper)):
            continue
        for f in fractions:
            q = mid.copy()
            q[c.index] = c.lower + f * (c.upper - c.lower)
            states = InitialStates("interpolate", (tuple(float(v) for v in q),), (0.5,))
            out.append(transcription.from_designs(y[None], states=states)[0])
    return out


def _inner_task(ctx, payload):
    """Worker task: the inner problem at theta from each start (WeightedProblem.best_of);
    ``explore`` (a motion (tau, q, T) or None): also from the posture guesses
    (WeightedProblem.guesses) and from that motion (the trials' mean)."""
    theta, starts, explore = payload
    extra = [] if explore is None else ctx.guesses() + [ctx.motion_guess(*explore)]
    return ctx.best_of(theta, list(starts) + extra)


def _trials_task(ctx, payload):
    """Worker task: every trial's own task at theta (WeightedProblem.best_of from that
    trial's starts); ``motions`` (the trials' observed motions, (tau, q, T) each, or None):
    also from the trial's own motion (a start that does not depend on the search's path: an
    incumbent tracks its basin as the weights move, also where another basin has become
    the lower); ``explore``: also from the posture guesses, then each trial from the other
    trials' solutions at this theta (a second pass; neighbouring tasks' optima lie in basins
    a cold or reference start may miss)."""
    theta, tasks, starts, motions, explore = payload
    problems = [ctx.task(x0, end) for x0, end in tasks]
    extra = [[] for _ in problems] if motions is None else \
        [(ctx.guesses() if explore else []) + [ctx.motion_guess(*m)] for m in motions]
    out = [ctx.best_of(theta, list(st) + ex, task)
           for task, st, ex in zip(problems, starts, extra)]
    if explore and len(out) > 1:
        pool = [r.w for r in out if _solved(r)]
        for k, task in enumerate(problems):
            others = [w for w in pool if w is not out[k].w]
            if others:
                r = ctx.best_of(theta, others, task)
                if _solved(r) and (not _solved(out[k]) or r.objective < out[k].objective):
                    out[k] = r
    return out


def reference_scales(basis, base, steps_per_interval=None, compiled=True, executor=None):
    """The scales s_i (module docstring): each criterion's value at the optimum of the
    definition ``base`` (the problem with its own objective, solved as its file says: the
    suite's solver, re-simulated), and that optimum as a point of the inner NLP (on
    ``steps_per_interval``). ProblemError when that solve misses its constraints or a
    criterion is zero there."""
    from .solver import solve
    from .transcription import transcribe

    sol = solve(base, executor=executor)
    if not sol.success:
        raise ProblemError(f"the reference solve of {base.name} (for the criteria's scales) "
                           f"failed: {sol.reason}")
    spi = int(steps_per_interval or basis.steps_per_interval)
    t = transcribe(basis, spi)
    ev = sol.evaluation
    X = np.stack([np.interp(t.tau, ev.tau, ev.x[:, j]) for j in range(t.n_x)], axis=1)
    w = t.join(X, ev.U, ev.final_time)
    wp = WeightedProblem(basis, np.ones(len(basis.goals.names)), spi, compiled)
    values = wp.terms(w)
    scales = np.array([abs(values[n]) for n in basis.goals.names])
    if not np.all(scales > 0):
        zero = [n for n, s in zip(basis.goals.names, scales) if not s > 0]
        raise ProblemError(f"criteria {zero} are zero at {base.name}'s optimum: no scale")
    return scales, w


def simplex_moves(theta, step):
    """Every point theta + m (e_j - e_i), m = min(step, theta_i), i != j, theta_i > 0."""
    theta = np.asarray(theta, dtype=float)
    out = []
    for i in range(theta.size):
        m = min(step, theta[i])
        if m <= 1e-12:
            continue
        for j in range(theta.size):
            if i != j:
                c = theta.copy()
                c[i] -= m
                c[j] += m
                c[i] = max(c[i], 0.0)
                out.append(c / c.sum())
    return out


@dataclass
class Identification:
    """The result: the criteria, their identified weights (on the simplex) and scales, the
    fit of the best inner solution, its motion, the search's history and cost."""
    criteria: list
    weights: list
    scales: list
    fit: Fit
    final_time: float
    tau: np.ndarray
    q: np.ndarray
    w: np.ndarray
    inner_success: bool
    evaluations: int
    iterations: int
    seconds: float
    history: list = field(default_factory=list)
    bootstrap: list = field(default_factory=list)     # weights identified on resamples
    message: str = ""
    steps_per_interval: int = 0
    hand: np.ndarray = None             # (K, 3) the motion's end-effector positions
    #: with the observations' own tasks: each trial's fit ({trial, rms_deg, duration,
    #: observed_duration}) and its prediction as an NLP point
    trials: list = field(default_factory=list)
    trial_w: list = field(default_factory=list)

    def shares(self):
        """{criterion: weight}."""
        return dict(zip(self.criteria, self.weights))

    def spread(self):
        """Standard deviation of each weight over the bootstrap (NaN without one)."""
        if not self.bootstrap:
            return [float("nan")] * len(self.criteria)
        return [float(v) for v in np.std(np.asarray(self.bootstrap), axis=0, ddof=1)] \
            if len(self.bootstrap) > 1 else [0.0] * len(self.criteria)


class _Search:
    """The outer problem on one set of observations: inner solves cached by weights and run
    in parallel on the executor, the pattern search and the Gauss-Newton refinement (module
    docstring); ``history`` one row per outer iteration."""

    def __init__(self, wp, obs, executor, duration_weight, callback, t_start, w_ref=None):
        from .executors import SerialExecutor

        self.wp, self.obs, self.w_ref = wp, obs, w_ref
        self.executor = executor or SerialExecutor()
        self.duration_weight, self.callback, self.t_start = duration_weight, callback, t_start
        self.cache, self.history = {}, []
        self.stopped = False

    def evaluate(self, thetas, incumbent, also_reference=True, explore=False):
        """Inner solves at ``thetas``, warm from the incumbent (an InnerResult; with the
        observations' own tasks, one per trial; or an NLP point for every trial) and
        (``also_reference``) from the base problem's optimum too, or with the trials' own
        tasks from each trial's observed motion: the better optimum
        (WeightedProblem.best_of). ``explore``: also from the posture guesses and, per
        trial, from the other trials' solutions (_trials_task). Returns (result, Fit or
        None) per theta; a result is an InnerResult, or a list of one per trial."""
        todo = [th for th in thetas if _key(th) not in self.cache]
        if not todo:
            return [self.cache[_key(th)] for th in thetas]
        ref = [self.w_ref] if also_reference and self.w_ref is not None and \
            (self.obs.tasks is None or explore) else []
        obs = self.obs
        if obs.tasks is None:
            w0 = incumbent if isinstance(incumbent, np.ndarray) else incumbent.w
            motion = (obs.tau, obs.mean, obs.duration) if explore else None
            payloads, task = [(th, [w0] + ref, motion) for th in todo], _inner_task
        else:
            n = len(obs.tasks)
            w0 = [incumbent] * n if isinstance(incumbent, np.ndarray) else \
                [r.w for r in incumbent]
            starts = [[w] + ref for w in w0]
            motions = [(obs.tau, obs.q[k], obs.durations[k]) for k in range(n)] \
                if explore or also_reference else None
            payloads = [(th, obs.tasks, starts, motions, explore) for th in todo]
            task = _trials_task
        results = self.executor.map(task, payloads, context=self.wp)
        for th, r in zip(todo, results):
            self.cache[_key(th)] = (r, self.fit(r))
        return [self.cache[_key(th)] for th in thetas]

    def fit(self, r):
        """The Fit of an evaluation's result, None when an inner solve missed its
        constraints."""
        if isinstance(r, list):
            return trials_fit(r, self.obs, self.duration_weight)[0] \
                if all(_solved(x) for x in r) else None
        return inner_fit(r, self.obs, self.duration_weight) if _solved(r) else None

    def residuals(self, r):
        if isinstance(r, list):
            return trials_residuals(r, self.obs, self.duration_weight)
        return residuals(r.tau, r.q, r.final_time, self.obs, self.duration_weight, r.hand)

    def report(self, phase, step, theta, best_fit, solved, tried):
        info = {"iteration": len(self.history) + 1, "phase": phase, "step": float(step),
                "weights": [float(v) for v in theta], "loss": best_fit.loss,
                "rms_deg": best_fit.rms_deg, "duration": best_fit.duration,
                "solved": solved, "tried": tried, "evaluations": len(self.cache),
                "elapsed": time.perf_counter() - self.t_start}
        self.history.append(info)
        if self.callback is not None and self.callback(info) is False:
            self.stopped = True

    def start(self, theta, w_start):
        theta = np.asarray(theta, dtype=float)
        (best, best_fit), = self.evaluate([theta], w_start, explore=True)
        if best_fit is None:
            worst = max(best, key=lambda r: r.violation) if isinstance(best, list) else best
            raise ProblemError(f"the inner problem at the starting weights {theta.tolist()} "
                               f"was not solved (violation {worst.violation:.1e})")
        return theta, best, best_fit

    def pattern(self, theta, best, best_fit, step, min_step, max_iterations):
        """Moves of mass ``step`` between criteria, the best taken, the step halved when none
        improves, down to ``min_step``."""
        it = 0
        while step >= min_step and it < max_iterations and not self.stopped:
            it += 1
            moves = simplex_moves(theta, step)
            results = self.evaluate(moves, best)
            scored = [(f.loss, k) for k, (r, f) in enumerate(results) if f is not None]
            if scored and min(scored)[0] < best_fit.loss - 1e-9:
                k = min(scored)[1]
                theta, (best, best_fit) = moves[k], results[k]
            else:
                step /= 2.0
            self.report("pattern", step, theta, best_fit, len(scored), len(moves))
        return theta, best, best_fit

    def gauss_newton(self, theta, best, best_fit, h=0.01, iterations=8):
        """Gauss-Newton on the simplex: the residuals' Jacobian in the simplex's tangent
        directions by forward differences of warm inner solves (in parallel), the step by
        least squares with theta + step >= 0, a line search of three lengths (in parallel);
        stops when a step improves F by less than 1e-6 relative."""
        from scipy.optimize import minimize

        k = theta.size
        basis = np.linalg.svd(np.eye(k) - 1.0 / k)[0][:, :k - 1]      # orthonormal, sum 0
        for _ in range(iterations):
            if self.stopped:
                break
            r0 = self.residuals(best)
            probes, signs = [], []
            for i in range(k - 1):
                d = basis[:, i] * h
                sign = 1.0 if np.all(theta + d >= 0) else -1.0
                if not np.all(theta + sign * d >= 0):
                    d = d * min(1.0, 0.5 * theta[theta > 0].min() / np.abs(d).max())
                probes.append(np.clip(theta + sign * d, 0.0, None))
                signs.append(sign * np.linalg.norm(d) / h)
            res = self.evaluate(probes, best, also_reference=False)   # the same basin
            if any(f is None for _, f in res):
                break
            J = np.column_stack([(self.residuals(r) - r0) / (sg * h)
                                 for (r, _), sg in zip(res, signs)])

            def obj(z):
                v = r0 + J @ z
                return float(v @ v)

            cons = [{"type": "ineq", "fun": lambda z: theta + basis @ z}]
            z = minimize(obj, np.zeros(k - 1), constraints=cons, method="SLSQP").x
            cands = [np.clip(theta + a * (basis @ z), 0.0, None) for a in (1.0, 0.5, 0.25)]
            cands = [c / c.sum() for c in cands]
            out = self.evaluate(cands, best)
            scored = [(f.loss, i) for i, (_, f) in enumerate(out) if f is not None]
            if not scored or min(scored)[0] >= best_fit.loss * (1 - 1e-6):
                self.report("gauss-newton", 0.0, theta, best_fit, len(scored), len(cands))
                break
            i = min(scored)[1]
            step = float(np.abs(cands[i] - theta).sum())
            theta, (best, best_fit) = cands[i], out[i]
            self.report("gauss-newton", step, theta, best_fit, len(scored), len(cands))
        return theta, best, best_fit


def _search(wp, obs, theta0, w_start, executor, step, min_step, max_iterations,
            duration_weight, callback, t_start, refine=True, w_ref=None):
    """The pattern search then (``refine``) Gauss-Newton, from theta0 (its inner solve warm
    from w_start; every candidate also from ``w_ref``, default w_start); returns (theta,
    InnerResult, Fit, history, inner solves)."""
    search = _Search(wp, obs, executor, duration_weight, callback, t_start,
                     w_start if w_ref is None else w_ref)
    theta, best, best_fit = search.start(theta0, w_start)
    theta, best, best_fit = search.pattern(theta, best, best_fit, step, min_step,
                                           max_iterations)
    if refine and theta.size > 1:
        theta, best, best_fit = search.gauss_newton(theta, best, best_fit)
    return theta, best, best_fit, search.history, len(search.cache)


def _key(theta):
    return tuple(np.round(np.asarray(theta, dtype=float), 9))


def identify(spec, observations, criteria, scales=None, executor=None, start=None,
             step=0.25, min_step=0.01, max_iterations=60, duration_weight=1.0,
             steps_per_interval=None, compiled=True, bootstrap=0, seed=0, callback=None,
             strict_bounds=True, refine=True, reference=None):
    """Identify the weights of ``criteria`` on the problem file mapping ``spec`` (its task:
    start, target, bounds; module docstring) that best match ``observations``.

    ``scales``: the s_i (default :func:`reference_scales`; the inner solves start from the
    base problem's optimum either way); ``start``: the starting weights (default equal); ``bootstrap``: that many resamples of the trials (with replacement, by
    ``seed``), each identified from the result with a step of 2 ``min_step``, for the
    weights' spread. ``refine``: Gauss-Newton after the pattern search. ``reference``:
    ``(scales, w)`` instead of :func:`reference_scales` (the same model and criteria on a
    neighbouring task: leave-one-out folds). ``callback(info)`` after every outer iteration
    (False stops)."""
    t_start = time.perf_counter()
    basis, base = criteria_problem(spec, criteria, strict_bounds)
    k = len(criteria)
    # the base problem's optimum: the scales (unless given) and the first inner solve's start
    # (an inner solve from a cold guess may land in another basin of a problem with several);
    # ``reference`` (scales, w) of a neighbouring identification skips that solve
    if reference is not None:
        ref_scales, w_ref = reference
    else:
        ref_scales, w_ref = reference_scales(basis, base, steps_per_interval, compiled,
                                             executor)
    scales = ref_scales if scales is None else scales
    wp = WeightedProblem(basis, scales, steps_per_interval, compiled)
    theta0 = np.full(k, 1.0 / k) if start is None else np.asarray(start, dtype=float)
    if theta0.shape != (k,) or np.any(theta0 < 0) or not math.isclose(theta0.sum(), 1.0):
        raise ProblemError(f"start: {k} non-negative weights summing to 1, got {start}")
    theta, best, best_fit, history, solves = _search(
        wp, observations, theta0, w_ref, executor, step, min_step, max_iterations,
        duration_weight, callback, t_start, refine)
    resampled = []
    per_trial = isinstance(best, list)
    if bootstrap:
        rng = np.random.default_rng(seed)
        n = observations.q.shape[0]
        for b in range(int(bootstrap)):
            idx = rng.integers(0, n, n)
            th, _, _, _, used = _search(wp, observations.subset(idx), theta,
                                        [best[i] for i in idx] if per_trial else best.w,
                                        executor, 2 * min_step, min_step, max_iterations,
                                        duration_weight, None, t_start, refine, w_ref=w_ref)
            solves += used
            resampled.append([float(v) for v in th])
    trials, trial_w = [], []
    if per_trial:
        # each trial's own prediction; the motion of the problem's own task (the trials'
        # mean start and end) at the identified weights, from the trials' optima and the
        # base's: the identified criterion's prediction the rest of the suite takes
        _, fits = trials_fit(best, observations, duration_weight)
        trials = [{"trial": name, "rms_deg": f.rms_deg, "duration": f.duration,
                   "observed_duration": f.observed_duration}
                  for name, f in zip(observations.names, fits)]
        trial_w = [r.w for r in best]
        best = wp.best_of(theta, [w_ref] + trial_w)
        solves += len(trial_w) + 1
    return Identification(
        criteria=list(criteria), weights=[float(v) for v in theta],
        scales=[float(s) for s in scales], fit=best_fit, final_time=best.final_time,
        tau=best.tau, q=best.q, w=best.w, inner_success=best.success,
        evaluations=solves, iterations=len(history),
        seconds=time.perf_counter() - t_start, history=history, bootstrap=resampled,
        message=f"{len(history)} outer iterations, {solves} inner solves",
        steps_per_interval=wp.spi, hand=best.hand, trials=trials, trial_w=trial_w)


def forward(spec, criteria, weights, scales, steps_per_interval=None, compiled=True,
            strict_bounds=True, w0=None, motions=()):
    """The inner problem solved at ``weights`` (a prediction under a known criterion, e.g.
    to generate trials with known weights) from ``w0`` (an NLP point, or a list of them: the
    best optimum of those starts, WeightedProblem.best_of; default the cold and the
    posture guesses, :func:`initial_guesses`) and from ``motions`` ((tau, q, T) each, e.g.
    the trials the weights were identified from) moved onto the task
    (WeightedProblem.transplant): ``(InnerResult, WeightedProblem)``."""
    basis, _ = criteria_problem(spec, criteria, strict_bounds)
    wp = WeightedProblem(basis, scales, steps_per_interval, compiled)
    starts = wp.guesses() if w0 is None else (list(w0) if isinstance(w0, list) else [w0])
    starts = starts + [wp.transplant(*m) for m in motions]
    return wp.best_of(np.asarray(weights, dtype=float), starts), wp


def weighted_spec(spec, criteria, weights, scales, name=None):
    """The problem file (mapping) of ``spec`` whose objective is the criteria at the goal
    weights theta_i / s_i: the identified criterion as a problem anyone can solve again."""
    from .definitions import expand_extends

    spec = expand_extends(dict(spec))
    own = dict(spec.get("objective") or {})
    objective = {}
    for c, th, sc in zip(criteria, weights, scales):
        settings = dict(own.get(c) or CRITERIA[c] or {})
        settings["weight"] = float(th) / float(sc)
        objective[c] = settings
    out = {**spec, "objective": objective, "name": name or f"{spec.get('name', 'problem')}"
           "_identified"}
    out["description"] = (f"{spec.get('description', out['name'])}; objective identified "
                          "from trials: " + ", ".join(f"{c} {th:.3f}" for c, th in
                                                      zip(criteria, weights)))
    return out


def confirm(spec, ident, strict_bounds=True):
    """The identified criterion checked at the problem file's own grid: the inner problem
    (one compiled NLP for any weights) solved at the identified weights on the problem's
    steps per interval, warm from the identification's motion, re-simulated adaptively and
    judged like every prediction (solution.checked_solution: ``success`` says whether it
    meets its constraints). Returns the :class:`solution.Solution` and the
    :class:`definitions.Definition` of :func:`weighted_spec` it is a solution of."""
    import yaml

    from .definitions import load_definition
    from .solution import Trajectory, checked_solution
    from .transcription import transcribe

    t0 = time.perf_counter()
    text = yaml.safe_dump(weighted_spec(spec, ident.criteria, ident.weights, ident.scales))
    definition = load_definition(problem_yaml=text,
                                 strict_bounds=_strict(yaml.safe_load(text), strict_bounds))
    prob = definition.problem
    basis, _ = criteria_problem(spec, ident.criteria, strict_bounds)
    spi = int(prob.steps_per_interval)
    wp = WeightedProblem(basis, ident.scales, spi)
    fine, _ = wp.nlp()
    coarse = transcribe(basis, ident.steps_per_interval or spi)
    if ident.w.size != coarse.n_w:
        raise ProblemError("the identification's solution does not fit its problem's grid")
    r = wp.solve(ident.weights, fine.from_coarser(coarse, ident.w))
    tau, X, u = fine.trajectory(r.w)
    _, U, T = fine.split(r.w)
    raw = wp.terms(r.w)
    terms = {c: float(th) / float(sc) * raw[c]
             for c, th, sc in zip(ident.criteria, ident.weights, ident.scales)}
    return checked_solution(definition, "identification", prob, fine.to_design(r.w),
                            sum(terms.values()), Trajectory(tau, X, u, T, U),
                            fine.violations(r.w), terms, spi, time.perf_counter() - t0, None,
                            1, 0, r.iterations, 1, False), definition


class CriterionMotion:
    """The motions a known criterion predicts, for any start and end posture of the task of
    ``spec``: ``motion(start, end)`` -> :class:`InnerResult` (the criteria at ``weights``,
    normalised by ``scales``, default :func:`reference_scales`). One NLP for every posture
    (the target and x0 are its parameter and bound); each motion the best optimum from the
    base problem's, the posture guesses (:func:`initial_guesses`) and the ``pool`` latest
    motions (WeightedProblem.best_of: the optima of neighbouring tasks lie in basins one
    start misses). What the synthetic
    subject's criterion trials are generated by (arm_mocap synth --criterion)."""

    pool = 4

    def __init__(self, spec, criteria, weights, scales=None, steps_per_interval=4,
                 compiled=True):
        basis, base = criteria_problem(spec, list(criteria))
        ref_scales, self.w_ref = reference_scales(basis, base, steps_per_interval, compiled)
        self.scales = ref_scales if scales is None else np.asarray(scales, dtype=float)
        self.criteria = list(criteria)
        self.weights = np.asarray(weights, dtype=float)
        if self.weights.shape != (len(self.criteria),) or np.any(self.weights < 0) or \
                not math.isclose(self.weights.sum(), 1.0):
            raise ProblemError(f"weights: {len(self.criteria)} non-negative numbers summing "
                               f"to 1, got {list(weights)}")
        self.wp = WeightedProblem(basis, self.scales, steps_per_interval, compiled)
        self._latest = []

    def __call__(self, start, end, start_rate=None):
        n = self.wp.problem.n_q
        x0 = np.concatenate([np.asarray(start, float),
                             np.zeros(n) if start_rate is None else start_rate])
        r = self.wp.best_of(self.weights, [self.w_ref] + self.wp.guesses()
                            + self._latest[-self.pool:], task=self.wp.task(x0, end))
        if _solved(r):
            self._latest.append(r.w)
        else:
            raise ProblemError(f"the criterion's motion from {np.degrees(start).round(1)} to "
                               f"{np.degrees(end).round(1)} deg was not found (violation "
                               f"{r.violation:.1e})")
        return r
