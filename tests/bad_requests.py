"""Bad requests of every kind the suite's nodes serve, and a campaign that sends them.

Shared by ``tests/test_bad_requests.py`` (every bad request is answered with an error that
says what is wrong, and the node answers the good request that follows) and
``bench/bad_requests.py`` (the same campaign, judged on the time the good request takes:
at most 1 s, issue 12).

Each kind is a service or the optimizer's action. ``bad(kind, rng)`` builds one request that
the node must refuse: a good request with one field made hostile (NaN, infinities, huge or
negative counts, sizes that disagree, unknown names, paths that are not bags, text that is
not a graph or a problem, ...); ``probe(kind)`` is the good request sent after each.
(No NUL characters: a ROS string ends at the first one, so "x\0" arrives as "x".)
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "src" / "arm_model" / "arm_model" / "models"

HOSTILE_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -1.0, 5e-324)
HOSTILE_NAMES = ("", "tripod", "x" * 5000, "../../etc/passwd", "bio_arm\x01", "planar manipulator",
                 "é", "/", "bio_reach; rm -rf /")
MODEL = "planar_manipulator"


@dataclass
class Services:
    """Where the campaign's files are: a good trial bag, a predicted bag, scratch space."""
    good_bag: Path
    predicted_bag: Path
    scratch: Path


def _dyn_request(**kw):
    """A good evaluate_dynamics request, with the fields of ``kw`` replaced."""
    from arm_interfaces.srv import EvaluateDynamics
    return EvaluateDynamics.Request(**{"name": MODEL, "batch": 2,
                                       "x": [0.1, 0.2, 0.0, 0.0] * 2, "u": [1.0, -1.0] * 2,
                                       **kw})


def _bad_dynamics(rng):
    k = rng.integers(9)
    if k == 0:
        return _dyn_request(name=str(rng.choice(HOSTILE_NAMES)))
    if k == 1:
        return _dyn_request(batch=int(rng.choice([0, 3, 2**31, 2**32 - 1])))
    if k == 2:
        x = [0.1, 0.2, 0.0, 0.0] * 2
        x[int(rng.integers(8))] = float(rng.choice(HOSTILE_FLOATS[:3]))
        return _dyn_request(x=x)
    if k == 3:
        return _dyn_request(u=[float(rng.choice(HOSTILE_FLOATS[:3]))] * 4)
    if k == 4:
        return _dyn_request(u=[0.0] * int(rng.choice([0, 1, 3, 5, 1000])))
    if k == 5:
        return _dyn_request(parameter_names=["m2", "l1"], parameter_values=[1.0])
    if k == 6:
        return _dyn_request(parameter_names=["no_such_parameter"], parameter_values=[1.0])
    if k == 7:
        return _dyn_request(parameter_names=["m2"],
                            parameter_values=[float(rng.choice(HOSTILE_FLOATS[:3]))])
    return _dyn_request(x=[0.0] * int(rng.choice([0, 1, 7, 9])), with_jacobians=True)


def _sim_request(**kw):
    """A good simulate request, with the fields of ``kw`` replaced."""
    from arm_interfaces.srv import Simulate
    return Simulate.Request(**{"name": MODEL, "x0": [0.0] * 4, "final_time": 0.5, "nodes": 3,
                               "controls": [1.0, 0.5] * 3, "samples": 0, **kw})


def _bad_simulate(rng):
    k = rng.integers(8)
    if k == 0:
        return _sim_request(final_time=float(rng.choice([math.nan, math.inf, -1.0, 0.0])))
    if k == 1:
        return _sim_request(nodes=int(rng.choice([0, 1, 4, 2**32 - 1])))
    if k == 2:
        return _sim_request(controls=[float(rng.choice(HOSTILE_FLOATS[:3]))] * 6)
    if k == 3:
        return _sim_request(x0=[0.0] * int(rng.choice([1, 3, 5])))
    if k == 4:
        return _sim_request(x0=[math.nan, 0.0, 0.0, 0.0])
    if k == 5:
        return _sim_request(samples=int(rng.choice([1, 2**31, 2**32 - 1])))
    if k == 6:
        return _sim_request(name=str(rng.choice(HOSTILE_NAMES)))
    return _sim_request(parameter_names=["m2"], parameter_values=[])


