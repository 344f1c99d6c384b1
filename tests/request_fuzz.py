"""Mutation fuzzing of the nodes' requests: every service and the optimizer's action.

Shared by ``tests/test_bad_requests.py`` (a few seeded mutated requests of every kind in the
normal run) and ``bench/fuzz.py --target requests`` (as long as one likes).

A mutated request is a good request of its kind (``bad_requests.probe``'s, or a built-in
good one) with one to three fields replaced, each by a value hostile to its ROS type
(:func:`hostile_value`): NaN, infinities, the extremes and zero of integer types, sequences
of the wrong length or with hostile elements, strings mutated as text (``fuzz_targets.mutate``
with its hostile tokens) or replaced by hostile names and paths. The fields replaced are kept
as ``overrides`` (field -> value), so a defect shrinks to the fewest fields that still show
it (:func:`shrink`).

:class:`RequestFuzzer` sends one mutated request at a time to the live node and, while it is
in flight, the good probe of the same node (a node never blocks on one request, issue 12),
then classifies the exchange:

- ``accepted`` / ``rejected``: answered, with success true, or false and a message that
  is not an internal error;
- ``defect``: an internal error or a traceback in the message (``INTERNAL``), or a
  rejection without a message;
- ``hang``: no answer within the hang limit (``SLOW_KINDS``: longer for the requests whose
  work is long by design);
- ``blocked``: the probe was not served correctly (or not within the hang limit);
- ``crash``: the node's process ended.

Accepted playbacks are stopped and accepted goals still running after ``goal_grace`` s
are cancelled, so one long valid request does not hold up the next.
"""
from __future__ import annotations

import random
import time
from dataclasses import dataclass, field
from functools import lru_cache

import bad_requests as br
import fuzz_targets as ft

INT_LIMITS = {"uint32": (0, 2**32 - 1), "int64": (-2**63, 2**63 - 1), "uint8": (0, 255),
              "int32": (-2**31, 2**31 - 1)}
HOSTILE_PATHS = ("", "/", "/proc/self/mem", "/dev/zero", "/nonexistent/x", "..", "~",
                 "/tmp/../etc", "\x01", "a" * 4096, "bag.mcap", "/dev/null/x")
# fields the node writes to: hostile values that cannot be written, or a mutated name inside
# the campaign's scratch folder (the fuzzer must not litter the machine)
OUTPUT_FIELDS = ("output_dir", "bag_path@optimize")
UNWRITABLE = ("", "/proc/forbidden", "/dev/null/x", "/sys/x", "\x01/" + "a" * 300 + "/" * 5)
# the time a request of these kinds may take by design: a derivation is refused after the
# model server's derive_timeout (30 s in the campaigns), a comparison draws its figures
# what a node says when an exception escaped its own checks (the optimizer's solve included)
INTERNAL = ("internal error", "Traceback", "optimisation failed:")
SLOW_KINDS = {"load_graph": 60.0, "compare": 60.0}


def _floats(rng):
    return rng.choice(br.HOSTILE_FLOATS + (1e-300, 2.0, 0.5, 1e5, -1e5))


def hostile_value(rng, ros_type, value, text_seeds=()):
    """A value of ``ros_type`` (a ROS IDL type name as ``get_fields_and_field_types`` gives
    it) that a node must handle: it may be valid; ``value`` is the field's good value."""
    if ros_type == "double":
        return float(_floats(rng))
    if ros_type in INT_LIMITS:
        lo, hi = INT_LIMITS[ros_type]
        return int(rng.choice([lo, hi, 0, 1, 2, 3, min(hi, 2**31), min(hi, 10**6),
                               max(lo, -1), rng.randint(lo, min(hi, 10**4))]))
    if ros_type == "boolean":
        return not value
    if ros_type == "string":
        return _hostile_string(rng, value, text_seeds)
    if ros_type.startswith("sequence<"):
        inner = ros_type[len("sequence<"):-1]
        items = list(value)
        k = rng.randrange(5)
        if k == 0:                                   # wrong length
            n = rng.choice([0, 1, max(len(items) - 1, 0), len(items) + 1, 1000, 100000])
            good = items or [_default(inner)]
            return [good[i % len(good)] for i in range(n)]
        if k == 1 and items:                         # one hostile element
            items[rng.randrange(len(items))] = hostile_value(rng, inner, items[0], text_seeds)
            return items
        if k == 2:                                   # all elements hostile
            return [hostile_value(rng, inner, v, text_seeds) for v in (items or [_default(inner)])]
        if k == 3 and items:                         # duplicated elements
            return items + items[:rng.randint(1, len(items))]
        return []
    raise ValueError(f"no hostile values for ROS type {ros_type!r}")


def _default(ros_type):
    return {"double": 1.0, "string": "x", "boolean": False}.get(ros_type, 1)


