# Vertical lift of a 5 kg load with OpenSim's arm26 (arm_model built-in; muscles that only pull): from rest
# with the arm hanging (shoulder 10 deg behind the vertical, elbow 18 deg flexed, bio_reach's
# start posture in arm26's coordinates) to the hand at rest at the position of the posture
# (2.6, 0.35) rad: the arm raised forward to 149 deg, high above the shoulder. Minimum time
# (bio_lift adds joint-reaction stress; see objective below); activations strictly in [0, 1] (there are no
# relaxed bounds: these muscles cannot push), the coordinate ranges as joint limits.
# Status (issue 9 note): solved. `arm-suite --task arm26_lift` (seed 1, the settings below):
# success, final time 1.795 s; on the grid violation 5.6e-17 after refining to 16 RK4 steps
# per interval; re-simulated adaptively terminal 3.6e-5 (29 min wall for the whole main job
# on 2 cores, the NLP compiled before). The motion pumps: with 5 kg in the hand arm26's
# muscles hold the shoulder still only in [-1.02, 0.13] and [2.08, 3.13] rad
# (bench/static_holding.py --load 5), so the arm swings back, forward, back to the joint
# limit -90 deg, and only then rises through the unholdable band to the target. From the
# straight interpolation (the reach's start) none of the GA's 80 lives met the terminal
# conditions; the lives now start from such a pump (sqp.through below).
name: arm26_lift
task: 7                 # the thesis task it predicts (section 5.2.4), compared with its trials
description: Vertical lift of a 5 kg load with OpenSim's arm26 (6 pull-only muscles), minimum time
model: arm26
params: {eff_load: 5.0}          # 5 kg at the hand, as bio_lift
nodes: 51
x0: [-0.17453292519943295, 0.3141592653589793, 0.0, 0.0]
terminal: {kind: end_effector, target_posture: [2.6, 0.35], weight: 1000.0}
controls: {lower: 0.0, upper: 1.0, strict_lower: 0.0, strict_upper: 1.0, resolution: 0.1}
final_time: {lower: 0.3, upper: 3.0, resolution: 0.01}
joint_limits: coordinate_ranges
objective:
  # minimum time only for now: the joint-reaction cost reads its distal frames' x as the axial
  # and y as the shear component (bio_arm's segments lie along x); arm26's lie along y, so
  # the cost needs a choice of axes before it means the same here (issue 9 note)
  final_time: {weight: 1.0, power: 1}
steps_per_interval: 8
ga: {population: 16, mutation_rate: 0.02, mean_crossovers: 2, i_max: 3, max_generations: 4}
# the lives start from states that pump before they rise (sqp.through): shoulder back to
# -1.2 rad, forward to 1.0, back to -1.5 (the joint limit is -pi/2), then up to the target.
# A single IPOPT solve from this guess (constant activations 0.3, 2.8 s) converged feasible
# too (1.80 s, 294 iterations).
sqp: {method: hybrid, initial_states: interpolate, n_sqp: 20, final_iterations: 300,
      final_candidates: 4, compiled: true, max_steps_per_interval: 32,
      through: {postures: [[-1.2, 0.8], [1.0, 0.5], [-1.5, 1.2]], at: [0.25, 0.5, 0.72]}}
