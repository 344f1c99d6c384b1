"""Independent rigid-body reference: the two built-in arm_model models rebuilt in MuJoCo.

The MJCF models are written from the *parameter values* of ``ArmModel.parameter_values()``
(so both sides use the same numbers) but from the geometry of the graphs as read by hand
(src/arm_model/arm_model/models/*.graph), not from anything arm_model derives. MuJoCo then
does its own dynamics: composite-rigid-body mass matrix (``mj_fullM``), recursive
Newton-Euler bias forces (``qfrc_bias`` = C(q, q') q' + gravity term), spatial tendon
lengths and Jacobians (``ten_length``, ``ten_J`` = dL/dq), tendon/joint actuator
transmissions (``qfrc_actuator``) and interaction forces (``cfrc_int``).

Conventions, shared with arm_model
----------------------------------
Both models lie in the global x-y plane and every hinge turns about z. Body frames sit at
the joints (the x-axis along the link), so a graph point at ``c`` from a body's centre-of-
mass node is at ``c - (joint position from the COM node)`` in the MuJoCo body frame.

planar_manipulator (graph datum 7): link 1 turns about the fixed pivot (node 1, edge 4),
its mass m1 sits at the pivot and J1 is about the pivot; the elbow (node 2 = 3, edge 5) is
at (r1, 0) from the pivot; the link 2 COM (node 4) is at (r2, 0) from the elbow (edge 2
[4,3] coords -r2) and the tip (node 5 = 6, weld edge 6) at (r2 + r3, 0), where m3 / J3 sit.
No gravity (horizontal plane). Joint drivers T1 (edge 10, shoulder) and T2 (edge 11, elbow
relative rotation) are MuJoCo motors on the two hinges (gear 1).

bio_arm (datum 1): shoulder hinge at the ground origin (edge 14 [1,2]); humerus COM (node
3) at -r2 from the shoulder, elbow (node 4 = 5, edge 15) at r3 - r2; forearm COM (node 6)
at -r4 from the elbow, wrist (node 7 = 8, weld edge 16) at r5 - r4 from the elbow, hand
point mass m3 with J3 at the wrist. Gravity (0, g, 0). The five LSD muscles (edges 20..24,
origin -> insertion) are spatial tendons between sites; a MuJoCo ``general`` actuator on
each tendon (gain 1, no bias) applies ``ctrl`` along the tendon, so ``ctrl = -tension``
gives the generalised force of a muscle that pulls its ends together.

MuJoCo requires positive-definite inertia satisfying the triangle inequality
(A + B >= C), so the in-plane principal moments Ixx, Iyy cannot be tiny next to Izz; they
are set equal to Izz (``transverse`` argument). With all hinges about z and diagonal
inertias they do not enter the planar dynamics (omega = (0, 0, w): I omega = (0, 0, Izz w)
and omega x I omega = 0); ``transverse`` lets a caller check that.

Everything is numpy-in / numpy-out over a batch of states (loops over MuJoCo calls).
"""
from __future__ import annotations

import numpy as np

try:
    import mujoco
except ImportError as exc:  # pragma: no cover - mujoco is in requirements.txt
    raise ImportError("bench/mujoco_reference.py needs the 'mujoco' package "
                      "(pip install mujoco)") from exc

MODELS = ("planar_manipulator", "bio_arm")

#: bio_arm muscles in arm_model order (LSD edges 20..24): (name, origin site, insertion site)
BIO_ARM_MUSCLES = (
    ("deltoid", "n16", "n12"),          # edge 20 [16,12]: ground r1  -> humerus r6
    ("biceps", "n17", "n10"),           # edge 21 [17,10]: ground r8  -> forearm r9
    ("brachioradialis", "n11", "n18"),  # edge 22 [11,18]: humerus r11 -> forearm r10
    ("triceps", "n14", "n9"),           # edge 23 [14,9]:  humerus r12 -> forearm r13
    ("teres_major", "n15", "n13"),      # edge 24 [15,13]: ground r28 -> humerus r7
)