def _hostile_string(rng, value, text_seeds):
    k = rng.randrange(4)
    if k == 0:
        return str(rng.choice(br.HOSTILE_NAMES))
    if k == 1:
        return str(rng.choice(HOSTILE_PATHS))
    seeds = [s.encode() for s in text_seeds] or [str(value).encode() or b"x"]
    base = str(value).encode() if value else rng.choice(seeds)
    data = ft.mutate(rng, base, seeds, text=True)
    # a ROS string is UTF-8 and ends at its first NUL: what a client can send
    return data.decode("utf-8", "replace").replace("\x00", "")


@dataclass
class Mutant:
    kind: str
    overrides: dict = field(default_factory=dict)

    def request(self, base):
        msg = base()
        for name, value in self.overrides.items():
            setattr(msg, name, value)
        return msg

    def describe(self):
        parts = []
        for name, value in self.overrides.items():
            text = repr(value)
            parts.append(f"{name}={text if len(text) <= 200 else text[:197] + '...'}")
        return f"{self.kind}: " + ", ".join(parts)


@lru_cache(maxsize=1)
def _graph_text():
    return (br.MODELS / "planar_manipulator.graph").read_text()


def good_request(kind, files):
    """A constructor of the good request of ``kind`` that mutants start from."""
    from arm_interfaces.srv import CompareMotion, DescribeModel, LoadGraph, PlayBag
    graph = _graph_text()
    return {
        "evaluate_dynamics": br._dyn_request,
        "simulate": br._sim_request,
        "describe_model": lambda: DescribeModel.Request(name=br.MODEL),
        "load_graph": lambda: LoadGraph.Request(name="fuzzed", graph_text=graph,
                                                format="dynaflex"),
        "play": lambda: PlayBag.Request(bag_path=str(files.good_bag), rate=20.0),
        "compare": lambda: CompareMotion.Request(
            predicted_bag=str(files.predicted_bag), observed_bags=[str(files.good_bag)],
            output_dir=str(files.scratch / "cmp_fuzz")),
        "optimize": br._good_goal,
    }[kind]


def text_seeds(kind):
    """Real texts of the format a string field of ``kind`` carries (mutated as text)."""
    if kind == "load_graph":
        return [p.read_text() for p in sorted(br.MODELS.glob("*.graph"))][:2]
    if kind == "optimize":
        return [p.read_text() for p in sorted(ft.PROBLEMS.glob("*.yaml"))][:2] + \
            ["schaffer_f6", "planar_min_time"]
    return []


def mutant(rng, kind, files):
    """One mutated request of ``kind`` (a :class:`Mutant`)."""
    msg = good_request(kind, files)()
    fields = msg.get_fields_and_field_types()
    names = list(fields)
    chosen = rng.sample(names, k=min(len(names), rng.choice([1, 1, 2, 3])))
    seeds = text_seeds(kind)
    m = Mutant(kind)
    for name in chosen:
        if name in OUTPUT_FIELDS or f"{name}@{kind}" in OUTPUT_FIELDS:
            m.overrides[name] = _output_path(rng, files)
            continue
        m.overrides[name] = hostile_value(rng, fields[name], getattr(msg, name),
                                          seeds if name in ("graph_text", "problem_yaml",
                                                            "problem") else ())
    return m


def _output_path(rng, files):
    if rng.random() < 0.5:
        return str(rng.choice(UNWRITABLE))
    name = _hostile_string(rng, "cmp_fuzz", ()).replace("/", "_").replace("..", "_")
    return str(files.scratch / (name.lstrip("~") or "_"))


@dataclass
class Outcome:
    kind: str           # accepted, rejected, defect, hang, blocked, crash
    detail: str
    latency: float      # the probe's answer time (s)


