"""The main job until the optimizer lands: derive both built-in models from their graphs,
simulate each with fixed controls, and leave the numbers and pictures in one folder."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .model import load_builtin
from .simulate import simulate


def _planar_case(model):
    # torque pattern of a minimum-time swing: accelerate, then brake (bounds of eq. 4.5)
    nodes = 11
    tau = np.linspace(0, 1, nodes)
    T1 = np.where(tau < 0.5, 25.0, -25.0)
    T2 = np.where(tau < 0.3, -9.0, np.where(tau < 0.7, 9.0, -9.0))
    return np.zeros(4), 1.0, np.column_stack([T1, T2])


def _bio_case(model):
    # from the "at ease" start of the Appendix A.2.2 listing, deltoid and biceps on
    nodes = 11
    x0 = np.array([-np.pi / 1.8, np.pi / 10, 0.0, 0.0])
    tau = np.linspace(0, 1, nodes)
    u = np.zeros((nodes, 5))
    u[:, 0] = 0.6 * np.minimum(1.0, 2 * tau)        # deltoid ramps up
    u[:, 1] = 0.4                                     # biceps
    u[:, 3] = 0.05                                    # triceps, a little co-contraction
    return x0, 0.4, u


def _plot(model, traj, path_stem, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = model.n_q
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    for i, name in enumerate(model.coordinates):
        ax.plot(traj.t, np.degrees(traj.x[:, i]), label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint angle (deg)")
    ax.set_title("Joint angles")
    ax.legend()
    ax.grid(alpha=0.3)
    ax = axes[1]
    if model.muscles:
        for i, name in enumerate(model.muscles):
            ax.plot(traj.t, traj.muscle_forces[:, i], label=name)
        ax.set_ylabel("muscle force (N)")
        ax.set_title("Muscle forces (Hill law, eq. 2.1)")
    else:
        for i, name in enumerate(model.controls):
            ax.plot(traj.t, traj.u[:, i], label=name)
        ax.set_ylabel("joint torque (N m)")
        ax.set_title("Joint torques")
    ax.set_xlabel("time (s)")
    ax.legend()
    ax.grid(alpha=0.3)
    ax = axes[2]
    P = model.node_positions(traj.x[:, :n])
    idx = [model.nodes.index(k) for k in STICK_NODES[model.name]]
    for k in range(0, len(traj.t), max(1, len(traj.t) // 12)):
        shade = 0.25 + 0.75 * k / max(1, len(traj.t) - 1)
        ax.plot(P[k, idx, 0], P[k, idx, 1], "-o", color=(0.1, 0.3, 0.8, shade), ms=3)
    ee = model.end_effector(traj.x[:, :n])
    ax.plot(ee[:, 0], ee[:, 1], "r--", lw=1, label="end-effector path")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Stick figure (darker = later)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(f"{path_stem}.{ext}", dpi=110)
    plt.close(fig)


# datum (base joint) -> elbow -> end effector: the nodes a stick figure connects
STICK_NODES = {"planar_manipulator": [7, 2, 6], "bio_arm": [1, 4, 8]}


def run_demo(out_dir):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = {}
    for name, case in (("planar_manipulator", _planar_case), ("bio_arm", _bio_case)):
        t0 = time.perf_counter()
        model = load_builtin(name)
        load_s = time.perf_counter() - t0
        x0, tf, controls = case(model)
        t0 = time.perf_counter()
        traj = simulate(model, x0, tf, controls, samples=101)
        sim_s = time.perf_counter() - t0
        ee = model.end_effector(traj.x[:, :model.n_q])
        record = {
            "model": name, "coordinates": model.coordinates, "controls": model.controls,
            "muscles": model.muscles, "joints": model.joints,
            "final_time": tf, "t": traj.t.tolist(), "x": traj.x.tolist(),
            "u": traj.u.tolist(), "muscle_forces": traj.muscle_forces.tolist(),
            "joint_reactions": traj.joint_reactions.tolist(),
        }
        (out_dir / f"{name}_simulation.json").write_text(json.dumps(record))
        _plot(model, traj, str(out_dir / f"{name}_simulation"),
              f"{name}: simulated {tf:g} s from fixed controls")
        summary[name] = {
            "load_or_derive_s": round(load_s, 2),
            "derivation_s": round(model.derivation_time, 2),
            "simulate_s": round(sim_s, 3),
            "final_angles_deg": np.degrees(traj.x[-1, :model.n_q]).round(2).tolist(),
            "final_end_effector_m": ee[-1, :2].round(4).tolist(),
        }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    print(f"demo output in {out_dir.resolve()}")
    for name, s in summary.items():
        print(f"  {name}: derived in {s['derivation_s']} s (loaded in {s['load_or_derive_s']} s),"
              f" simulated in {s['simulate_s']} s; final angles {s['final_angles_deg']} deg, "
              f"end effector at {s['final_end_effector_m']} m")
    return 0
