"""Optimizer action server: predicts a motion by optimal control (hybrid GA-SQP).

    ros2 run arm_optimizer optimizer_server [--ros-args -p output_dir:=results]

Action ``~/optimize`` (arm_interfaces/action/OptimizeMotion): the goal names a built-in
problem or carries YAML text, with overrides. Feedback every generation; a cancel stops the
run within one generation and returns the best so far. The result carries the optimal
trajectory, the controls, final time, cost, violation and run statistics, and is recorded to an
MCAP bag. Goals it cannot run are aborted with the reason; the server keeps serving.

Topics (the layouts and stamps of the bag, arm_optimizer.recording.result_records):
``/optimizer/feedback`` one row per generation during the run; when a goal finishes,
``/optimizer/result`` (the summary, latched) and every sample on ``/optimizer/trajectory``
and ``/optimizer/controls``, so a viewer or another node sees the prediction live.

One goal at a time: a goal sent while another runs is aborted at once ("busy: ..."), so
that waiting goals never hold the executor's threads (concurrency: a MultiThreadedExecutor
of 4 threads, one reentrant group for the action's callbacks; the run itself under one lock).
"""
from __future__ import annotations

import sys
import threading
import time
import traceback
from pathlib import Path

import numpy as np
import rclpy
import rclpy.executors
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from arm_interfaces.action import OptimizeMotion
from arm_model.errors import GraphError, ModelError
from arm_model.node.messages import joint_trajectory, multiarray, named
from arm_records import topics as names

from ..cli import feedback_info
from ..definitions import load_definition
from ..problem import OptimalControlProblem, ProblemError
from ..recording import FEEDBACK_LABELS, feedback_row, is_generation_row