class RequestFuzzer:
    """Sends mutants to the live nodes (see the module docstring). Each Outcome carries the
    probe's answer time; how fast is fast enough is the caller's judgement."""

    def __init__(self, ros_node, files, processes, hang=10.0, goal_grace=5.0):
        from rclpy.action import ActionClient
        from std_srvs.srv import Trigger

        from arm_interfaces.action import OptimizeMotion
        self.ros, self.files, self.processes = ros_node, files, processes
        self.hang, self.goal_grace = hang, goal_grace
        node = ros_node.node
        self.clients = {}
        for kind in br.KINDS[:-1]:
            srv, name = br.service_of(kind)
            self.clients[kind] = node.create_client(srv, name)
        self.probes = {}
        for kind in br.KINDS[:-1]:
            p_srv, p_name, p_req, p_check = br.probe(kind, files)
            self.probes[kind] = (node.create_client(p_srv, p_name), p_req, p_check)
        self.stop = node.create_client(Trigger, "/mocap_player/stop")
        self.action = ActionClient(node, OptimizeMotion, "/optimizer_server/optimize")
        for c in [*self.clients.values(), *(p[0] for p in self.probes.values()), self.stop]:
            if not c.wait_for_service(timeout_sec=60):
                raise RuntimeError(f"{c.srv_name} not available")
        if not self.action.wait_for_server(timeout_sec=60):
            raise RuntimeError("optimizer action server not available")

    def close(self):
        for c in [*self.clients.values(), *(p[0] for p in self.probes.values()), self.stop]:
            self.ros.node.destroy_client(c)
        self.action.destroy()

    def _wait(self, future, timeout):
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.002)
        return future.done()

    def _dead(self):
        return [name for name, proc in self.processes.items() if not proc.is_running()]

    def run(self, m):
        """The :class:`Outcome` of sending mutant ``m``."""
        if m.kind == "optimize":
            return self._run_goal(m)
        req = m.request(good_request(m.kind, self.files))
        future = self.clients[m.kind].call_async(req)
        latency, probe_ok = self._probe(m.kind)
        limit = max(self.hang, SLOW_KINDS.get(m.kind, 0.0))
        if not self._wait(future, limit):
            future.cancel()
            return Outcome("hang", f"no answer within {limit:g} s", latency)
        response = future.result()
        if m.kind == "play":
            self._wait(self.stop.call_async(_trigger()), self.hang)
        return self._classify(response.success, response.message, latency, probe_ok)

    def _probe(self, kind):
        """(answer time, served correctly) of the good request to the node of ``kind``."""
        client, req, check = self.probes[kind]
        t0 = time.monotonic()
        future = client.call_async(req)
        done = self._wait(future, self.hang)
        latency = time.monotonic() - t0
        ok = done and bool(check(future.result()))
        if kind == "play" and done:
            self._wait(self.stop.call_async(_trigger()), self.hang)
        return latency, ok

    def _classify(self, success, message, latency, probe_ok):
        dead = self._dead()
        if dead:
            return Outcome("crash", f"{', '.join(dead)} stopped running", latency)
        if any(mark in message for mark in INTERNAL):
            return Outcome("defect", f"internal error: {message[:300]}", latency)
        if not probe_ok:
            return Outcome("blocked", f"good request not served (waited {latency:.2f} s)",
                           latency)
        if success:
            return Outcome("accepted", message[:200], latency)
        if not message:
            return Outcome("defect", "refused without a message", latency)
        return Outcome("rejected", message[:200], latency)

    def _run_goal(self, m):
        # the action client's calls from the spin thread (RosTestNode.in_spin_thread)
        spin = self.ros.in_spin_thread
        goal = m.request(good_request("optimize", self.files))
        sent = spin(lambda: self.action.send_goal_async(goal))
        if not self._wait(sent, self.hang):
            return Outcome("hang", f"goal not answered within {self.hang:g} s", 0.0)
        handle = sent.result()
        if not handle.accepted:
            return self._classify(False, "goal rejected", 0.0, True)
        result = spin(handle.get_result_async)
        if not self._wait(result, self.goal_grace):      # a long valid goal: cancel it
            self._wait(spin(handle.cancel_goal_async), self.hang)
            if not self._wait(result, 6 * self.hang):
                return Outcome("hang", f"a cancelled goal still running after "
                               f"{6 * self.hang:g} s", 0.0)
        res = result.result().result
        # the probe: a good goal, accepted and answered
        t0 = time.monotonic()
        good = spin(lambda: self.action.send_goal_async(br._good_goal()))
        if not self._wait(good, self.hang):
            return Outcome("blocked", "the good goal was not answered", self.hang)
        latency = time.monotonic() - t0
        good_result = spin(good.result().get_result_async)
        ok = good.result().accepted and self._wait(good_result, 60.0) and \
            bool(good_result.result().result.success)
        return self._classify(res.success, res.message, latency, ok)


def _trigger():
    from std_srvs.srv import Trigger
    return Trigger.Request()


def shrink(fuzzer, m, signature, budget=30):
    """The mutant with the fewest overrides (and, for long strings, shortest) that gives
    the same ``signature`` (kind, first line)."""
    def same(candidate):
        out = fuzzer.run(candidate)
        return (out.kind, out.detail.splitlines()[0][:80] if out.detail else "") == signature
    tries = 0
    for name in list(m.overrides):
        if len(m.overrides) <= 1 or tries >= budget:
            break
        candidate = Mutant(m.kind, {k: v for k, v in m.overrides.items() if k != name})
        tries += 1
        if same(candidate):
            m = candidate
    for name, value in list(m.overrides.items()):
        while isinstance(value, str) and len(value) > 16 and tries < budget:
            half = Mutant(m.kind, {**m.overrides, name: value[:len(value) // 2]})
            tries += 1
            if not same(half):
                break
            m, value = half, half.overrides[name]
    return m


def seeded(seed):
    """The generator every caller uses (``random.Random``: ``fuzz_targets.mutate``'s)."""
    return random.Random(seed)