def _bad_describe(rng):
    from arm_interfaces.srv import DescribeModel
    return DescribeModel.Request(name=str(rng.choice(HOSTILE_NAMES)))


def _bad_graph(rng):
    from arm_interfaces.srv import LoadGraph
    text = (MODELS / "planar_manipulator.graph").read_text()
    k = rng.integers(7)
    if k == 0:
        text = text.replace("(4)=WELD", "(4)=CAM")
    elif k == 1:
        text = text[:int(rng.integers(10, len(text) - 200))]
    elif k == 2:
        text = text.replace("m1", "9^9^9", 1)
    elif k == 3:
        text = "edge[1] := " * int(rng.integers(1, 5000))
    elif k == 4:
        text = "".join(chr(int(c)) for c in rng.integers(1, 0x2FF, size=2000))
    elif k == 5:
        text = "nodes: 99999999999999999999\n" + text
    else:
        return LoadGraph.Request(name="g", graph_text=text, format=str(rng.choice(
            ["cad", "json", "dynaflexx", "osim2"])))
    return LoadGraph.Request(name=f"bad_{int(rng.integers(1e6))}", graph_text=text,
                             format=str(rng.choice(["", "dynaflex", "yaml"])))


def _bad_play(rng, files):
    from arm_interfaces.srv import PlayBag
    k = rng.integers(7)
    req = PlayBag.Request(bag_path=str(files.good_bag), rate=1.0)
    if k == 0:
        req.bag_path = str(rng.choice(["", "/nonexistent/bag", "/", "/proc/self", "\x01"]))
    elif k == 1:
        req.bag_path = str(files.scratch)              # a folder without a bag
    elif k == 2:
        req.rate = float(rng.choice([math.nan, math.inf, -math.inf]))
    elif k == 3:
        req.start_offset = float(rng.choice([math.nan, math.inf, 1e9]))
    elif k == 4:                                       # a bag folder whose MCAP is cut short
        bad = files.scratch / f"cut_{int(rng.integers(1e6))}"
        bad.mkdir()
        for f in files.good_bag.iterdir():
            data = f.read_bytes()
            (bad / f.name).write_bytes(data[:len(data) // 3] if f.suffix == ".mcap" else data)
        req.bag_path = str(bad)
    elif k == 5:                                       # metadata that is not YAML
        bad = files.scratch / f"meta_{int(rng.integers(1e6))}"
        bad.mkdir()
        for f in files.good_bag.iterdir():
            data = f.read_bytes()
            (bad / f.name).write_bytes(b"\xff: [" if f.name == "metadata.yaml" else data)
        req.bag_path = str(bad)
    else:
        req.bag_path = str(MODELS / "planar_manipulator.graph")      # a file, not a bag
    return req


def _bad_compare(rng, files):
    from arm_interfaces.srv import CompareMotion
    k = rng.integers(5)
    req = CompareMotion.Request(predicted_bag=str(files.predicted_bag),
                                observed_bags=[str(files.good_bag)],
                                output_dir=str(files.scratch / "cmp"))
    if k == 0:
        req.predicted_bag = str(rng.choice(["", "/nonexistent", str(files.good_bag)]))
    elif k == 1:
        req.observed_bags = []
    elif k == 2:
        req.observed_bags = [str(rng.choice(["/nonexistent", str(files.predicted_bag),
                                             str(MODELS)]))]
    elif k == 3:
        req.output_dir = str(rng.choice(["/proc/forbidden", "/dev/null/x"]))
    else:
        req.observed_bags = [str(files.scratch)]
    return req


def _bad_goal(rng):
    from arm_interfaces.action import OptimizeMotion
    g = OptimizeMotion.Goal(problem="schaffer_f6", seed=1, load=-1.0)
    k = rng.integers(10)
    if k == 0:
        g.problem = str(rng.choice(HOSTILE_NAMES[1:]))
    elif k == 1:
        g.problem = ""
        g.problem_yaml = str(rng.choice(["{", "- 1\n- 2", "name: x\nnodes: .nan\n",
                                         "\x01\x02", "nodes: 1.8e301\nmodel: bio_arm\n"]))
    elif k == 2:
        g.setting_names, g.setting_values = ["max_generations"], [float(rng.choice(
            [math.nan, math.inf, -1.0, 1e12]))]
    elif k == 3:
        g.setting_names, g.setting_values = ["mutation_rate"], [5.0]
    elif k == 4:
        g.setting_names, g.setting_values = ["no_such_setting"], [1.0]
    elif k == 5:
        g.setting_names, g.setting_values = ["population", "i_max"], [8.0]
    elif k == 6:
        g.problem, g.weight_names, g.weight_values = "planar_min_time", ["no_term"], [1.0]
    elif k == 7:
        g.problem, g.load = "bio_reach", float(rng.choice([math.nan, math.inf]))
    elif k == 8:
        g.problem, g.nodes = "planar_min_time", int(rng.choice([1, 2**32 - 1]))
    else:
        g.population = 2**32 - 1
    return g


def _good_goal():
    from arm_interfaces.action import OptimizeMotion
    return OptimizeMotion.Goal(problem="schaffer_f6", seed=1, population=8, load=-1.0,
                               setting_names=["max_generations"], setting_values=[2.0])


# kind: (service type name, service, bad-request builder needs files?)
KINDS = ("evaluate_dynamics", "simulate", "describe_model", "load_graph", "play", "compare",
         "optimize")


def service_of(kind):
    from arm_interfaces.srv import (CompareMotion, DescribeModel, EvaluateDynamics, LoadGraph,
                                    PlayBag, Simulate)
    return {"evaluate_dynamics": (EvaluateDynamics, "/model_server/evaluate_dynamics"),
            "simulate": (Simulate, "/model_server/simulate"),
            "describe_model": (DescribeModel, "/model_server/describe_model"),
            "load_graph": (LoadGraph, "/model_server/load_graph"),
            "play": (PlayBag, "/mocap_player/play"),
            "compare": (CompareMotion, "/compare_node/compare")}[kind]


def bad(kind, rng, files):
    return {"evaluate_dynamics": lambda: _bad_dynamics(rng), "simulate": lambda: _bad_simulate(rng),
            "describe_model": lambda: _bad_describe(rng), "load_graph": lambda: _bad_graph(rng),
            "play": lambda: _bad_play(rng, files), "compare": lambda: _bad_compare(rng, files),
            "optimize": lambda: _bad_goal(rng)}[kind]()


def probe(kind, files):
    """(service type, service, request) of the good request that follows a bad one, and a
    check of its response (the node that served the bad request serves this one)."""
    from arm_interfaces.srv import EvaluateDynamics, PlayBag
    from std_srvs.srv import Trigger
    if kind in ("evaluate_dynamics", "simulate", "describe_model", "load_graph"):
        return (EvaluateDynamics, "/model_server/evaluate_dynamics", _dyn_request(),
                lambda r: r.success and len(r.xdot) == 8)
    if kind == "play":
        return (PlayBag, "/mocap_player/play",
                PlayBag.Request(bag_path=str(files.good_bag), rate=50.0),
                lambda r: r.success and r.messages > 0)
    if kind == "compare":
        return (Trigger, "/compare_node/topics_status", Trigger.Request(),
                lambda r: r.success is not None and isinstance(r.message, str))
    return None


@dataclass
class Exchange:
    request: str          # what was sent (repr, shortened)
    refused: bool         # the bad request got an error response (success False, a message)
    message: str
    probe_ok: bool        # the good request after it was served correctly
    probe_latency: float  # s from sending the good request to its answer


def campaign(ros_node, kind, files, count=50, seed=0, timeout=60.0):
    """``count`` bad requests of ``kind``, each followed by the good probe."""
    rng = np.random.default_rng(seed)
    out = []
    if kind == "optimize":
        return _goal_campaign(ros_node, rng, count, timeout)
    srv, name = service_of(kind)
    p_srv, p_name, p_req, p_check = probe(kind, files)
    from std_srvs.srv import Trigger
    bad_client, probe_client = ros_node.node.create_client(srv, name), \
        ros_node.node.create_client(p_srv, p_name)
    stop = ros_node.node.create_client(Trigger, "/mocap_player/stop") if kind == "play" \
        else None
    try:
        for client in (bad_client, probe_client, stop):
            if client is not None:
                assert client.wait_for_service(timeout_sec=60), \
                    f"{client.service_name} not available"
        for _ in range(count):
            req = bad(kind, rng, files)
            r = ros_node.wait_for_future(bad_client.call_async(req), timeout)
            t0 = time.monotonic()
            pr = ros_node.wait_for_future(probe_client.call_async(p_req), timeout)
            latency = time.monotonic() - t0
            if stop is not None:                  # the probe started a playback: stop it
                ros_node.wait_for_future(stop.call_async(Trigger.Request()), timeout)
            out.append(Exchange(_short(req), not r.success and bool(r.message), r.message,
                                bool(p_check(pr)), latency))
    finally:
        for client in (bad_client, probe_client, stop):
            if client is not None:
                ros_node.node.destroy_client(client)
    return out


def _goal_campaign(ros_node, rng, count, timeout):
    from rclpy.action import ActionClient

    from arm_interfaces.action import OptimizeMotion
    client = ActionClient(ros_node.node, OptimizeMotion, "/optimizer_server/optimize")
    assert client.wait_for_server(timeout_sec=60), "optimizer action server not available"
    out = []
    try:
        for _ in range(count):
            goal = _bad_goal(rng)
            # the action client's calls from the spin thread (RosTestNode.in_spin_thread)
            handle = ros_node.wait_for_future(
                ros_node.in_spin_thread(lambda: client.send_goal_async(goal)), timeout)
            if handle.accepted:
                res = ros_node.wait_for_future(
                    ros_node.in_spin_thread(handle.get_result_async), timeout).result
                refused, message = not res.success and bool(res.message), res.message
            else:
                refused, message = True, "goal rejected"
            t0 = time.monotonic()
            good = ros_node.wait_for_future(
                ros_node.in_spin_thread(lambda: client.send_goal_async(_good_goal())), timeout)
            latency = time.monotonic() - t0           # the good goal accepted
            res = ros_node.wait_for_future(
                ros_node.in_spin_thread(good.get_result_async), timeout).result
            out.append(Exchange(_short(goal), refused, message,
                                bool(good.accepted and res.success), latency))
    finally:
        client.destroy()
    return out


def _short(msg):
    text = repr(msg)
    return text if len(text) < 300 else text[:297] + "..."


def campaign_files(base):
    """A synthetic trial bag, a predicted bag and scratch space under ``base``."""
    from arm_compare import synthetic as syn
    from arm_mocap.convert import convert
    from arm_mocap.synth import generate_session, write_session
    base = Path(base)
    write_session(generate_session(1, tasks=[1], trials_per_task=1), base / "session")
    _, paths = convert([base / "session"], base / "bags")
    files = Services(good_bag=next(p for p in paths if p.name.startswith("trial_")),
                     predicted_bag=syn.write_predicted_bag(base / "pred", final_time=0.328),
                     scratch=base / "scratch")
    files.scratch.mkdir()
    return files


# (package, executable, ros args given the run's folder, the line that says it is ready)
NODES = {
    "model": ("arm_model", "model_server",
              lambda base: ["-p", "preload:=[planar_manipulator]", "-p", "derive_timeout:=30.0"],
              "model server ready"),
    "player": ("arm_mocap", "mocap_player", lambda base: [], "mocap player ready"),
    "compare": ("arm_compare", "compare_node",
                lambda base: ["-p", f"output_dir:={base / 'compare'}"], "compare node ready"),
    "optimizer": ("arm_optimizer", "optimizer_server",
                  lambda base: ["-p", f"output_dir:={base / 'opt'}", "-p", "record:=false"],
                  "optimizer server ready"),
}


def start_nodes(start, base):
    """The four nodes the campaigns talk to, started with ``start(package, executable,
    ros_args=...)`` (a ProcessGroup's ``start_node`` or the pytest fixture) and ready:
    {name: process}."""
    started = {name: start(pkg, exe, ros_args=args(Path(base)))
               for name, (pkg, exe, args, _) in NODES.items()}
    for name, proc in started.items():
        proc.wait_for_output(NODES[name][3], timeout=300)
    return started
