# bio_arm with the "3 pt" muscle geometry the thesis proposes (section 6.4.1, Figure 6.1):
# the same bodies, joints, origins and insertions, each muscle's path bent through one via
# point, and muscles that only pull. Everything not stated here comes from bio_arm.yaml.
#
# Why: bio_arm's straight muscles change the sign of their moment arms inside the motion the
# thesis predicts (its Figure 4.5; `arm-model moment-arms bio_arm bio_arm_3pt` plots both):
# the triceps flexes the elbow beyond 145 deg, the deltoid and biceps stop flexing the
# shoulder above 74 deg, the teres major stops extending it below -100 deg.
#
# Where the via points are. A straight segment from a point A on one body to a point B on
# the next, across a revolute joint J, has a zero moment arm exactly where J lies on the line
# AB, that is where the angle of B about J (in A's body) equals A's or A's + 180 deg: the arm
# keeps its sign over an interval of exactly 180 deg of the joint angle and no more. Each via
# point is placed so that this 180 deg window of the segment that crosses the joint is
# centred on the joint's range, with the origin and insertion kept where the thesis has them:
#   shoulder q1 in [-1.75, 1.37] rad (-100.3 to 78.5 deg: bio_reach/bio_lift start at -100
#     and end at 77.3 deg): windows (-100.9, 79.1) deg, margin 0.62 deg a side (a point path
#     cannot span more than 180 deg; arm26 uses wrapping surfaces there);
#   elbow q2 in [0, 2.6] rad (0 to 149 deg): windows (-15.5, 164.5) deg, margin 15.5 deg.
# Angles are about the joint centre, in the body's frame (x along the segment, y anterior
# when the arm hangs); the distance from the joint is a free choice, taken as written:
#   deltoid (20, node 19 on the humerus): 5 cm from the shoulder at 1.42 deg (over the head);
#   biceps (21, node 20 on the humerus): 3 cm from the shoulder at -3.15 deg (its groove);
#     its elbow segment (node 20 to the insertion) then has the window (-15.3, 164.7) deg;
#   brachioradialis (22, node 21 on the forearm): 8 cm from the elbow at 0.26 deg;
#   triceps (23, node 22 on the humerus): 3 cm from the elbow at -158.3 deg (posterior, above
#     the olecranon, as its tendon runs over it);
#   teres major (24, node 23 on the humerus): 4 cm from the shoulder at -79.1 deg.
# src/arm_model/test/test_bio_arm_3pt.py checks every sign over the ranges.
#
# Muscles: the pull-only De Groote (2016) law (arm_model.graph.muscle_laws) with the
# thesis's maximum forces FM, its rest lengths lo as optimal fibre lengths (rigid tendon of
# zero slack length: lo is the whole muscle's rest length in eq. 2.1), its maximum velocity
# vmax (20 m/s, in optimal lengths per second) and no passive force (eq. 2.1 has none and
# the listing's parallel stiffnesses k20..k24 are zero). Activations in [0, 1] only.
extends: bio_arm
name: bio_arm_3pt
description: Planar 2-DOF arm, five pull-only Hill muscles (De Groote 2016) with one via point each (thesis Figure 6.1)
graph: bio_arm_3pt.graph.yaml
coordinate_ranges: {q1: [-1.75, 1.37], q2: [0.0, 2.6]}
actuators:
  f20: {law: degroote2016, activation: u1, max_force: FM1, optimal_fiber_length: lo1, max_velocity: vmax/lo1, passive: 0}
  f21: {law: degroote2016, activation: u2, max_force: FM2, optimal_fiber_length: lo2, max_velocity: vmax/lo2, passive: 0}
  f22: {law: degroote2016, activation: u3, max_force: FM3, optimal_fiber_length: lo3, max_velocity: vmax/lo3, passive: 0}
  f23: {law: degroote2016, activation: u4, max_force: FM4, optimal_fiber_length: lo4, max_velocity: vmax/lo4, passive: 0}
  f24: {law: degroote2016, activation: u5, max_force: FM5, optimal_fiber_length: lo5, max_velocity: vmax/lo5, passive: 0}
parameters:
  # via points in their body frames (m): humerus frame node 3 (shoulder at x = r2, elbow at
  # x = r3), forearm frame node 6 (elbow at x = r4)
  r29x: -0.10502
  r29y: 0.00124
  r30x: -0.12505
  r30y: -0.00165
  r31x: -0.03000
  r31y: 0.00036
  r32x: 0.14713
  r32y: -0.01110
  r33x: -0.14745
  r33y: -0.03928
