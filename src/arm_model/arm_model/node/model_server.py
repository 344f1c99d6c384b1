"""Model server node: derives models from graphs and answers dynamics requests.

    ros2 run arm_model model_server [--ros-args -p preload:="[bio_arm]"]

Services (arm_interfaces/srv):
  ~/list_models       ListModels        built-in and loaded models
  ~/load_graph        LoadGraph         derive a model from DynaFlex or YAML graph text
  ~/describe_model    DescribeModel     coordinates, actuators, parameters, equations
  ~/evaluate_dynamics EvaluateDynamics  xdot (eq. 2.10) and exact Jacobians at a batch
  ~/simulate          Simulate          trajectory from controls at nodes (eq. 3.25)

It publishes nothing. A bad request (malformed graph, unknown model, wrong array sizes) gets
success=false and a message naming the problem; the node keeps serving.

Concurrency: the services share one reentrant callback group on a multi-threaded executor.
Derivations (a built-in model's first use, load_graph) run in a child process
(derivations.py) within the ``derive_timeout`` parameter (s), so the other services keep
answering while one runs, and a derivation that takes too long is stopped and reported.
"""
from __future__ import annotations

import sys
import traceback

import numpy as np
import rclpy
import rclpy.executors
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from arm_interfaces.srv import (DescribeModel, EvaluateDynamics, ListModels, LoadGraph,
                                Simulate)
from arm_records import topics as names
from arm_records.values import LIMITS

from ..errors import GraphError, ModelError
from ..model import BUILTIN
from ..requests import checked_params, dynamics_inputs, finite_array, finite_result
from ..simulate import simulate
from .derivations import DerivationWorker
from .messages import joint_trajectory, multiarray, named