#: joints of arm_model (``ArmModel.joints``) -> MuJoCo body distal to the joint
JOINT_BODIES = {
    "planar_manipulator": {"joint4": "link1", "joint5": "link2", "joint6": "tip"},
    "bio_arm": {"joint14": "humerus", "joint15": "forearm", "joint16": "hand"},
}

#: end-effector node of each model file -> MuJoCo site
END_EFFECTOR_SITE = {"planar_manipulator": "n6", "bio_arm": "n8"}


def _f(x):
    return repr(float(x))


def _vec(*xs):
    return " ".join(_f(x) for x in xs)


def _inertial(mass, izz, pos=(0.0, 0.0, 0.0), transverse=None):
    ixy = izz if transverse is None else transverse
    return (f'<inertial pos="{_vec(*pos)}" mass="{_f(mass)}" '
            f'diaginertia="{_vec(ixy, ixy, izz)}"/>')


_HEADER = """<mujoco model="{name}">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option gravity="{gravity}" timestep="0.001" integrator="Euler">
    <flag contact="disable" constraint="disable" spring="disable" damper="disable"/>
  </option>
  <default>
    <joint type="hinge" axis="0 0 1" damping="0" armature="0" frictionloss="0"
           stiffness="0" limited="false"/>
  </default>
"""


def planar_manipulator_mjcf(p, transverse=None):
    """MJCF text of the planar manipulator from its parameter values ``p`` (a dict)."""
    r1, r2, r3 = p["r1"], p["r2"], p["r3"]
    return _HEADER.format(name="planar_manipulator", gravity="0 0 0") + f"""  <worldbody>
    <site name="n1" pos="0 0 0"/>
    <body name="link1" pos="0 0 0">
      <joint name="q1"/>
      {_inertial(p["m1"], p["J1"], transverse=transverse)}
      <site name="n2" pos="{_vec(r1, 0, 0)}"/>
      <body name="link2" pos="{_vec(r1, 0, 0)}">
        <joint name="q2"/>
        {_inertial(p["m2"], p["J2"], pos=(r2, 0, 0), transverse=transverse)}
        <site name="n4" pos="{_vec(r2, 0, 0)}"/>
        <site name="n5" pos="{_vec(r2 + r3, 0, 0)}"/>
        <body name="tip" pos="{_vec(r2 + r3, 0, 0)}">
          {_inertial(p["m3"], p["J3"], transverse=transverse)}
          <site name="n6" pos="0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="T1" joint="q1" gear="1"/>
    <motor name="T2" joint="q2" gear="1"/>
  </actuator>
</mujoco>
"""