class OptimizerServer(Node):
    def __init__(self):
        super().__init__(names.OPTIMIZER_NODE)
        self.declare_parameter("output_dir", "optimizer_results")
        self.declare_parameter("executor", "serial")
        self.declare_parameter("record", True)
        self._lock = threading.Lock()      # held by the goal that is running
        self._running = ""
        self._server = ActionServer(
            self, OptimizeMotion, names.relative(names.OPTIMIZE_ACTION, names.OPTIMIZER_NODE),
            execute_callback=self._execute,
            goal_callback=self._on_goal, cancel_callback=self._on_cancel,
            callback_group=ReentrantCallbackGroup())
        # the prediction on topics (the layouts of its bag, recording.result_records): the
        # result and the trajectory when a goal finishes, feedback every generation
        stream = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._prediction_pubs = {
            names.OPTIMIZER_TRAJECTORY: self.create_publisher(
                JointState, names.OPTIMIZER_TRAJECTORY, stream),
            names.OPTIMIZER_CONTROLS: self.create_publisher(
                Float64MultiArray, names.OPTIMIZER_CONTROLS, stream),
            names.OPTIMIZER_FEEDBACK: self.create_publisher(
                Float64MultiArray, names.OPTIMIZER_FEEDBACK, stream),
            names.OPTIMIZER_RESULT: self.create_publisher(
                String, names.OPTIMIZER_RESULT, latched),
        }
        self.get_logger().info("optimizer server ready (action ~/optimize)")

    def _on_goal(self, goal):
        self.get_logger().info(f"goal received: problem={goal.problem or '(yaml)'} "
                               f"seed={goal.seed}")
        return GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle):
        self.get_logger().info("cancel requested")
        return CancelResponse.ACCEPT

    def _definition(self, goal):
        if len(goal.setting_names) != len(goal.setting_values):
            raise ProblemError("setting_names and setting_values differ in length")
        if len(goal.weight_names) != len(goal.weight_values):
            raise ProblemError("weight_names and weight_values differ in length")
        return load_definition(
            goal.problem, goal.problem_yaml, seed=int(goal.seed),
            population=int(goal.population), nodes=int(goal.nodes),
            settings=dict(zip(goal.setting_names, goal.setting_values)),
            weights=dict(zip(goal.weight_names, goal.weight_values)),
            # < 0: the problem's own load; NaN and infinities go on to be refused
            load=None if float(goal.load) < 0 else float(goal.load),
            strict_bounds=bool(goal.strict_bounds))

    def _execute(self, goal_handle):
        goal = goal_handle.request
        result = OptimizeMotion.Result()
        # one goal at a time, and a goal that arrives meanwhile is aborted at once with the
        # reason: waiting for the lock would hold one of the executor's threads per waiting
        # goal, and with all four held the server would answer nothing, not even a cancel
        if not self._lock.acquire(blocking=False):
            return self._abort(goal_handle, result,
                               f"busy: the optimizer is running goal {self._running}; send "
                               "the goal again when it has finished, or cancel that one")
        self._running = f"{goal.problem or '(yaml)'} seed {goal.seed}"
        try:
            return self._run(goal_handle, goal, result)
        finally:
            self._lock.release()

    def _run(self, goal_handle, goal, result):
        try:
            definition = self._definition(goal)
        except (ProblemError, ModelError, GraphError) as exc:
            return self._abort(goal_handle, result, str(exc))
        except Exception as exc:  # noqa: BLE001 - the server keeps serving
            self.get_logger().error(traceback.format_exc())
            return self._abort(goal_handle, result, f"internal error: {exc}")
        problem = definition.problem
        started = time.monotonic()

        def on_generation(info):
            if goal_handle.is_cancel_requested:
                return False
            info = feedback_info(problem, info)
            fb = OptimizeMotion.Feedback()
            fb.generation = int(info.get("generation", 0))
            fb.best_cost = float(info.get("best_cost", np.nan))
            fb.best_final_time = float(info.get("best_final_time", np.nan))
            fb.terminal_violation = float(info.get("terminal_violation", np.nan))
            fb.dominance = float(info.get("dominance", np.nan))
            fb.mutation_rate = float(info.get("mutation_rate", np.nan))
            fb.evaluations = int(info.get("evaluations", 0))
            fb.elapsed = time.monotonic() - started
            goal_handle.publish_feedback(fb)
            if is_generation_row(info):     # the topic carries what the bag records
                self._prediction_pubs[names.OPTIMIZER_FEEDBACK].publish(multiarray(
                    feedback_row({**info, "elapsed": fb.elapsed})[None, :], FEEDBACK_LABELS))
            return None

        from ..executors import make_executor
        from ..solver import solve

        try:
            executor = make_executor(self.get_parameter("executor").value)
            try:
                res = solve(definition, executor=executor, callback=on_generation)
            finally:
                executor.close()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(traceback.format_exc())
            return self._abort(goal_handle, result, f"optimisation failed: {exc}")
        self._fill(result, res, problem)
        t_start_ns = None     # the suite's time base (the motion from 1 s), bag and topics
        if self.get_parameter("record").value and res.evaluation is not None:
            try:
                result.bag_path = str(self._record(goal, definition, res, problem, t_start_ns))
            except Exception as exc:  # noqa: BLE001 - the result is still returned
                self.get_logger().error(f"recording failed: {exc}")
                result.message += f"; recording failed: {exc}"
        if isinstance(problem, OptimalControlProblem) and res.evaluation is not None:
            self._publish(res, problem, t_start_ns)
        if res.cancelled or goal_handle.is_cancel_requested:
            result.message = "cancelled; best so far. " + result.message
            goal_handle.canceled()
        else:
            goal_handle.succeed()
        self.get_logger().info(f"goal done: {result.message}")
        return result

    def _abort(self, goal_handle, result, message):
        self.get_logger().warning(f"goal aborted: {message}")
        result.success = False
        result.message = message
        goal_handle.abort()
        return result

    def _fill(self, result, res, problem):
        # a result that misses its own constraints (on the grid or re-simulated) is a
        # failure, reported with the numbers (solution.Solution.reason)
        result.success = bool(res.success)
        result.final_time = float(res.final_time)
        result.cost = float(res.cost)
        result.terminal_violation = float(res.terminal_violation)
        result.generations = int(res.generations)
        result.objective_evaluations = int(res.objective_evaluations)
        result.gradient_evaluations = int(res.gradient_evaluations)
        result.sqp_steps = int(res.sqp_steps)
        result.wall_time = float(res.wall_time)
        resim = res.resimulated_violations.get("terminal", float("nan"))
        result.message = (f"{res.name} ({res.method}): final time {res.final_time:.4f} s, "
                          f"cost {res.cost:.6g}, violation {res.terminal_violation:.2e} "
                          f"(re-simulated {resim:.2e}), {res.generations} generations: "
                          f"{res.reason}")
        if isinstance(problem, OptimalControlProblem) and res.evaluation is not None:
            ev, model = res.evaluation, problem.model
            result.trajectory = joint_trajectory(
                model.coordinates, ev.tau * ev.final_time, ev.x,
                stamp=self.get_clock().now().to_msg())
            result.controls = multiarray(ev.u, ["sample",
                                                named("control", model.controls)])

    def _publish(self, res, problem, t_start_ns):
        """The prediction on its topics: the summary, then every sample (trajectory and
        controls, stamped as in the bag); the feedback went out during the run."""
        from ..recording import result_records

        for topic, ns, payload in result_records(res, problem.model.coordinates,
                                                 problem.model.controls, t_start_ns):
            if topic == names.OPTIMIZER_FEEDBACK:
                continue
            if topic == names.OPTIMIZER_RESULT:
                msg = String(data=payload["data"])
            elif topic == names.OPTIMIZER_TRAJECTORY:
                msg = JointState(name=payload["name"],
                                 position=payload["position"].tolist(),
                                 velocity=payload["velocity"].tolist())
                msg.header.stamp = Time(nanoseconds=ns).to_msg()
                msg.header.frame_id = payload["frame_id"]
            else:
                msg = multiarray(payload["data"], payload["labels"])
            self._prediction_pubs[topic].publish(msg)

    def _record(self, goal, definition, res, problem, t_start_ns):
        from ..recording import write_result_bag

        out = Path(goal.bag_path or self.get_parameter("output_dir").value)
        out.mkdir(parents=True, exist_ok=True)
        stamp = time.strftime("%Y%m%d_%H%M%S")
        path = out / f"{definition.name}_seed{definition.seed}_{stamp}"
        k = 1
        while path.exists():
            path = out / f"{definition.name}_seed{definition.seed}_{stamp}_{k}"
            k += 1
        return write_result_bag(path, res, problem.model.coordinates, problem.model.controls,
                                t_start_ns=t_start_ns)


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = OptimizerServer()
        executor = rclpy.executors.MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
