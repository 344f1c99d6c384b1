# Minimum-time manoeuvre of the planar two-link manipulator (thesis section 4.1): from the arm
# stretched along x to the arm stretched along y, at rest, torques bounded by eq. 4.5.
# J = rho S^T S + p^2 (eq. 4.9-4.11), 51 nodes, hybrid GA-SQP settings of section 4.1.3.
name: planar_min_time
description: Minimum-time manoeuvre of the planar 2-link manipulator (thesis 4.1)
model: planar_manipulator
nodes: 51
x0: [0.0, 0.0, 0.0, 0.0]
# eq. 4.7: the hand at (0, l1 + l2), "both initial and final velocities are zero": at rest in
# every joint (rest: joints). With phi's velocity rows (eq. 4.6) instead, the stretched arm is
# a singular posture and a zero hand velocity lets the arm whip through it (measured: 0.888 s
# with q' = (4.3, -11.1) rad/s at the end), which is not the manoeuvre of section 4.1.
terminal: {kind: end_effector, target: [0.0, 0.65], weight: 1000.0, rest: joints}
controls: {lower: [-25.0, -9.0], upper: [25.0, 9.0], resolution: 0.1}
final_time: {lower: 0.5, upper: 2.0, resolution: 0.01}
objective:
  final_time: {weight: 1.0, power: 2}
steps_per_interval: 2      # RK4 steps per control interval (violations agree with 4 and 8 to 1e-5)
# Multiple shooting (the default transcription), which the thesis's single shooting
# (--method ga-sqp) shares the grid with: Hermite-Simpson with one mesh interval per node was
# a little faster for the hybrid (bench/planar_min_time.py, 20 seeds: 20/20, median 2.22 s
# against 2.50 s), but single shooting on that one RK4 step per interval misses the
# re-simulation check (1.1e-4 against the limit 1e-4, 3 of 3 seeds)
# hybrid: the GA with IPOPT lives on the multiple-shooting transcription (up to 60 iterations,
# i.e. mostly to convergence), the finish from the 2 best lives, the NLP compiled (cached).
# One random chromosome in ~10 lands in the counter-revolving optimum (0.9166 s); the others
# in the q2 = 0 one (1.2373 s), and their matured selves dominate the population at once
# (D > D_max): 64 chromosomes make missing it unlikely (measured: bench/planar_min_time.py).
ga: {population: 64, mutation_rate: 0.02, mean_crossovers: 2, i_max: 3, max_generations: 2}
# barrier: adaptive (IPOPT's mu_strategy): 18 % fewer IPOPT iterations in the lives than
# monotone, and 20 of 20 seeds stop after the first generation instead of 17.
sqp: {method: hybrid, n_sqp: 60, final_iterations: 300, final_candidates: 2, compiled: true,
      life: constrained, barrier: adaptive}