def bio_arm_mjcf(p, transverse=None):
    """MJCF text of the bio_arm from its parameter values ``p`` (a dict)."""
    for i in (1, 2, 3):  # the graph's gravity PD forces are W_i = m_i g; MuJoCo has one g
        if not np.isclose(p[f"W{i}"], p[f"m{i}"] * p["g"], rtol=1e-12, atol=0.0):
            raise ValueError(f"W{i} = {p[f'W{i}']} is not m{i} g = {p[f'm{i}'] * p['g']}: "
                             "MuJoCo has a single gravity vector")
    r2, r3, r4, r5 = p["r2"], p["r3"], p["r4"], p["r5"]

    def pt(name):  # graph point coordinates (x, y)
        return p[name + "x"], p[name + "y"]

    def hum(name):  # humerus-frame point (given from COM node 3) in the shoulder frame
        x, y = pt(name)
        return _vec(x - r2, y, 0)

    def fore(name):  # forearm-frame point (given from COM node 6) in the elbow frame
        x, y = pt(name)
        return _vec(x - r4, y, 0)

    tendons = "\n".join(
        f'    <spatial name="{n}"><site site="{a}"/><site site="{b}"/></spatial>'
        for n, a, b in BIO_ARM_MUSCLES)
    actuators = "\n".join(
        f'    <general name="{n}" tendon="{n}" gainprm="1" biasprm="0 0 0"/>'
        for n, _, _ in BIO_ARM_MUSCLES)
    return _HEADER.format(name="bio_arm", gravity=_vec(0, p["g"], 0)) + f"""  <worldbody>
    <site name="n16" pos="{_vec(*pt('r1'), 0)}"/>
    <site name="n17" pos="{_vec(*pt('r8'), 0)}"/>
    <site name="n15" pos="{_vec(*pt('r28'), 0)}"/>
    <body name="humerus" pos="0 0 0">
      <joint name="q1"/>
      {_inertial(p["m1"], p["J1"], pos=(-r2, 0, 0), transverse=transverse)}
      <site name="n3" pos="{_vec(-r2, 0, 0)}"/>
      <site name="n12" pos="{hum('r6')}"/>
      <site name="n13" pos="{hum('r7')}"/>
      <site name="n11" pos="{hum('r11')}"/>
      <site name="n14" pos="{hum('r12')}"/>
      <body name="forearm" pos="{_vec(r3 - r2, 0, 0)}">
        <joint name="q2"/>
        {_inertial(p["m2"], p["J2"], pos=(-r4, 0, 0), transverse=transverse)}
        <site name="n6" pos="{_vec(-r4, 0, 0)}"/>
        <site name="n10" pos="{fore('r9')}"/>
        <site name="n18" pos="{fore('r10')}"/>
        <site name="n9" pos="{fore('r13')}"/>
        <body name="hand" pos="{_vec(r5 - r4, 0, 0)}">
          {_inertial(p["m3"], p["J3"], transverse=transverse)}
          <site name="n8" pos="0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
{tendons}
  </tendon>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


_BUILDERS = {"planar_manipulator": planar_manipulator_mjcf, "bio_arm": bio_arm_mjcf}


def build_mjcf(model_name, params, transverse=None):
    """MJCF text of ``model_name`` ('planar_manipulator' or 'bio_arm') from ``params``."""
    if model_name not in _BUILDERS:
        raise ValueError(f"unknown model {model_name!r}; known: {', '.join(MODELS)}")
    return _BUILDERS[model_name](params, transverse=transverse)


_COMPILED = {}


def compile_model(model_name, params, transverse=None):
    """(MjModel, MjData) for the model with these parameter values (memoised)."""
    key = (model_name, transverse, tuple(sorted((k, float(v)) for k, v in params.items())))
    if key not in _COMPILED:
        if len(_COMPILED) > 32:
            _COMPILED.clear()
        mj = mujoco.MjModel.from_xml_string(build_mjcf(model_name, params, transverse))
        _COMPILED[key] = (mj, mujoco.MjData(mj))
    return _COMPILED[key]


def _rows(a, width):
    a = np.asarray(a, dtype=float)
    a = a[None, :] if a.ndim == 1 else a
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"expected shape (B, {width}), got {np.shape(a)}")
    return a


def _set_state(mj, d, q, qd=None, ctrl=None):
    d.qpos[:] = q
    d.qvel[:] = 0.0 if qd is None else qd
    d.ctrl[:] = 0.0 if ctrl is None else ctrl
    d.qfrc_applied[:] = 0.0
    d.xfrc_applied[:] = 0.0


def mass_matrix(model_name, q, params, transverse=None):
    """MuJoCo's joint-space inertia matrix (mj_fullM) at each row of q: (B, nv, nv)."""
    mj, d = compile_model(model_name, params, transverse)
    q = _rows(q, mj.nq)
    out = np.empty((q.shape[0], mj.nv, mj.nv))
    for i, qi in enumerate(q):
        _set_state(mj, d, qi)
        mujoco.mj_forward(mj, d)
        mujoco.mj_fullM(mj, d, out[i])
    return out


def bias(model_name, q, qd, params, transverse=None):
    """MuJoCo's qfrc_bias (Coriolis/centrifugal + gravity) at each state: (B, nv).

    M q'' + qfrc_bias = applied generalised forces, so qfrc_bias = -(arm_model F at u = 0).
    """
    mj, d = compile_model(model_name, params, transverse)
    q, qd = _rows(q, mj.nq), _rows(qd, mj.nv)
    out = np.empty((q.shape[0], mj.nv))
    for i in range(q.shape[0]):
        _set_state(mj, d, q[i], qd[i])
        mujoco.mj_forward(mj, d)
        out[i] = d.qfrc_bias
    return out


