"""Problem definitions: the built-in problems and problems written in YAML.

A definition names a model, the initial state, terminal conditions, control and final-time
bounds with their resolutions (the GA's encoding), path constraints, objective terms with
weights, and default GA and SQP settings (see problems/*.yaml). ``load_definition`` applies a
goal's overrides (seed, population, nodes, settings, weights, load, strict bounds) and returns
a :class:`Definition` ready to solve.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from arm_model.errors import GraphError, ModelError
from arm_model.model import load_builtin

from .problem_schema import SCHEMA, check_section, validate
from .goals import GOALS, Objective
from .problem import OptimalControlProblem, PathConstraint, ProblemError, Terminal

PROBLEMS_DIR = Path(__file__).parent / "problems"
YAML_PROBLEMS = ("planar_min_time", "bio_reach", "bio_lift", "bio_reach_3pt",
                 "bio_reach_3pt_act", "arm26_reach", "arm26_lift")
BUILTIN_PROBLEMS = ("schaffer_f6",) + YAML_PROBLEMS

GA_KEYS = set(SCHEMA.fields["ga"].fields)        # the problem file's layout owns the keys
SQP_KEYS = set(SCHEMA.fields["sqp"].fields)
METHODS = ("hybrid", "multistart", "ga-sqp")


@dataclass
class Definition:
    """A problem with the optimiser settings it is to be solved with."""

    name: str
    problem: object
    ga: dict = field(default_factory=dict)
    sqp: dict = field(default_factory=dict)
    seed: int = 0
    description: str = ""
    source: dict = field(default_factory=dict)
    task: int | None = None        # the thesis task it predicts (section 5.2.4), if stated
    model: str | None = None       # the built-in arm_model model it is posed on

    def ga_options(self):
        """The GA's options (ga.GAOptions) from the ``ga`` section, seeded by the seed."""
        from .problem_schema import ga_options

        return ga_options(self.ga, f"problem {self.name}", seed=self.seed)

    def resolved(self):
        """The problem file that reproduces this definition exactly: the source with its
        ``extends`` resolved and every override written in (nodes, bounds, weights, load,
        muscle law, GA and solver settings; the seed is the result's own field).
        ``load_definition(problem_yaml=
        yaml.safe_dump(d.resolved()))`` builds the same problem (what a result records)."""
        prob = self.problem
        if not isinstance(prob, OptimalControlProblem):
            return {"name": self.name, "ga": dict(self.ga), "sqp": dict(self.sqp)}
        out = {k: v for k, v in self.source.items() if k != "extends"}
        term = dict(out.get("terminal") or {})
        term["weight"] = float(prob.terminal.weight)
        ctl = {"lower": prob.control_lower.tolist(), "upper": prob.control_upper.tolist(),
               "resolution": float(prob.resolution[0])}
        out.update({
            "name": self.name, "nodes": int(prob.nodes), "x0": prob.x0.tolist(),
            "params": {k: float(v) for k, v in prob.params.items()},
            "terminal": term, "controls": ctl,
            "final_time": {"lower": float(prob.time_bounds[0]),
                           "upper": float(prob.time_bounds[1]),
                           "resolution": float(prob.resolution[-1])},
            "path_weight": float(prob.path_weight),
            "objective": prob.objective.spec(),
            "steps_per_interval": int(prob.steps_per_interval),
            "transcription": prob.transcription,
            "ga": dict(self.ga), "sqp": dict(self.sqp)})
        if self.model_variant.get("muscle_law"):
            out["muscle_law"] = self.model_variant["muscle_law"]
        return out

    @property
    def model_variant(self):
        """What the model of the problem is, beyond its name: the muscle-law override (None:
        the model file's laws), activation dynamics, and every parameter's value."""
        prob = self.problem
        if not isinstance(prob, OptimalControlProblem):
            return {}
        m = prob.model
        return {"model": m.name, "muscle_law": getattr(prob, "muscle_law", None),
                "activation_dynamics": bool(m.n_a),
                "parameters": {k: float(v) for k, v in
                               m.parameter_values(prob.params).items()}}


def _get(d, key, kind, where):
    if key not in d:
        raise ProblemError(f"{where}: missing '{key}'")
    try:
        return kind(d[key])
    except (TypeError, ValueError):
        raise ProblemError(f"{where}: '{key}' must be {kind.__name__}, got {d[key]!r}") from None


