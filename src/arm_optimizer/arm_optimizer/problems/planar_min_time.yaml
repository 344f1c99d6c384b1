# Minimum-time manoeuvre of the planar two-link manipulator (thesis section 4.1): from the arm
# stretched along x to the arm stretched along y, at rest, torques bounded by eq. 4.5.
# J = rho S^T S + p^2 (eq. 4.9-4.11), 51 nodes, hybrid GA-SQP settings of section 4.1.3.
name: planar_min_time
description: Minimum-time manoeuvre of the planar 2-link manipulator (thesis 4.1)
model: planar_manipulator
nodes: 51
x0: [0.0, 0.0, 0.0, 0.0]
terminal: {kind: end_effector, target: [0.0, 0.65], weight: 1000.0}   # eq. 4.7: (0, l1 + l2)
controls: {lower: [-25.0, -9.0], upper: [25.0, 9.0], resolution: 0.1}
final_time: {lower: 0.5, upper: 2.0, resolution: 0.01}
objective:
  final_time: {weight: 1.0, power: 2}
steps_per_interval: 4
ga: {population: 80, mutation_rate: 0.02, mean_crossovers: 2, i_max: 10, max_generations: 60}
sqp: {n_sqp: 10, final_iterations: 300}
