# Vertical reach of the five-muscle arm (thesis section 4.2): from rest in the "at ease" posture
# of the Appendix A.2.2 listing to the hand at rest high above the shoulder, minimising
# time plus joint-reaction stress (eq. 4.20, 4.26 in the listing's squared form), with the
# elbow limit 0 <= q2 <= pi (eq. 4.22). The thesis took the end points from its subject's
# data (eq. 4.27); here the target is the hand position of the posture q = (1.35, 0.35) rad.
# Controls relaxed to [-1, 2] as the thesis had to (section 4.2.4); strict bounds [0, 1].
name: bio_reach
description: Vertical reach of the 5-muscle arm, minimum time + joint-reaction stress (thesis 4.2)
task: 1                 # the thesis task it predicts (section 5.2.4), compared with its trials
model: bio_arm
# eq. 2.1's force-length term has an infinite slope at the rest length: RK4 converges slowly
# across it and the solutions drift when re-simulated adaptively. hill_smooth is eq. 2.1 with
# |z|^alpha -> (z^2 + 0.01^2)^(alpha/2) - 0.1 (C-infinity, equal at the rest length, within
# 0.1 F_max A of eq. 2.1); `--muscle-law hill` (or muscle_law: hill) gives the thesis's law.
muscle_law: hill_smooth
params: {eff_load: 0.0}
nodes: 51
x0: [-1.7453292519943295, 0.3141592653589793, 0.0, 0.0]     # -pi/1.8, pi/10 (listing)
terminal: {kind: end_effector, target_posture: [1.35, 0.35], weight: 1000.0}
controls: {lower: -1.0, upper: 2.0, strict_lower: 0.0, strict_upper: 1.0, resolution: 0.2}
final_time: {lower: 0.25, upper: 1.5, resolution: 0.01}   # below 0.25 s the GA finds "do not move"
path_constraints:
  - {coordinate: q2, lower: 0.0, upper: 3.141592653589793, name: elbow limit (eq. 4.22)}
objective:
  final_time: {weight: 1.0, power: 1}
  joint_reaction:
    weight: 1.0
    form: listing
    joints: [joint14, joint15]                 # shoulder, elbow
    weights: [[1.0e-5, 4.0e-5], [1.5e-5, 1.0e-4]]
# Hermite-Simpson collocation (transcription.py) with 16 mesh intervals per control interval
# (800 in all): with hill_smooth the re-simulated motion needs that resolution (bench/
# bio_tasks.py, relaxed: at 8, 4 of the first 5 seeds drifted above 1e-4 and were refined
# to 16 on CasADi's virtual machine, 45-55 s per solve; at 16 they meet it, 2e-6 to 4e-5).
transcription: hermite_simpson
steps_per_interval: 16
# the thesis had population 120 for 285-437 generations (30-62 h); lives of IPOPT need far fewer
ga: {population: 16, mutation_rate: 0.02, mean_crossovers: 2, i_max: 3, max_generations: 2}
# hybrid: the GA with IPOPT lives on the transcription, the terminal conditions and the elbow
# limit as constraints; lives start from the states interpolated from x0 to the target
# posture at rest (initial_states: interpolate) on a grid of 2 mesh intervals per control
# interval (life_steps_per_interval: a life only has to find its basin); the finish
# converges there and carries the best two onto the 16-interval grid warm (a few iterations).
# With multiple shooting (16 RK4 steps) the cold fine restart was needed to reach 0.50397;
# on collocation the warm finishes reach 0.50399 (seed 0) in a quarter of the time
# (bench/bio_tasks.py). Every solution is re-simulated adaptively and the grid refined while
# it drifts; a solution that still drifts is reported as a failure. --method ga-sqp: the
# thesis's single shooting (its lives and finish: sqp.life, sqp.finish).
sqp: {method: hybrid, initial_states: interpolate, n_sqp: 20, final_iterations: 300,
      final_candidates: 4, compiled: true, life_steps_per_interval: 2,
      max_steps_per_interval: 32, life: penalised, finish: slsqp}
