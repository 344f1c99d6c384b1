"""arm26's wrapping surfaces, one at a time, against OpenSim's (issue 9).

    python bench/wrap_crosscheck.py [--states 600] [--seed 0] [--surfaces TRI,TRIlongglen,...]

For each surface the muscle lengths of arm26 (arm_model.graph.wrapping, only that surface
active) are compared with OpenSim 4.6's (bench/opensim_reference.py, only that surface
active) at random states over the coordinate ranges: the largest and the 95th-percentile
difference, how often each engine wraps, and how often they disagree on whether the path
wraps. Also prints how long each surface's tape (its length and two derivatives) takes to
build. No pass/fail: the numbers are what the issue note reports (cylinders are expected to
agree to well under 0.1 mm; ellipsoids differ by construction, see the wrapping module).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))
import opensim_reference as orf  # noqa: E402

from arm_model import codegen  # noqa: E402
from arm_model.graph.components import SpringDamperActuator  # noqa: E402
from arm_model.graph.opensim_import import document_to_yaml, osim_to_document  # noqa: E402
from arm_model.graph.yaml_format import parse_yaml_graph  # noqa: E402
from arm_model.mechanics import wrap_functions as wf  # noqa: E402
from arm_model.mechanics.equations import _wrapped_segment  # noqa: E402
from arm_model.mechanics.kinematics import branch_transformations, joint_coordinates  # noqa
from arm_model.model import MODELS_DIR  # noqa: E402

OSIM = MODELS_DIR / "arm26.osim"


def lengths_function(active):
    """q (B, 2) -> muscle lengths (B, 6) of arm26 with only the surfaces named in
    ``active``; and the seconds its surfaces' tapes took."""
    doc = osim_to_document(OSIM.read_text(), source="arm26.osim")
    graph, _, section = parse_yaml_graph(document_to_yaml(doc))
    tree = graph.spanning_tree()
    coords = joint_coordinates(tree, section["coordinates"])
    frames = branch_transformations(graph, tree, coords, simplify=False)
    out, tape_time = [], 0.0
    for e in graph.edges:
        c = e.component
        if not isinstance(c, SpringDamperActuator):
            continue
        pts, total = [e.start, *c.via, e.end], 0
        for k, (a, b) in enumerate(zip(pts[:-1], pts[1:]), start=1):
            d = frames[b].position - frames[a].position
            seg = sp.sqrt((d.T * d)[0, 0])
            ws = [w for w in c.wraps if w.applies_to(k) and w.name in active]
            for w in ws:
                t0 = time.perf_counter()
                wf.tape(wf.register(w))
                tape_time += time.perf_counter() - t0
            total += _wrapped_segment(frames, a, b, ws, seg)[0] if ws else seg
        out.append(total)
    q = [c.q for c in coords]
    f = codegen.compile_source(codegen.generate("lengths", [("q", q)],
                                                [((len(out),), out)]), "lengths")
    return (lambda Q: f(Q)[0]), tape_time


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=600)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--surfaces", default="TRI,TRIlongglen,TRIlonghh,BIClonghh")
    args = ap.parse_args()
    if not orf.available():
        sys.exit("opensim is not installed (requirements.txt)")
    rng = np.random.default_rng(args.seed)
    Q = np.column_stack([rng.uniform(-1.5707963, 3.14159265, args.states),
                         rng.uniform(0.0, 2.26892803, args.states)])
    zeros, half = np.zeros_like(Q), np.full((len(Q), 6), 0.5)
    straight = orf.OpenSimReference(OSIM, wraps=False)
    names = straight.muscle_names
    L0 = straight.evaluate(Q, zeros, half)["lengths"]
    for surface in args.surfaces.split(","):
        theirs = orf.OpenSimReference(OSIM, wraps=[surface]).evaluate(Q, zeros, half)["lengths"]
        f, tape_time = lengths_function({surface})
        ours = f(Q)
        touched = [j for j in range(6) if (np.abs(theirs[:, j] - L0[:, j]) > 1e-9).any()
                   or (np.abs(ours[:, j] - L0[:, j]) > 1e-9).any()]
        print(f"{surface} (tape {tape_time:.1f} s):")
        for j in touched:
            d = np.abs(ours[:, j] - theirs[:, j]) * 1000
            w_o, w_u = theirs[:, j] > L0[:, j] + 1e-9, ours[:, j] > L0[:, j] + 1e-9
            print(f"  {names[j]:9s} max {np.nanmax(d):7.3f} mm, p95 {np.nanpercentile(d, 95):7.3f}"
                  f" mm; wraps: OpenSim {w_o.mean():.2f}, arm_model {w_u.mean():.2f}, "
                  f"disagree {int((w_o != w_u).sum())} of {len(Q)}")


if __name__ == "__main__":
    main()
