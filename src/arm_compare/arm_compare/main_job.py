"""The suite's main job: predict a vertical reach (or 5 kg lift) by optimal control, replay the
observed trials of the same task, compare, and leave everything in one folder.

    arm-suite [-o OUT] [--task reach|lift|reach_3pt|arm26_reach|arm26_lift] [--relaxed]
              [--full] [--bags DIR] [--seed N] [--listing-task] [--listing-body]
              [--identify]

Steps (each node a separate process, as `ros2 run` would start it):
  1. unless --bags is given: a synthetic session (arm-mocap synth) converted to bags
     (arm-mocap convert) in OUT/session and OUT/bags;
  2. start model_server, optimizer_server, mocap_player and compare_node;
  3. the subject's task (arm_compare.subject): the observed trials' mean start posture and
     rates and mean end posture, written into a problem file extending the task's problem
     (OUT/problem/*.yaml; its x0 and target posture, and a `subject` record) that the goal
     carries; --listing-task, or a model not in the trials' angles (arm26): the problem
     file's own postures;
     ask the model server to describe the problem's model; send the optimizer the bio_reach
     (bio_lift; --task reach_3pt: bio_reach_3pt, the same reach by bio_arm_3pt's muscles
     that only pull; arm26_reach, arm26_lift: OpenSim's arm26, whose coordinates the
     comparison measures as the trials' q1, q2, arm_compare.planar; 40 min or more each)
     goal with the problem file's settings (51 nodes, the hybrid GA with IPOPT lives, the
     settings of bench/bio_tasks.py) and strict activations [0, 1] (--relaxed: the thesis's
     [-1, 2]; --full: the thesis's GA settings, population 120), printing its feedback;
     the result bag lands in OUT/optimizer, and the prediction goes out on the optimizer's
     topics (/optimizer/trajectory, controls, feedback, result), where compare_node takes it;
  4. replay every observed trial of the task with mocap_player (at 4x speed): compare_node
     takes them from /mocap/* and segments them into trials;
  5. ask compare_node to compare what it received on the topics (~/compare_topics): report,
     figures and the Foxglove bag in OUT/compare/comparison-*; then the same comparison
     from the bags (~/compare, OUT/compare/from_bags), and the largest difference of the
     two paths' numbers in the headline (bags_max_abs_difference);
  6. with --identify: start identify_server and send it the task's trials (inverse optimal
     control, arm_compare.identify: the weights of final time, joint reactions, effort and
     angle jerk whose prediction best matches the trials; the report in OUT/identify);
  7. print where everything is and the headline numbers; stop every process (also on Ctrl-C).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from arm_records import topics as names
from arm_records.values import arg, count

# --task -> the problem predicting it
TASKS = {"reach": "bio_reach", "lift": "bio_lift", "reach_3pt": "bio_reach_3pt",
         "arm26_reach": "arm26_reach", "arm26_lift": "arm26_lift"}
# population 0 and nodes 0: the problem file's own (what bench/bio_tasks.py measures)
PROBLEM_FILE = {"population": 0, "nodes": 0, "settings": {}}
FULL = {"population": 120, "nodes": 51,
        "settings": {"max_generations": 100, "i_max": 10, "final_iterations": 300}}


def installed(package, executable):
    from ament_index_python.packages import get_package_prefix

    return str(Path(get_package_prefix(package)) / "lib" / package / executable)


class Processes:
    """Node processes of the job; all stopped by ``stop_all`` (SIGINT, then harder)."""

    def __init__(self, log_dir):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs = []

    def start(self, package, executable, *ros_args):
        log = open(self.log_dir / f"{executable}.log", "w")
        cmd = [installed(package, executable)]
        if ros_args:
            cmd += ["--ros-args", *ros_args]
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True)
        self.procs.append((executable, p, log))
        return p

    def wait_ready(self, executable, text, timeout=120):
        path = self.log_dir / f"{executable}.log"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in path.read_text(errors="replace"):
                return
            for name, p, _ in self.procs:
                if name == executable and p.poll() is not None:
                    raise RuntimeError(f"{executable} exited (code {p.returncode}); log {path}")
            time.sleep(0.1)
        raise TimeoutError(f"{executable} not ready after {timeout} s; log {path}")

    def stop_all(self):
        for name, p, log in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for name, p, log in reversed(self.procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.terminate()
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
            log.close()
        self.procs.clear()


def _run(cmd, what):
    print(f"== {what}: {' '.join(cmd)}", flush=True)
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{what} failed ({out.returncode}): {out.stderr.strip()}")
    return out.stdout


class Client:
    """The job's own rclpy node: service calls and the action client."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("arm_suite_main_job", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, future, timeout):
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError("no answer in time")
            self.executor.spin_once(timeout_sec=0.1)
        return future.result()

    def call(self, srv_type, name, request, timeout=300):
        client = self.node.create_client(srv_type, name)
        try:
            deadline = time.monotonic() + 60
            while not client.wait_for_service(timeout_sec=0.5):
                if time.monotonic() > deadline:
                    raise TimeoutError(f"service {name} not available")
            return self.spin_until(client.call_async(request), timeout)
        finally:
            self.node.destroy_client(client)

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def optimize(client, problem, settings, out_dir, seed, strict_bounds=True, problem_yaml=""):
    """The optimizer's goal for the built-in ``problem``, or (``problem_yaml``) the problem
    file given as text; its feedback printed, its result returned."""
    from rclpy.action import ActionClient

    from arm_interfaces.action import OptimizeMotion

    goal = OptimizeMotion.Goal(problem="" if problem_yaml else problem,
                               problem_yaml=problem_yaml, seed=seed,
                               population=settings["population"],
                               nodes=settings["nodes"], load=-1.0, bag_path=str(out_dir),
                               strict_bounds=bool(strict_bounds))
    goal.setting_names = list(settings["settings"])
    goal.setting_values = [float(v) for v in settings["settings"].values()]
    ac = ActionClient(client.node, OptimizeMotion, names.OPTIMIZE_ACTION)
    if not ac.wait_for_server(timeout_sec=60):
        raise TimeoutError("optimizer action server not available")

    def on_feedback(msg):
        f = msg.feedback
        print(f"   generation {f.generation:3d}  best cost {f.best_cost:10.5g}  final time "
              f"{f.best_final_time:.3f} s  violation {f.terminal_violation:.2e}  "
              f"evaluations {f.evaluations}  {f.elapsed:.0f} s", flush=True)

    handle = client.spin_until(ac.send_goal_async(goal, feedback_callback=on_feedback), 60)
    if not handle.accepted:
        raise RuntimeError("optimizer rejected the goal")
    out = client.spin_until(handle.get_result_async(), 24 * 3600)
    res = out.result
    if out.status != 4:          # GoalStatus.STATUS_SUCCEEDED: the solve ran to its end
        raise RuntimeError(f"optimizer: {res.message}")
    if not res.success:          # it ran, but its motion misses its own constraints
        print(f"== WARNING: the prediction misses its constraints: {res.message}",
              flush=True)
    return res