def actuator_forces(model_name, q, ctrl, params, transverse=None):
    """MuJoCo's qfrc_actuator for actuator controls ``ctrl`` (B, nu): (B, nv).

    planar_manipulator: ctrl = (T1, T2) joint motors. bio_arm: one actuator per tendon that
    applies ``ctrl`` along the tendon (lengthening positive): use ctrl = -tension.
    """
    mj, d = compile_model(model_name, params, transverse)
    q, ctrl = _rows(q, mj.nq), _rows(ctrl, mj.nu)
    out = np.empty((q.shape[0], mj.nv))
    for i in range(q.shape[0]):
        _set_state(mj, d, q[i], None, ctrl[i])
        mujoco.mj_forward(mj, d)
        out[i] = d.qfrc_actuator
    return out


def _dense_ten_J(mj, d):
    """ten_J as a dense (ntendon, nv) array: MuJoCo >= 3.3 stores it sparse, with the row
    structure in the model (ten_J_rownnz/rowadr/colind); older versions store it dense."""
    if hasattr(mj, "ten_J_rownnz"):
        out = np.zeros((mj.ntendon, mj.nv))
        mujoco.mju_sparse2dense(out, d.ten_J, mj.ten_J_rownnz, mj.ten_J_rowadr,
                                mj.ten_J_colind)
        return out
    return np.asarray(d.ten_J).reshape(mj.ntendon, mj.nv)


def tendon_lengths_jacobians(q, params, transverse=None):
    """bio_arm tendon lengths (B, 5) and Jacobians dL/dq (B, 5, nv), muscles in arm_model
    order. arm_model's moment arms are -dL/dq."""
    mj, d = compile_model("bio_arm", params, transverse)
    q = _rows(q, mj.nq)
    L = np.empty((q.shape[0], mj.ntendon))
    J = np.empty((q.shape[0], mj.ntendon, mj.nv))
    for i, qi in enumerate(q):
        _set_state(mj, d, qi)
        mujoco.mj_forward(mj, d)
        L[i] = d.ten_length
        J[i] = _dense_ten_J(mj, d)
    return L, J


def tendon_velocities(q, qd, params, transverse=None):
    """bio_arm tendon lengthening rates dL/dt (B, 5)."""
    mj, d = compile_model("bio_arm", params, transverse)
    q, qd = _rows(q, mj.nq), _rows(qd, mj.nv)
    out = np.empty((q.shape[0], mj.ntendon))
    for i in range(q.shape[0]):
        _set_state(mj, d, q[i], qd[i])
        mujoco.mj_forward(mj, d)
        out[i] = d.ten_velocity
    return out


def hill_tension(params, lengths, velocities, u):
    """Muscle tensions (B, 5) of the bio_arm model file's laws, written out here in numpy:
    parallel spring k (l - 0) + damper d v + Hill eq. 2.1
    FM a [1 - (|l - lo| / lo)^alpha] (|vmax - v_s| / vmax)^beta, v_s = -v shortening."""
    p = params
    L, V, U = (np.asarray(a, dtype=float) for a in (lengths, velocities, u))
    out = np.empty(L.shape)
    for i in range(L.shape[1]):
        e, k = 20 + i, i + 1
        fm, lo = p[f"FM{k}"], p[f"lo{k}"]
        hill = (fm * U[:, i] * (1 - (np.abs(L[:, i] - lo) / lo) ** p["alpha"])
                * (np.abs(p["vmax"] + V[:, i]) / p["vmax"]) ** p["beta"])
        out[:, i] = p[f"k{e}"] * L[:, i] + p[f"d{e}"] * V[:, i] + hill
    return out


def site_positions(model_name, q, params, sites, transverse=None):
    """Global positions (B, len(sites), 3) of the named sites (graph nodes 'n<k>')."""
    mj, d = compile_model(model_name, params, transverse)
    q = _rows(q, mj.nq)
    ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, s) for s in sites]
    if min(ids) < 0:
        raise ValueError(f"unknown site among {sites}")
    out = np.empty((q.shape[0], len(sites), 3))
    for i, qi in enumerate(q):
        _set_state(mj, d, qi)
        mujoco.mj_kinematics(mj, d)
        out[i] = d.site_xpos[ids]
    return out