def build_problem(spec, load=None, strict_bounds=False, nodes=None, weights=None,
                  muscle_law=None):
    """An :class:`OptimalControlProblem` from a definition mapping (see problems/*.yaml).

    ``muscle_law`` overrides the file's ``muscle_law`` ('hill': eq. 2.1 as in the thesis,
    'hill_smooth': its C-infinity form, arm_model.graph.muscle_laws)."""
    if not isinstance(spec, dict):
        raise ProblemError("a problem definition must be a mapping")
    name = str(spec.get("name", "problem"))
    where = f"problem {name}"
    if nodes:
        check_section("nodes", nodes, where)
    if load is not None and not np.isfinite(load):
        raise ProblemError(f"{where}: load must be a finite mass in kg (negative: the "
                           f"problem's own), got {load!r}")
    model_name = spec.get("model")
    if not model_name:
        raise ProblemError(f"{where}: missing 'model'")
    law = muscle_law or spec.get("muscle_law")
    if law is not None and law not in ("hill", "hill_smooth"):
        raise ProblemError(f"{where}: muscle_law must be hill (eq. 2.1) or hill_smooth, not "
                           f"{law!r}")
    try:
        model = load_builtin(str(model_name), muscle_law=law,
                             activation_dynamics=bool(spec.get("activation_dynamics")))
    except (ModelError, GraphError) as exc:
        raise ProblemError(f"{where}: {exc}") from None
    params = dict(spec.get("params") or {})
    if load is not None and load >= 0:
        if "eff_load" not in model.parameter_values():
            raise ProblemError(f"{where}: model {model_name} has no end-effector load")
        params["eff_load"] = float(load)
    try:
        model.parameter_values(params)
    except ModelError as exc:
        raise ProblemError(f"{where}: {exc}") from None
    x0 = np.asarray(spec.get("x0", np.zeros(model.n_x)), dtype=float)
    term = spec.get("terminal") or {}
    kind = term.get("kind", "end_effector")
    if kind == "end_effector" and "target_posture" in term:
        posture = np.asarray(term["target_posture"], dtype=float)
        if posture.size != model.n_q:
            raise ProblemError(f"{where}: target_posture needs {model.n_q} angles")
        target = model.end_effector(posture[None], params)[0, :2]
    elif kind == "state":
        target = np.array([np.nan if v is None else float(v) for v in term.get("target", [])])
    else:
        target = np.asarray(term.get("target", []), dtype=float)
    terminal = Terminal(kind, target, float(term.get("weight", 1000.0)),
                        rest=str(term.get("rest", "end_effector")),
                        posture=posture if kind == "end_effector" and "target_posture" in term
                        else None)
    ctl = spec.get("controls") or {}
    lo, hi = ctl.get("lower", -1.0), ctl.get("upper", 1.0)
    if strict_bounds:
        if "strict_lower" not in ctl:
            raise ProblemError(f"{where}: has no strict control bounds")
        lo, hi = ctl["strict_lower"], ctl["strict_upper"]
    ft = spec.get("final_time") or {}
    paths = []
    for pc in spec.get("path_constraints") or []:
        coord = pc.get("coordinate")
        if coord not in model.coordinates:
            raise ProblemError(f"{where}: path constraint on unknown coordinate {coord!r}")
        paths.append(PathConstraint(model.coordinates.index(coord), float(pc["lower"]),
                                    float(pc["upper"]), str(pc.get("name", coord))))
    limits = spec.get("joint_limits")
    if limits not in (None, "coordinate_ranges"):
        raise ProblemError(f"{where}: joint_limits must be 'coordinate_ranges' (the model's "
                           f"coordinate ranges as path constraints), not {limits!r}")
    if limits:
        if not model.coordinate_ranges:
            raise ProblemError(f"{where}: model {model_name} has no coordinate ranges")
        for coord, (lo_q, hi_q) in model.coordinate_ranges.items():
            paths.append(PathConstraint(model.coordinates.index(coord), float(lo_q),
                                        float(hi_q), f"{coord} range"))
    weights = dict(weights or {})
    objective = build_objective(spec.get("objective") or {}, weights, where)
    try:
        objective.check(model)
    except ProblemError as exc:
        raise ProblemError(f"{where}: objective.{exc}") from None
    if "terminal" in weights:
        terminal.weight = float(weights["terminal"])
    problem = OptimalControlProblem(
        model, x0, terminal, nodes=int(nodes or spec.get("nodes", 21)),
        control_lower=lo, control_upper=hi,
        time_bounds=(float(ft.get("lower", 0.1)), float(ft.get("upper", 3.0))),
        objective=objective, path_constraints=paths,
        path_weight=float(weights.get("path", spec.get("path_weight", 1000.0))),
        params=params, steps_per_interval=int(spec.get("steps_per_interval", 4)),
        control_resolution=float(ctl.get("resolution", 0.1)),
        time_resolution=float(ft.get("resolution", 0.01)), name=name,
        transcription=str(spec.get("transcription", "multiple_shooting")))
    problem.muscle_law = law
    return problem