def subject_problem(problem, observed, out_dir, listing_body=False):
    """The subject's task (arm_compare.subject) from the ``observed`` trial bags written
    into a problem file that extends ``problem``, saved in ``out_dir``, with the model scaled
    to the subject's body when the session states its mass (unless ``listing_body``):
    ``(yaml text, task, path)``, or ``(None, reason, None)`` when the problem's model is not
    in the trials' angles."""
    import yaml

    from .errors import CompareError
    from .subject import session_body, subject_task_from_bags

    try:
        task = subject_task_from_bags(observed)
        body = None if listing_body else session_body(observed)
        spec = task.problem(problem, body=body)
    except CompareError as exc:
        return None, str(exc), None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{spec['name']}.yaml"
    text = yaml.safe_dump(spec, sort_keys=False, width=100)
    path.write_text(text)
    return text, task, path


def _posture_deg(trajectory, index):
    import numpy as np

    return [float(np.degrees(v)) for v in trajectory.points[index].positions]


def identify(client, bags, problem, out_dir, scale_body, timeout=3 * 3600):
    """The identify_server's goal: the criterion of the task's trials (its feedback
    printed); its result."""
    from rclpy.action import ActionClient

    from arm_interfaces.action import IdentifyCriterion

    goal = IdentifyCriterion.Goal(problem=problem, observed_bags=[str(b) for b in bags],
                                  output_dir=str(out_dir), scale_body=bool(scale_body))
    ac = ActionClient(client.node, IdentifyCriterion, names.IDENTIFY_ACTION)
    if not ac.wait_for_server(timeout_sec=60):
        raise TimeoutError("identify action server not available")

    def on_feedback(msg):
        f = msg.feedback
        if f.phase == "held-out":
            return
        w = ", ".join(f"{v:.3f}" for v in f.weights)
        print(f"   iteration {f.iteration:3d} {f.phase:>12}  weights [{w}]  F {f.loss:.3g}  "
              f"RMS {', '.join(f'{v:.1f}' for v in f.rms_deg)} deg  T {f.duration:.3f} s  "
              f"{f.evaluations} solves  {f.elapsed:.0f} s", flush=True)

    handle = client.spin_until(ac.send_goal_async(goal, feedback_callback=on_feedback), 60)
    if not handle.accepted:
        raise RuntimeError("identify_server rejected the goal")
    out = client.spin_until(handle.get_result_async(), timeout)
    if out.status != 4:
        raise RuntimeError(f"identify_server: {out.result.message}")
    return out.result