class ModelServer(Node):
    """Serves built-in and loaded models (see module docstring)."""

    def __init__(self):
        super().__init__(names.MODEL_NODE)
        self.declare_parameter("preload", [""])
        self.declare_parameter("max_batch", LIMITS["batch"])
        self.declare_parameter("max_samples", 100_000)
        self.declare_parameter("derive_timeout", 900.0)
        self._models = {}
        self._descriptions = {}
        self._derive = DerivationWorker(self.get_parameter("derive_timeout").value)
        group = ReentrantCallbackGroup()
        for srv, name, cb in ((ListModels, "list_models", self._list),
                              (LoadGraph, "load_graph", self._load_graph),
                              (DescribeModel, "describe_model", self._describe),
                              (EvaluateDynamics, "evaluate_dynamics", self._evaluate),
                              (Simulate, "simulate", self._simulate)):
            self.create_service(srv, names.relative(names.model_service(name), names.MODEL_NODE),
                                cb, callback_group=group)
        for name in self.get_parameter("preload").value:
            if name:
                self._model(name)
        self.get_logger().info("model server ready (models: "
                               f"{', '.join(list(BUILTIN) + sorted(self._loaded()))})")

    def destroy_node(self):
        self._derive.close()
        return super().destroy_node()

    def _loaded(self):
        return [k for k in self._models if k not in BUILTIN]

    def _model(self, name):
        if name in self._models:
            return self._models[name]
        if name in BUILTIN:
            self.get_logger().info(f"deriving built-in model {name} ...")
            model = self._derive.builtin(name)
            self.get_logger().info(f"{name} ready (derivation {model.derivation_time:.1f} s "
                                   "or from cache)")
            self._models[name] = model
            return model
        shown = (repr(name) if len(name) <= 80
                 else f"{name[:77]!r}... ({len(name)} characters)")
        raise ModelError(f"unknown model {shown}; known: "
                         f"{', '.join(list(BUILTIN) + sorted(self._loaded()))}")

    def _fail(self, response, exc, what):
        if isinstance(exc, (GraphError, ModelError)):
            message = str(exc)
        else:  # an unexpected failure is reported too, and the node goes on serving
            message = f"internal error: {exc.__class__.__name__}: {exc}"
            self.get_logger().error(traceback.format_exc())
        self.get_logger().warning(f"{what} failed: {message}")
        response.success = False
        response.message = message
        return response

    # ---- services ---------------------------------------------------------------------
    def _list(self, request, response):
        names = list(BUILTIN) + sorted(self._loaded())
        response.names = names
        response.descriptions = [self._models[n].description if n in self._models
                                 else ("built-in (derived on first use)" if n in BUILTIN
                                       else "") for n in names]
        return response

    def _load_graph(self, request, response):
        try:
            name = request.name.strip()
            if not name:
                raise ModelError("a name for the model is required")
            if name in BUILTIN:
                raise ModelError(f"{name!r} is a built-in model; choose another name")
            if not request.graph_text.strip():
                raise GraphError("graph_text is empty")
            model = self._derive.graph_text(request.graph_text, name, request.format,
                                            f"graph '{name}'")
            self._models[name] = model
            response.success = True
            response.message = (f"derived {name}: {model.n_q} coordinates, "
                                f"{model.n_u} controls")
            response.name = name
            response.coordinates = model.coordinates
            response.actuators = model.controls
        except Exception as exc:  # noqa: BLE001 - every failure becomes a response
            return self._fail(response, exc, "load_graph")
        return response

    def _describe(self, request, response):
        try:
            model = self._model(request.name)
            d = model.describe()
            response.coordinates = d["coordinates"]
            response.actuators = d["controls"]
            response.muscles = d["muscles"]
            response.joints = d["joints"]
            values = d["parameters"]
            response.parameter_names = list(values)
            response.parameter_values = [float(v) for v in values.values()]
            response.mass_matrix = [e for row in d["mass_matrix"] for e in row]
            response.forcing = d["forcing"]
            lines = [f"{model.name}: {model.description}",
                     f"coordinates q = {d['coordinates']}, controls u = {d['controls']}",
                     "M(q) q'' = F(q, q', u)  (eq. 2.6)"]
            n = model.n_q
            for i in range(n):
                for j in range(n):
                    lines.append(f"M[{i + 1},{j + 1}] = {d['mass_matrix'][i][j]}")
            for i in range(n):
                lines.append(f"F[{i + 1}] = {d['forcing'][i]}")
            response.equations = "\n".join(lines)
            response.success = True
            response.message = "ok"
        except Exception as exc:  # noqa: BLE001
            return self._fail(response, exc, "describe_model")
        return response

    def _params(self, request):
        names, values = list(request.parameter_names), list(request.parameter_values)
        if len(names) != len(values):
            raise ModelError(f"{len(names)} parameter names but {len(values)} values")
        return checked_params(dict(zip(names, values)))

    def _evaluate(self, request, response):
        try:
            model = self._model(request.name)
            B = int(request.batch)
            if B < 1:
                raise ModelError("batch must be at least 1")
            if B > self.get_parameter("max_batch").value:
                raise ModelError(f"batch {B} exceeds max_batch "
                                 f"{self.get_parameter('max_batch').value}")
            x, u, params = dynamics_inputs(model, request.x, request.u,
                                           self._params(request), batch=B)
            if request.with_jacobians:
                xdot, A, Bu = model.jacobians(x, u, params)
                response.dfdx = finite_result("dfdx", A).ravel().tolist()
                response.dfdu = finite_result("dfdu", Bu).ravel().tolist()
            else:
                xdot = model.state_derivative(x, u, params)
            response.xdot = finite_result("xdot", xdot).ravel().tolist()
            response.n_states = model.n_x
            response.n_controls = model.n_u
            response.success = True
            response.message = "ok"
        except Exception as exc:  # noqa: BLE001
            return self._fail(response, exc, "evaluate_dynamics")
        return response

    def _simulate(self, request, response):
        try:
            model = self._model(request.name)
            nodes = int(request.nodes)
            if nodes < 2:
                raise ModelError(f"nodes must be at least 2, got {nodes}")
            controls = finite_array("controls", request.controls, nodes * model.n_u,
                                    f"({nodes} nodes x {model.n_u} controls)")
            if request.samples > self.get_parameter("max_samples").value:
                raise ModelError(f"samples {request.samples} exceeds max_samples")
            x0 = (np.zeros(model.n_x) if len(request.x0) == 0 else
                  finite_array("x0", request.x0, model.n_x, "states"))
            traj = simulate(model, x0, float(request.final_time),
                            controls.reshape(nodes, model.n_u), samples=int(request.samples),
                            params=self._params(request))
            jt = joint_trajectory(model.coordinates, traj.t, traj.x, traj.qdd,
                                  stamp=self.get_clock().now().to_msg())
            response.trajectory = jt
            response.controls = multiarray(traj.u, ["sample",
                                                    named("control", model.controls)])
            response.muscle_forces = multiarray(traj.muscle_forces, [
                "sample", named("muscle", model.muscles)])
            S = traj.joint_reactions.shape[0]
            response.joint_reactions = multiarray(
                traj.joint_reactions.reshape(S, -1),
                ["sample", named("joint_xyz",
                                 [f"{j}.{c}" for j in model.joints for c in "xyz"])])
            response.success = True
            response.message = f"simulated {len(traj.t)} samples over {request.final_time} s"
        except Exception as exc:  # noqa: BLE001
            return self._fail(response, exc, "simulate")
        return response


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = ModelServer()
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
