"""Identification action server: the criterion identified from observed trials (inverse
optimal control, thesis 6.4.4), as a ROS 2 node around arm_compare.identify.

    ros2 run arm_compare identify_server [--ros-args -p output_dir:=identify_results
                                          -p executor:=processes:2]

Action ``~/identify`` (arm_interfaces/action/IdentifyCriterion): the goal names the problem
to extend, the trial bags (or session folders and a task) and the criteria. Feedback every
outer iteration of the search (and per held-out trial); a cancel stops the search after the
current iteration and returns the best so far. The result carries the weights, their spread,
the fits and where the report and the prediction's bag (with /identify/result) are. Goals it
cannot run are aborted with the reason; the server keeps serving.

Parameters: ``output_dir`` (a new folder per goal under it unless the goal names one),
``executor`` (serial, processes[:N], dask-local[:N], dask://HOST:PORT: where the inner
solves run). One goal at a time; a goal sent meanwhile is aborted at once ("busy").
"""
from __future__ import annotations

import math
import sys
import threading
import time
import traceback
from datetime import datetime
from pathlib import Path

import rclpy
import rclpy.executors
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from arm_interfaces.action import IdentifyCriterion
from arm_records import topics as names

from ..errors import CompareError


class IdentifyServer(Node):
    def __init__(self):
        super().__init__(names.IDENTIFY_NODE)
        self.declare_parameter("output_dir", "identify_results")
        self.declare_parameter("executor", "serial")
        self._lock = threading.Lock()
        self._server = ActionServer(
            self, IdentifyCriterion,
            names.relative(names.IDENTIFY_ACTION, names.IDENTIFY_NODE),
            execute_callback=self._execute, goal_callback=lambda g: GoalResponse.ACCEPT,
            cancel_callback=lambda g: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup())
        self.get_logger().info("identify server ready (action ~/identify)")

    def _execute(self, goal_handle):
        result = IdentifyCriterion.Result()
        if not self._lock.acquire(blocking=False):
            return self._abort(goal_handle, result, "busy: an identification is running; "
                               "send the goal again when it has finished, or cancel it")
        try:
            return self._run(goal_handle, goal_handle.request, result)
        finally:
            self._lock.release()

    def _run(self, goal_handle, goal, result):
        from arm_optimizer.executors import make_executor

        from ..bags import read_observed
        from ..identify import DEFAULT_CRITERIA, run_identification
        from ..subject import session_body, trial_bags

        started = time.monotonic()

        def progress(info):
            if goal_handle.is_cancel_requested:
                return False
            fb = IdentifyCriterion.Feedback()
            if "held_out" in info:
                fb.phase = "held-out"
                fb.weights = [float(v) for v in info.get("weights", [])]
                fb.rms_deg = [float(v) for v in (info.get("rms_deg") or {}).values()]
            else:
                fb.iteration = int(info["iteration"])
                fb.phase = str(info.get("phase", ""))
                fb.step = float(info["step"])
                fb.weights = [float(v) for v in info["weights"]]
                fb.loss = float(info["loss"])
                fb.rms_deg = [float(v) for v in info["rms_deg"]]
                fb.duration = float(info["duration"])
                fb.evaluations = int(info["evaluations"])
            fb.elapsed = time.monotonic() - started
            goal_handle.publish_feedback(fb)
            return None

        try:
            problem = goal.problem
            if goal.problem_yaml.strip():
                from arm_optimizer.definitions import parse_yaml
                from arm_optimizer.errors import ProblemError

                if problem:
                    raise CompareError("give a problem name or problem_yaml, not both")
                try:
                    problem = parse_yaml(goal.problem_yaml)
                except ProblemError as exc:
                    raise CompareError(str(exc)) from None
            if not problem:
                raise CompareError("the goal names no problem to extend (bio_reach, ...)")
            bags = trial_bags(list(goal.observed_bags), int(goal.task) or None)
            trials = [read_observed(b) for b in bags]
            criteria = list(goal.criteria) or list(DEFAULT_CRITERIA)
            out = Path(goal.output_dir) if goal.output_dir else \
                Path(self.get_parameter("output_dir").value) / \
                datetime.now().strftime("identify-%Y%m%d-%H%M%S-%f")
            body = session_body(bags) if goal.scale_body else None
            spec = self.get_parameter("executor").value
            try:
                executor = make_executor(spec)
            except (ValueError, OSError) as exc:
                raise CompareError(f"executor {spec!r}: {exc}") from None
            with executor:
                run = run_identification(
                    trials, problem, out, criteria=criteria, executor=executor,
                    steps_per_interval=int(goal.steps_per_interval) or 4,
                    bootstrap=int(goal.bootstrap), seed=int(goal.seed),
                    leave_one_out=bool(goal.leave_one_out), callback=progress,
                    executor_name=executor.describe(), body=body,
                    movement=goal.movement or "hand_speed")
        except CompareError as exc:
            return self._abort(goal_handle, result, str(exc))
        except Exception as exc:  # noqa: BLE001 - the server keeps serving
            self.get_logger().error(traceback.format_exc())
            return self._abort(goal_handle, result, f"internal error: {exc}")
        s = run.summary
        result.criteria = list(s.criteria)
        result.weights = [float(v) for v in s.weights]
        result.spread = [float(v) for v in (s.spread or [math.nan] * len(s.criteria))]
        result.joint_names = list(s.rms_deg)
        result.rms_deg = [float(v) for v in s.rms_deg.values()]
        result.duration = float(s.duration)
        result.observed_duration = float(s.observed_duration)
        result.confirmed = bool(s.confirmed and s.confirmed["success"])
        result.report_path = str(run.files["report"])
        result.bag_path = str(run.files.get("bag", ""))
        result.wall_time = time.monotonic() - started
        result.success = result.confirmed
        result.message = ("weights " + ", ".join(f"{c} {w:.3f}" for c, w in s.shares().items())
                          + "; RMS " + ", ".join(f"{j} {v:.1f} deg"
                                                 for j, v in s.rms_deg.items())
                          + ("" if result.confirmed else
                             f"; the re-solved criterion misses its constraints: "
                             f"{(s.confirmed or {}).get('reason', 'not re-solved')}"))
        if goal_handle.is_cancel_requested:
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


def main(args=None):
    rclpy.init(args=args)
    node = IdentifyServer()
    executor = rclpy.executors.MultiThreadedExecutor(num_threads=3)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