def _joint_ranges_deg(trajectory):
    """[min, max] in degrees of every coordinate of the predicted JointTrajectory."""
    import numpy as np

    q = np.array([p.positions for p in trajectory.points], float)
    if q.size == 0:
        return {}
    return {name: [float(np.degrees(q[:, i].min())), float(np.degrees(q[:, i].max()))]
            for i, name in enumerate(trajectory.joint_names)}


def replay(client, bags, rate=4.0):
    from std_msgs.msg import String

    from arm_interfaces.srv import PlayBag

    done = []
    sub = client.node.create_subscription(String, names.PLAYER_DONE,
                                          lambda m: done.append(m.data), 10)
    try:
        for bag in bags:
            n = len(done)
            r = client.call(PlayBag, names.PLAYER_PLAY,
                            PlayBag.Request(bag_path=str(bag), rate=rate))
            if not r.success:
                raise RuntimeError(f"mocap_player: {r.message}")
            deadline = time.monotonic() + r.duration / rate + 30
            while len(done) == n and time.monotonic() < deadline:
                client.executor.spin_once(timeout_sec=0.1)
            print(f"   replayed {Path(bag).name}: {r.messages} messages, {r.duration:.2f} s",
                  flush=True)
    finally:
        client.node.destroy_subscription(sub)


def wait_received(client, bags, samples=None, timeout=300, quiet=1.0):
    """Until compare_node has taken in every replayed trial and, given ``samples``, the whole
    predicted trajectory: its ~/topics_status names each bag (the player's done message),
    counts ``samples`` trajectory samples, and stays the same for ``quiet`` s (the frames
    behind a done message, which may overtake them, have arrived). A node under load works
    through its queue after the player has finished. A TimeoutError says what is missing."""
    from std_srvs.srv import Trigger

    deadline = time.monotonic() + timeout
    want = f"predicted: {samples} trajectory samples" if samples is not None else ""
    last, since = None, time.monotonic()
    while time.monotonic() < deadline:
        status = client.call(Trigger, names.COMPARE_STATUS_SERVICE, Trigger.Request(),
                             timeout=30).message
        if status != last:
            last, since = status, time.monotonic()
        elif all(str(b) in status for b in bags) and want in status \
                and time.monotonic() - since >= quiet:
            return status
        time.sleep(0.2)
    missing = [Path(b).name for b in bags if str(b) not in (last or "")]
    raise TimeoutError(f"compare_node did not receive everything in {timeout} s"
                       + (f" (expected {want!r})" if want and want not in (last or "") else "")
                       + (f" (trials missing: {', '.join(missing)})" if missing else "")
                       + f": {last}")


def compare_live(client, timeout=600):
    """compare_node's comparison of what it received on the topics (the optimizer's
    prediction, the replayed trials): its MotionComparison on /compare_node/result."""
    from std_srvs.srv import Trigger

    from arm_interfaces.msg import MotionComparison

    got = []
    sub = client.node.create_subscription(MotionComparison, names.COMPARE_NODE_RESULT,
                                          got.append, 10)
    try:
        r = client.call(Trigger, names.COMPARE_TOPICS_SERVICE, Trigger.Request(),
                        timeout=timeout)
        if not r.success:
            raise RuntimeError(f"compare_node (topics): {r.message}")
        deadline = time.monotonic() + 30
        while not got and time.monotonic() < deadline:
            client.executor.spin_once(timeout_sec=0.1)
        if not got:
            raise RuntimeError("compare_node compared the topics but published no result")
        return got[-1]
    finally:
        client.node.destroy_subscription(sub)