def end_effector(model_name, q, params, transverse=None):
    """Global position (B, 3) of the model file's end-effector node."""
    return site_positions(model_name, q, params, [END_EFFECTOR_SITE[model_name]],
                          transverse)[:, 0]


def joint_reactions(model_name, q, qd, params, ctrl=None, tensions=None, transverse=None):
    """Force (B, joints, 3) of each joint's proximal side on its distal side, in the distal
    body frame, from MuJoCo's cfrc_int (linear part) after forward dynamics.

    Joints in arm_model's order (JOINT_BODIES). ``ctrl`` drives the actuators (planar joint
    motors: their torques have no linear part). Tendon actuators act through generalised
    forces only, which cfrc_int does not see; so for bio_arm muscle tensions (B, 5) are
    passed as ``tensions`` instead and applied as Cartesian point forces at the attachment
    sites (xfrc_applied: +T along the muscle at its origin, -T at its insertion).
    """
    mj, d = compile_model(model_name, params, transverse)
    q, qd = _rows(q, mj.nq), _rows(qd, mj.nv)
    ctrl = np.zeros((q.shape[0], mj.nu)) if ctrl is None else _rows(ctrl, mj.nu)
    bodies = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, b)
              for b in JOINT_BODIES[model_name].values()]
    if tensions is not None:
        tensions = _rows(tensions, len(BIO_ARM_MUSCLES))
        sid = {s: mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, s)
               for _, a, b in BIO_ARM_MUSCLES for s in (a, b)}
    out = np.empty((q.shape[0], len(bodies), 3))
    for i in range(q.shape[0]):
        _set_state(mj, d, q[i], qd[i], ctrl[i])
        if tensions is not None:
            mujoco.mj_kinematics(mj, d)
            for k, (_, a, b) in enumerate(BIO_ARM_MUSCLES):
                pa, pb = d.site_xpos[sid[a]].copy(), d.site_xpos[sid[b]].copy()
                f = tensions[i, k] * (pb - pa) / np.linalg.norm(pb - pa)
                for site, point, force in ((a, pa, f), (b, pb, -f)):
                    body = mj.site_bodyid[sid[site]]
                    if body == 0:
                        continue  # on the ground
                    d.xfrc_applied[body, :3] += force
                    d.xfrc_applied[body, 3:] += np.cross(point - d.xipos[body], force)
        mujoco.mj_forward(mj, d)
        mujoco.mj_rnePostConstraint(mj, d)
        for j, b in enumerate(bodies):
            f = d.cfrc_int[b, 3:]              # global frame (spatial force: [torque, force])
            out[i, j] = d.xmat[b].reshape(3, 3).T @ f
    return out


def accelerations(model_name, q, qd, ctrl, params, transverse=None):
    """MuJoCo forward dynamics qacc (B, nv) for actuator controls ``ctrl``."""
    mj, d = compile_model(model_name, params, transverse)
    q, qd, ctrl = _rows(q, mj.nq), _rows(qd, mj.nv), _rows(ctrl, mj.nu)
    out = np.empty((q.shape[0], mj.nv))
    for i in range(q.shape[0]):
        _set_state(mj, d, q[i], qd[i], ctrl[i])
        mujoco.mj_forward(mj, d)
        out[i] = d.qacc
    return out


# ---------------------------------------------------------------------------------------
# arm_model <-> MuJoCo comparisons, shared by the test (src/arm_model/test/
# test_mujoco_crosscheck.py) and the benchmark (bench/crosscheck_mujoco.py)
# ---------------------------------------------------------------------------------------
def random_inputs(model, n, rng, qd_max=5.0):
    """n random states and controls of an ArmModel: q uniform in [-pi, pi), q' uniform in
    [-qd_max, qd_max] rad/s, u uniform within the model file's control bounds."""
    q = rng.uniform(-np.pi, np.pi, (n, model.n_q))
    qd = rng.uniform(-qd_max, qd_max, (n, model.n_q))
    bounds = model.spec.control_bounds
    lo = np.array([bounds.get(c, (-1.0, 1.0))[0] for c in model.controls], dtype=float)
    hi = np.array([bounds.get(c, (-1.0, 1.0))[1] for c in model.controls], dtype=float)
    u = lo + (hi - lo) * rng.uniform(size=(n, model.n_u))
    return q, qd, u