#: the weights a goal's ``weights`` override may name beside the goals (goals.GOALS)
PENALTY_WEIGHTS = ("terminal", "path")


def build_objective(obj_spec, weights=None, where="problem"):
    """The :class:`goals.Objective` of a problem file's ``objective`` section: one goal per
    key (goals.GOALS), its ``weight`` replaced by ``weights[key]`` where given. With no
    final_time entry the objective is the final time (weight 1, power 1); a goal weighted
    by ``weights`` must be in the file."""
    weights = dict(weights or {})
    unknown = set(weights) - set(GOALS) - set(PENALTY_WEIGHTS)
    if unknown:
        raise ProblemError(f"{where}: unknown objective weights {sorted(unknown)} (known: "
                           f"{', '.join(list(GOALS) + list(PENALTY_WEIGHTS))})")
    spec = dict(obj_spec)
    spec.setdefault("final_time", {"weight": 1.0, "power": 1})
    for name in weights:
        if name in GOALS and name not in spec:
            raise ProblemError(f"{where}: a weight for goal {name} needs that goal in the "
                               "problem's objective")
    goals = []
    for name, g in spec.items():
        if name not in GOALS:
            raise ProblemError(f"{where}: unknown goal {name!r} (known: {', '.join(GOALS)})")
        g = dict(g or {})
        g["weight"] = float(weights.get(name, g.get("weight", 1.0)))
        try:
            goals.append(GOALS[name](**g))
        except TypeError as exc:
            raise ProblemError(f"{where}: objective.{name}: {exc}") from None
        except ProblemError as exc:
            raise ProblemError(f"{where}: objective.{name}: {exc}") from None
    try:
        return Objective(goals)
    except ProblemError as exc:
        raise ProblemError(f"{where}: {exc}") from None