def max_difference(a, b, where=""):
    """``(largest |a - b|, where)`` over the numbers both metrics trees have at the same
    place; ``where`` is that number's path in the tree (``joints.q1.rms_error``), so a
    difference names what differs."""
    if isinstance(a, dict) and isinstance(b, dict):
        return max((max_difference(a[k], b[k], f"{where}.{k}" if where else str(k))
                    for k in sorted(a.keys() & b.keys())), default=(0.0, where),
                   key=lambda d: d[0])
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):       # numbers or records missing on one path (text is not)
            if all(isinstance(x, str) for x in a + b):
                return 0.0, where
            return float("inf"), f"{where} (lengths {len(a)} and {len(b)})"
        return max((max_difference(x, y, f"{where}[{i}]") for i, (x, y) in
                    enumerate(zip(a, b))), default=(0.0, where), key=lambda d: d[0])
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        if a != a and b != b:         # NaN in both: the same
            return 0.0, where
        return abs(float(a) - float(b)), where
    return 0.0, where


def task_bags(bags_dir, task):
    """The bags of ``task``'s trials, as the session summary (session.yaml) lists them."""
    from arm_records.session import SessionSummary

    summary = Path(bags_dir) / "session.yaml"
    if summary.is_file():
        s = SessionSummary.from_yaml(summary.read_text(), source=summary)
        out = [Path(bags_dir) / t.bag for t in s.trials if t.task == task and t.bag]
        if out:
            return out
    raise RuntimeError(f"no trial bags of task {task} found in {bags_dir} (session.yaml)")


def _list_deg(values):
    import numpy as np

    return [float(v) for v in np.degrees(values)]


def _fmt_deg(values):
    return "(" + ", ".join(f"{v:.1f}" for v in _list_deg(values)) + ")"


