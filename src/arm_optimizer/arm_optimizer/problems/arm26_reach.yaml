# Vertical reach with OpenSim's arm26 (arm_model built-in; muscles that only pull): from rest
# with the arm hanging (shoulder 10 deg behind the vertical, elbow 18 deg flexed, bio_reach's
# start posture in arm26's coordinates) to the hand at rest at the position of the posture
# (2.6, 0.35) rad: the arm raised forward to 149 deg, high above the shoulder. Minimum time
# (bio_reach adds joint-reaction stress; see objective below); activations strictly in [0, 1] (there are no
# relaxed bounds: these muscles cannot push), the coordinate ranges as joint limits.
# Status (issue 24 note): solved on Hermite-Simpson collocation, `arm-optimize arm26_reach
# --seed 1`: success, final time 0.67176 s (OpenSim Moco 4.6 on the same problem: 0.671745 s),
# re-simulated terminal 7.9e-5 after the mesh was refined to 2 per node; 36-55 s for seeds
# 1-3 in one process, plus 106 s compiling the NLP once (multiple shooting with 8 RK4 steps
# took 52 min for 0.674 s). arm26 has no deltoid: its muscles
# cannot hold the arm still with the shoulder between 36 and 122 deg (bench/static_holding.py),
# a band the path has to cross, nor at the target (149 deg, elbow 20 deg): the hand is at rest
# there only for an instant. Not in the main job (its joints are not the trials' q1, q2).
name: arm26_reach
task: 1                 # the thesis task it predicts (section 5.2.4), compared with its trials
description: Vertical reach with OpenSim's arm26 (6 pull-only muscles), minimum time
model: arm26
params: {eff_load: 0.0}
nodes: 51
x0: [-0.17453292519943295, 0.3141592653589793, 0.0, 0.0]
terminal: {kind: end_effector, target_posture: [2.6, 0.35], weight: 1000.0}
controls: {lower: 0.0, upper: 1.0, strict_lower: 0.0, strict_upper: 1.0, resolution: 0.1}
final_time: {lower: 0.2, upper: 2.0, resolution: 0.01}
joint_limits: coordinate_ranges
objective:
  # minimum time only for now: the joint-reaction cost reads its distal frames' x as the axial
  # and y as the shear component (bio_arm's segments lie along x); arm26's lie along y, so
  # the cost needs a choice of axes before it means the same here (issue 9 note)
  final_time: {weight: 1.0, power: 1}
# Hermite-Simpson collocation on the 50 control intervals (the transcription OpenSim Moco
# uses; one mesh interval per node, refined while the re-simulated motion drifts)
transcription: hermite_simpson
steps_per_interval: 1
ga: {population: 16, mutation_rate: 0.02, mean_crossovers: 2, i_max: 3, max_generations: 4}
# IPOPT's L-BFGS Hessian (hessian: limited-memory, OpenSim Moco's default) with room to
# converge (final_iterations 1500): with the exact Hessian every start and GA setting tried
# ended in the optimum at 0.673856 s; with L-BFGS the GA reaches Moco's, 0.67176 s (seed 1,
# 55 s, one process; bench/moco_arm26.py)
sqp: {method: hybrid, initial_states: interpolate, n_sqp: 20, final_iterations: 1500,
      final_candidates: 4, compiled: true, max_steps_per_interval: 32,
      hessian: limited-memory}