def parse_yaml(text):
    try:
        spec = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ProblemError(f"bad problem YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(spec, dict):
        raise ProblemError("problem YAML must be a mapping")
    return spec


#: sections of a problem that ``extends`` merges key by key (the others it replaces)
MERGED_SECTIONS = ("ga", "sqp", "params")


def expand_extends(spec, where="problem", _seen=()):
    """``spec`` with its ``extends: BASE`` resolved: the built-in BASE's fields (itself
    expanded), ga, sqp and params merged key by key with this file's, every other field
    replaced. A base that is not a built-in YAML problem, or a cycle, is a ProblemError."""
    base_name = spec.get("extends")
    if base_name is None:
        return spec
    if not isinstance(base_name, str) or base_name not in YAML_PROBLEMS:
        raise ProblemError(f"{where}: extends {base_name!r} is not a built-in problem "
                           f"({', '.join(YAML_PROBLEMS)})")
    if base_name in _seen:
        raise ProblemError(f"{where}: extends {base_name!r} again (a cycle: "
                           f"{' -> '.join(_seen + (base_name,))})")
    base = parse_yaml((PROBLEMS_DIR / f"{base_name}.yaml").read_text())
    base = expand_extends(base, f"problem {base_name}", _seen + (base_name,))
    out = dict(base)
    for k, v in spec.items():
        if k == "extends":
            continue
        if k in MERGED_SECTIONS and isinstance(v, dict) and isinstance(base.get(k), dict):
            out[k] = {**base[k], **v}
        else:
            out[k] = v
    return out


def builtin_spec(problem):
    """A built-in problem's file as a mapping, its ``extends`` resolved."""
    return _builtin_spec(problem)


def _builtin_spec(problem):
    if problem not in YAML_PROBLEMS:
        raise ProblemError(f"unknown problem {problem!r}; built-in problems: "
                           f"{', '.join(BUILTIN_PROBLEMS)}")
    return expand_extends(parse_yaml((PROBLEMS_DIR / f"{problem}.yaml").read_text()),
                          f"problem {problem}", (problem,))


def problem_model(problem):
    """The model a built-in problem names, without building the problem."""
    return str(_builtin_spec(problem)["model"])


def problem_control_bounds(problem):
    """``(relaxed, strict)`` control bounds a built-in problem's file states, each a
    ``(lower, upper)`` pair as written (numbers or lists); strict defaults to relaxed."""
    c = _builtin_spec(problem).get("controls") or {}
    relaxed = (c.get("lower"), c.get("upper"))
    return relaxed, (c.get("strict_lower", relaxed[0]), c.get("strict_upper", relaxed[1]))


def problem_task(problem):
    """The thesis task (section 5.2.4) a built-in problem states that it predicts (its
    ``task`` field), without building the problem; None when it states none."""
    spec = _builtin_spec(problem)
    if "task" in spec:
        check_section("task", spec["task"], _where(spec, problem))
    return int(spec["task"]) if spec.get("task") is not None else None


def _where(spec, problem):
    """How messages name the problem: by the file's name, else the built-in's."""
    return f"problem {spec.get('name', problem or 'problem')}"


def load_definition(problem="", problem_yaml="", seed=0, population=0, nodes=0,
                    settings=None, weights=None, load=None, strict_bounds=False,
                    dimension=None, muscle_law=None):
    """A :class:`Definition` from a built-in name or YAML text plus overrides.

    ``settings`` holds GA settings (population, mutation_rate, mean_crossovers, i_max, d_max,
    n_g, max_generations) and SQP settings (n_sqp, final_iterations, final_candidates, life,
    finish, hybrid)."""
    if not (0 <= int(seed) < 2 ** 63):     # numpy's generators take non-negative seeds
        raise ProblemError(f"seed: must be a whole number from 0 to 2**63 - 1, got {seed}")
    settings = dict(settings or {})
    unknown = set(settings) - GA_KEYS - SQP_KEYS - {"dimension", "seed"}
    if unknown:
        raise ProblemError(f"unknown settings {sorted(unknown)}; known: "
                           f"{sorted(GA_KEYS | SQP_KEYS | {'dimension'})}")
    if problem and problem_yaml:
        raise ProblemError("give a built-in problem name or YAML text, not both")
    if problem == "schaffer_f6":
        from .problems.schaffer import SchafferF6

        dim = int(settings.pop("dimension", dimension or 2))
        spec = {"name": "schaffer_f6", "ga": {"population": 20}, "sqp": {"n_sqp": 5}}
        prob = SchafferF6(dim)
    else:
        if problem:
            if problem not in YAML_PROBLEMS:
                raise ProblemError(f"unknown problem {problem!r}; built-in problems: "
                                   f"{', '.join(BUILTIN_PROBLEMS)}")
            text = (PROBLEMS_DIR / f"{problem}.yaml").read_text()
        elif problem_yaml.strip():
            text = problem_yaml
        else:
            raise ProblemError("no problem given (a built-in name or YAML text)")
        spec = parse_yaml(text)
        spec = expand_extends(spec, _where(spec, problem), (problem,) if problem else ())
        validate(spec, _where(spec, problem), text)
        prob = build_problem(spec, load=load, strict_bounds=strict_bounds,
                             nodes=nodes or None, weights=weights, muscle_law=muscle_law)
    ga = dict(spec.get("ga") or {})
    sqp = dict(spec.get("sqp") or {})
    ga.update({k: v for k, v in settings.items() if k in GA_KEYS})
    sqp.update({k: v for k, v in settings.items() if k in SQP_KEYS})
    if population:
        ga["population"] = int(population)
    check_section("ga", ga, _where(spec, problem))
    check_section("sqp", sqp, _where(spec, problem))
    return Definition(name=str(spec.get("name", "problem")), problem=prob, ga=ga, sqp=sqp,
                      seed=int(seed), description=str(spec.get("description", "")),
                      task=int(spec["task"]) if spec.get("task") is not None else None,
                      model=str(spec["model"]) if spec.get("model") else None, source=spec)