def build_parser():
    """The command line's parser (its options' values checked by arm_records.values)."""
    ap = argparse.ArgumentParser(prog="arm-suite", description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--output", default="output/main_job")
    ap.add_argument("--task", choices=sorted(TASKS), default="reach")
    ap.add_argument("--full", action="store_true", help="the thesis's GA settings (hours)")
    ap.add_argument("--relaxed", action="store_true",
                    help="the thesis's relaxed activations [-1, 2] instead of [0, 1]")
    ap.add_argument("--bags", help="a folder of converted trial bags (with session.yaml)")
    ap.add_argument("--listing-task", action="store_true",
                    help="predict the problem file's own task (the listing's start and "
                    "target postures) instead of the subject's (the trials' mean start and "
                    "end postures, arm_compare.subject)")
    ap.add_argument("--listing-body", action="store_true",
                    help="keep the model's own body instead of scaling it to the subject")
    ap.add_argument("--identify", action="store_true",
                    help="also identify the criterion from the trials (identify_server: "
                    "inverse optimal control over final time, joint reactions, effort and "
                    "angle jerk; thesis 6.4.4), reported beside the prediction")
    ap.add_argument("--seed", type=arg(count, limit="seed"), default=1)
    ap.add_argument("--population", type=arg(count, 1, limit="population"),
                    help="override the GA population")
    ap.add_argument("--nodes", type=arg(count, 1, limit="nodes"),
                    help="override the number of control nodes")
    ap.add_argument("--generations", type=arg(count, 1, 100_000),
                    help="override max_generations")
    return ap


def main(argv=None):
    ap = build_parser()
    args = ap.parse_args(argv)
    out = Path(args.output).resolve()
    out.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 101))
    from arm_optimizer.definitions import problem_control_bounds, problem_model, problem_task
    problem = TASKS[args.task]
    relaxed_bounds, strict_bounds = problem_control_bounds(problem)
    # a problem whose muscles only pull states no relaxed bounds beyond the strict [0, 1]
    if args.relaxed and relaxed_bounds == strict_bounds:
        ap.error(f"--relaxed: {problem}'s muscles only pull, its activations stay in "
                 f"[{strict_bounds[0]:g}, {strict_bounds[1]:g}]")
    task = problem_task(problem)            # the thesis task the problem file states
    model_name = problem_model(problem)
    t0 = time.monotonic()
    procs = Processes(out / "logs")
    client = None
    interrupted = False

    def on_sigint(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)
    signal.signal(signal.SIGTERM, on_sigint)
    try:
        if args.bags:
            bags_dir = Path(args.bags).resolve()
        else:
            bags_dir = out / "bags"
            if not (bags_dir / "session.yaml").is_file():
                _run([installed("arm_mocap", "arm-mocap"), "synth", "--seed", str(args.seed),
                      "-o", str(out / "session")], "synthetic session")
                # the synthetic subject's height and mass (its truth) recorded at
                # conversion, as a lab would give its subject's
                truth = json.loads((out / "session" / "truth.json").read_text())["subject"]
                _run([installed("arm_mocap", "arm-mocap"), "convert", str(out / "session"),
                      "-o", str(bags_dir), "--subject-mass", str(truth["mass_kg"]),
                      "--subject-height", str(truth["height_m"])], "convert to bags")
        observed = task_bags(bags_dir, task)
        print(f"== {len(observed)} observed trials of task {task} in {bags_dir}", flush=True)
        print("== starting nodes", flush=True)
        procs.start("arm_model", "model_server")
        # the lives of a generation on every core (the server's default is serial)
        procs.start("arm_optimizer", "optimizer_server", "-p",
                    f"output_dir:={out / 'optimizer'}", "-p", "executor:=processes")
        procs.start("arm_mocap", "mocap_player")
        procs.start("arm_compare", "compare_node", "-p", f"output_dir:={out / 'compare'}")
        if args.identify:
            procs.start("arm_compare", "identify_server", "-p",
                        f"output_dir:={out / 'identify'}", "-p", "executor:=processes:2")
        procs.wait_ready("model_server", "model server ready")
        procs.wait_ready("optimizer_server", "optimizer server ready")
        client = Client()
        from arm_interfaces.srv import CompareMotion, DescribeModel

        d = client.call(DescribeModel, names.model_service("describe_model"),
                        DescribeModel.Request(name=model_name))
        if not d.success:
            raise RuntimeError(f"model_server: {d.message}")
        print(f"== model {model_name}: coordinates {list(d.coordinates)}, actuators "
              f"{list(d.actuators)}", flush=True)
        settings = json.loads(json.dumps(FULL if args.full else PROBLEM_FILE))
        if args.population:
            settings["population"] = args.population
        if args.nodes:
            settings["nodes"] = args.nodes
        if args.generations:
            settings["settings"]["max_generations"] = args.generations
        shown = {k: v or "problem file's" for k, v in settings.items() if k != "settings"}
        lo, hi = relaxed_bounds if args.relaxed else strict_bounds
        bounds = f"{'relaxed' if args.relaxed else 'strict'} [{lo:g}, {hi:g}]"
        problem_yaml, subject, subject_file = (None, "--listing-task", None) \
            if args.listing_task else subject_problem(problem, observed, out / "problem",
                                                      args.listing_body)
        body = None
        if problem_yaml:
            import yaml

            body = yaml.safe_load(problem_yaml)["subject"].get("body")
            print(f"== the subject's task from {len(subject.trials)} trials: start "
                  f"{_fmt_deg(subject.start)}, end {_fmt_deg(subject.end)} deg, duration "
                  f"{subject.duration:.3f} s; problem file {subject_file}", flush=True)
            print("== the subject's body: " + (
                f"{body['mass']:.1f} kg, upper arm {body['lengths']['upper_arm']:.3f} m, "
                f"forearm {body['lengths']['forearm']:.3f} m ({body['table']})" if body
                else "the listing's (no body mass in the session)"), flush=True)
        else:
            print(f"== the problem file's own task ({subject})", flush=True)
        print(f"== optimizing {problem} (population {shown['population']}, nodes "
              f"{shown['nodes']}, activations {bounds})", flush=True)
        res = optimize(client, problem, settings, out / "optimizer", args.seed,
                       strict_bounds=not args.relaxed, problem_yaml=problem_yaml or "")
        print(f"== prediction: final time {res.final_time:.3f} s, cost {res.cost:.4g}, "
              f"violation {res.terminal_violation:.2e}, {res.generations} generations; bag "
              f"{res.bag_path}", flush=True)
        print("== replaying the observed trials (mocap_player, 4x)", flush=True)
        replay(client, observed)
        print("== comparing what arrived on the topics (compare_node)", flush=True)
        received = wait_received(client, observed, samples=len(res.trajectory.points))
        cmp = compare_live(client)
        print("== the same comparison from the bags (compare_node)", flush=True)
        c = client.call(CompareMotion, names.COMPARE_SERVICE, CompareMotion.Request(
            predicted_bag=res.bag_path, observed_bags=[str(b) for b in observed],
            output_dir=str(out / "compare" / "from_bags")), timeout=600)
        if not c.success:
            raise RuntimeError(f"compare_node: {c.message}")
        difference, where = max_difference(json.loads(cmp.metrics_json),
                                           json.loads(c.comparison.metrics_json))
        print(f"   largest difference of the two paths' numbers: {difference:.3g}"
              + (f" ({where})" if difference else ""), flush=True)
        ident = None
        if args.identify:
            procs.wait_ready("identify_server", "identify server ready")
            print("== identifying the criterion from the trials (identify_server)",
                  flush=True)
            ident = identify(client, observed, problem, out / "identify" / "task",
                             scale_body=bool(body))
            print(f"   {ident.message}", flush=True)
        headline = {
            "task": task, "problem": problem, "trials": len(observed),
            "predicted_final_time_s": res.final_time,
            "prediction_meets_constraints": bool(res.success),
            "activation_bounds": [float(b) for b in (relaxed_bounds if args.relaxed
                                                     else strict_bounds)],
            "predicted_joint_range_deg": _joint_ranges_deg(res.trajectory),
            "predicted_start_deg": _posture_deg(res.trajectory, 0),
            "predicted_end_deg": _posture_deg(res.trajectory, -1),
            "subject_task": ({"trials": [t.name for t in subject.trials],
                              "start_deg": _list_deg(subject.start),
                              "end_deg": _list_deg(subject.end),
                              "duration_s": subject.duration,
                              "problem_file": str(subject_file), "body": body}
                             if problem_yaml else {"not_used": subject}),
            "prediction_message": res.message,
            "observed_time_mean_s": cmp.observed_time_mean,
            "time_ratio": cmp.time_ratio,
            "rms_error_deg": {j: float(v) * 57.29577951308232
                              for j, v in zip(cmp.joint_names, cmp.rms_error)}
            if hasattr(cmp, "joint_names") else {},
            "comparison_inputs": "topics",
            "bags_max_abs_difference": difference,
            "bags_max_abs_difference_at": where if difference else "",
            "received_on_topics": received,     # compare_node's ~/topics_status
            "report": cmp.report_path, "report_from_bags": c.report_path,
            "optimizer_bag": res.bag_path,
            "comparison_bag": cmp.bag_path, "wall_time_s": time.monotonic() - t0,
        }
        if ident is not None:
            headline["identification"] = {
                "criteria": list(ident.criteria), "weights": list(ident.weights),
                "rms_deg": dict(zip(ident.joint_names, ident.rms_deg)),
                "duration_s": ident.duration, "observed_duration_s": ident.observed_duration,
                "confirmed": bool(ident.confirmed), "report": ident.report_path,
                "bag": ident.bag_path, "wall_time_s": ident.wall_time}
        (out / "headline.json").write_text(json.dumps(headline, indent=1))
        print("\n== done in %.0f s" % headline["wall_time_s"])
        print(f"   output folder: {out}")
        print(f"   report:        {cmp.report_path}")
        print(f"   prediction:    final time {res.final_time:.3f} s vs observed "
              f"{cmp.observed_time_mean:.3f} s (ratio {cmp.time_ratio:.2f})")
        for j, v in headline["rms_error_deg"].items():
            print(f"   RMS error {j}: {v:.1f} deg")
        if ident is not None:
            print("   identified:    " + ", ".join(f"{c} {w:.3f}" for c, w in
                                                  zip(ident.criteria, ident.weights))
                  + "; RMS " + ", ".join(f"{j} {v:.1f} deg" for j, v in
                                         zip(ident.joint_names, ident.rms_deg))
                  + f"; report {ident.report_path}")
        return 0
    except KeyboardInterrupt:
        interrupted = True
        print("\n== interrupted: stopping the nodes", file=sys.stderr)
        return 130
    except (RuntimeError, TimeoutError) as exc:
        print(f"arm-suite: error: {exc}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if client is not None:
            client.close()
        procs.stop_all()
        if interrupted:
            print("== all nodes stopped", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
