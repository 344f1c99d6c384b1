# OpenSim's arm26 with its wrapping surfaces (the same arm26.osim as arm26.yaml; credits and
# licence there: CC BY 3.0): the wrap cylinders TRIlongglen (on the base, at the glenoid) and
# TRI (on the humerus at the elbow: TRIlong, TRIlat, TRImed, BRA) and the wrap ellipsoids
# TRIlonghh and BIClonghh on the humerus head, with their PathWrap ranges and quadrants
# (arm_model.graph.wrapping). Cylinders are geodesics, as
# OpenSim's; an ellipsoid is the shortest path in the plane through the two end points and
# its centre (exact for a sphere), which is not OpenSim's path-dependent heuristic: the
# lengths of the muscles over the ellipsoids differ from OpenSim's (bench/wrap_crosscheck.py,
# bench/arm26_crosscheck.py report by how much).
# Its derivation takes about ten times arm26's (bench/derivation_time.py --models
# arm26_wrapped; 396 s against 38 s), once per machine (model cache). The CasADi expansion of an ellipsoid's tape
# is ~2.7e5 instructions per segment, so the compiled NLPs of the optimizer are not practical
# with this model; the numpy code serves it like any other.
extends: arm26
description: OpenSim arm26 with its 2 wrap cylinders and 2 wrap ellipsoids (2 DOF, 6 pull-only De Groote 2016 muscles), CC BY 3.0
osim_options:
  wrap: import
  end_effector: [r_ulna_radius_hand, [0.0, -0.33, 0.0]]
