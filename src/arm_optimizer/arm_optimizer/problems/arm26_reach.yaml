# Vertical reach with OpenSim's arm26 (arm_model built-in; muscles that only pull): from rest
# with the arm hanging (shoulder 10 deg behind the vertical, elbow 18 deg flexed, bio_reach's
# start posture in arm26's coordinates) to the hand at rest at the position of the posture
# (2.6, 0.35) rad: the arm raised forward to 149 deg, high above the shoulder. Minimum time
# (bio_reach adds joint-reaction stress; see objective below); activations strictly in [0, 1] (there are no
# relaxed bounds: these muscles cannot push), the coordinate ranges as joint limits.
# Status (issue 9 note): solved. `arm-optimize arm26_reach --seed 1 --json`: success, final
# time 0.674 s; on the grid defects 3.2e-11, terminal 1.4e-24; re-simulated adaptively
# terminal 3.9e-6, path 3.6e-8 (52 min wall, of which 17 min compiling the NLP once, 31 MB of
# shared library; beside a second job on the other core). arm26 has no deltoid: its muscles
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
steps_per_interval: 8
ga: {population: 16, mutation_rate: 0.02, mean_crossovers: 2, i_max: 3, max_generations: 4}
sqp: {method: hybrid, initial_states: interpolate, n_sqp: 20, final_iterations: 300,
      final_candidates: 4, compiled: true, max_steps_per_interval: 32}
