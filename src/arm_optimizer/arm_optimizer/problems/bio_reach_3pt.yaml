# bio_reach with the "3 pt" muscles (thesis section 6.4.1, Figure 6.1; model bio_arm_3pt):
# the same task, start, target and objective, but muscles that only pull (De Groote 2016
# curves, one via point each, every moment arm of the right sign over the ranges) and
# activations strictly in [0, 1]: no relaxed bounds, the prediction the thesis could not make
# (section 4.2.4). The coordinate ranges are the joint limits (the elbow's includes eq. 4.22's).
name: bio_reach_3pt
description: Vertical reach of the 3-pt pull-only arm, minimum time + joint-reaction stress (thesis 4.2, 6.4.1)
task: 1
model: bio_arm_3pt
params: {eff_load: 0.0}
nodes: 51
x0: [-1.7453292519943295, 0.3141592653589793, 0.0, 0.0]     # -pi/1.8, pi/10 (listing)
terminal: {kind: end_effector, target_posture: [1.35, 0.35], weight: 1000.0}
controls: {lower: 0.0, upper: 1.0, strict_lower: 0.0, strict_upper: 1.0, resolution: 0.2}
final_time: {lower: 0.25, upper: 1.5, resolution: 0.01}   # below 0.25 s the GA finds "do not move"
joint_limits: coordinate_ranges       # q1 in [-1.75, 1.37], q2 in [0, 2.6] (bio_arm_3pt.yaml)
objective:
  final_time: {weight: 1.0, power: 1}
  joint_reaction:
    weight: 1.0
    form: listing
    joints: [joint14, joint15]                 # shoulder, elbow
    weights: [[1.0e-5, 4.0e-5], [1.5e-5, 1.0e-4]]
# 16 RK4 steps per interval: with hill_smooth, 4 and 8 drift above 1e-4 when re-simulated
# adaptively (measured on bio_reach, strict bounds: 16 gives 2.4e-5)
steps_per_interval: 16
# the thesis had population 120 for 285-437 generations (30-62 h); lives of IPOPT need far fewer
# (max_generations 2: measured on relaxed seeds 1 and 4, generations 3 and 4 found nothing the
# finish used; their 18 s pay for the cold fine restart below)
ga: {population: 16, mutation_rate: 0.02, mean_crossovers: 2, i_max: 3, max_generations: 2}
# hybrid: the GA with IPOPT lives on the multiple-shooting transcription, the terminal
# conditions and the elbow limit as constraints; lives start from the states interpolated
# from x0 to the target posture at rest (initial_states: interpolate). The lives run on a
# grid of 4 RK4 steps per interval (life_steps_per_interval: a life only has to find its
# basin), the finish converges there and carries the best onto the 16-step grid warm (a few
# iterations) and, beside it on the second worker, the runner-up cold (fine_restart: cold:
# IPOPT's barrier restarted, so the iterate settles in whichever basin of the fine NLP it
# reaches; on relaxed bio_reach this finds the best optima known, 0.50397 and 0.50402,
# which neither the lives nor the warm finishes reach: bench/README.md). The thesis's penalised single-shooting method
# stays available: --method ga-sqp (sqp.life/finish below). Every solution is re-simulated adaptively and the
# grid refined while it drifts (to 32 RK4 steps per interval at most); a solution that
# still drifts is reported as a failure.
sqp: {method: hybrid, initial_states: interpolate, n_sqp: 20, final_iterations: 300,
      fine_restart: cold, final_candidates: 4, compiled: true, life_steps_per_interval: 4,
      max_steps_per_interval: 32, life: penalised, finish: slsqp}
