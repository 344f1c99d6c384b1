# bio_reach_3pt with first-order activation dynamics (De Groote et al. 2016,
# arm_model.mechanics.activation: activation time constant 15 ms, deactivation 60 ms): the
# activations of bio_arm_3pt's five pull-only muscles become states, x = [q, q', a], that
# follow the controls, now the muscles' excitations in [0, 1], with a delay. Everything else
# is bio_reach_3pt's (extends: its task, model, target, objective, GA and IPOPT settings).
# The muscles start relaxed at a = 0.05.
# The grid may be refined to 64 RK4 steps per interval: at 32 the re-simulated terminal
# miss was 3.5e-4 (> 1e-4), at 64 it is 2.0e-5.
# Status (issue 9 note): solved. `arm-optimize bio_reach_3pt_act --seed 1 --json`: success,
# final time 1.0534 s (bio_reach_3pt without the delay: 1.0446 s); on the grid defects
# 8.3e-13, terminal 7.5e-29; re-simulated adaptively terminal 2.0e-5, largest state
# difference 7.9e-5; 24 IPOPT solves. 14 min wall with its NLPs compiled (19 min the first
# time), both beside other optimisations on the same 2 cores.
extends: bio_reach_3pt
name: bio_reach_3pt_act
description: Vertical reach of the 3-pt pull-only arm with activation dynamics (excitations as controls), minimum time + joint-reaction stress
activation_dynamics: true
x0: [-1.7453292519943295, 0.3141592653589793, 0.0, 0.0, 0.05, 0.05, 0.05, 0.05, 0.05]
sqp: {max_steps_per_interval: 64}