def compare(model, q, qd, u, params=None, transverse=None):
    """Pairs ``{quantity: (arm_model value, reference value)}`` at the given states.

    ``model`` is an ArmModel ('planar_manipulator' or 'bio_arm'), ``params`` optional
    parameter overrides (e.g. ``{'eff_load': 5.0}``) applied to both sides.
    """
    name = model.name
    p = model.parameter_values(params)
    x = np.hstack([q, qd])
    u0 = np.zeros_like(u)
    F0 = model.forcing(q, qd, u0, params)
    dF = model.forcing(q, qd, u, params) - F0
    out = {
        "mass_matrix": (model.mass_matrix(q, params), mass_matrix(name, q, p, transverse)),
        "forcing_u0 = -qfrc_bias": (F0, -bias(name, q, qd, p, transverse)),
    }
    if name == "planar_manipulator":
        ctrl = u
        out["F(u)-F(0) = u"] = (dF, u)
        out["F(u)-F(0) = qfrc_actuator"] = (dF, actuator_forces(name, q, u, p, transverse))
        out["joint_reactions"] = (model.joint_reactions(x, u, params),
                                  joint_reactions(name, q, qd, p, u, None, transverse))
    else:
        ms = model.muscle_state(x, u, params)
        L, J = tendon_lengths_jacobians(q, p, transverse)
        V = tendon_velocities(q, qd, p, transverse)
        ctrl = -ms["forces"]
        out["muscle_lengths = ten_length"] = (ms["lengths"], L)
        out["moment_arms = -ten_J"] = (ms["moment_arms"], -J)
        out["muscle_velocities = ten_velocity"] = (ms["velocities"], V)
        out["tensions = Hill(ten_length, ten_velocity)"] = (ms["forces"],
                                                            hill_tension(p, L, V, u))
        out["F(u)-F(0) = sum T_i r_i"] = (dF, np.einsum("bk,bkn->bn", ms["forces"],
                                                        ms["moment_arms"]))
        out["F(u)-F(0) = qfrc_actuator(-T)"] = (dF, actuator_forces(name, q, ctrl, p,
                                                                    transverse))
        out["joint_reactions (u=0)"] = (model.joint_reactions(x, u0, params),
                                        joint_reactions(name, q, qd, p, None, None,
                                                        transverse))
        out["joint_reactions (muscles as point forces)"] = (
            model.joint_reactions(x, u, params),
            joint_reactions(name, q, qd, p, None, ms["forces"], transverse))
    out["accelerations = qacc"] = (model.state_derivative(x, u, params)[:, model.n_q:],
                                   accelerations(name, q, qd, ctrl, p, transverse))
    mj, _ = compile_model(name, p, transverse)
    sites = [mj.site(i).name for i in range(mj.nsite)]
    nodes = [model.nodes.index(int(s[1:])) for s in sites]
    out["node_positions = site_xpos"] = (model.node_positions(q, params)[:, nodes],
                                         site_positions(name, q, p, sites, transverse))
    return out


def differences(ours, ref):
    """(max abs difference, max relative difference, scale) of two batches (B, ...).

    The relative difference of a state is max|ours - ref| / max|ref| over that state's
    entries (normwise, so that entries that happen to be ~0 do not blow it up); the scale
    is max|ref| over the batch.
    """
    ours, ref = np.asarray(ours, float), np.asarray(ref, float)
    B = ref.shape[0]
    err = np.abs(ours - ref).reshape(B, -1)
    mag = np.abs(ref).reshape(B, -1)
    per_state = err.max(axis=1) / np.maximum(mag.max(axis=1), np.finfo(float).tiny)
    return float(err.max()), float(per_state.max()), float(mag.max())
