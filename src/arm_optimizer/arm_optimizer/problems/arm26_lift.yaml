# Vertical lift of a 5 kg load with OpenSim's arm26 (arm_model built-in; muscles that only pull): from rest
# with the arm hanging (shoulder 10 deg behind the vertical, elbow 18 deg flexed, bio_reach's
# start posture in arm26's coordinates) to the hand at rest at the position of the posture
# (2.6, 0.35) rad: the arm raised forward to 149 deg, high above the shoulder. Minimum time
# (bio_reach adds joint-reaction stress; see objective below); activations strictly in [0, 1] (there are no
# relaxed bounds: these muscles cannot push), the coordinate ranges as joint limits.
# Status (issue 9 note): not solved. `arm-suite --task arm26_lift` (seed 1, the settings
# below): none of the GA's 80 lives (5 generations) met the terminal conditions (best
# violation 1.71, final time 0.838 s; 65 min to the last generation, compiling the NLP
# included, beside other jobs on the same 2 cores); the finish's
# outcome is in the issue note. With 5 kg in the hand arm26's muscles hold the shoulder
# still only in [-1.02, 0.13] and [2.08, 3.13] rad (bench/static_holding.py --load 5): the
# lift has to swing the load through 8 to 119 deg, and whether the muscles can is open.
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
# -1.2 rad, forward to 1.0, back to the joint limit -1.5, then up to the target. From the
# straight interpolation (the reach's start) no life met the terminal conditions (status
# above); IPOPT from this guess, constant activations 0.3 and 2.8 s, converged feasible
# (1.80 s, 294 iterations).
sqp: {method: hybrid, initial_states: interpolate, n_sqp: 20, final_iterations: 300,
      final_candidates: 4, compiled: true, max_steps_per_interval: 32,
      through: {postures: [[-1.2, 0.8], [1.0, 0.5], [-1.5, 1.2]], at: [0.25, 0.5, 0.72]}}
