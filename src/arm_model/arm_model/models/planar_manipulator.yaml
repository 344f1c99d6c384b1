# Planar two-link manipulator in the horizontal plane (thesis section 2.3.3, Figure 2.6/2.7),
# parameters of Appendix A.1.1 (planarEqns): l = [0.4, 0.25], J = [1.6, 0.195625, 0.01],
# m = [m1, 15, 6]; r1 = l1 and r2 + r3 = l2 with the centre of mass of link 2 at its middle
# (the (1/4) m2 l2^2 of eq. 2.8).
name: planar_manipulator
description: Planar two-link manipulator, horizontal plane, two joint torque drivers (thesis 2.3.3, A.1.1)
graph: planar_manipulator.graph
coordinates: [q1, q2]
controls: [T1, T2]
control_bounds: {T1: [-25.0, 25.0], T2: [-9.0, 9.0]}   # eq. 4.5
end_effector: 6
parameters:
  l1: 0.4
  l2: 0.25
  r1: l1
  r2: l2/2
  r3: l2/2
  # m1 is illegible in the printed listing; it has no effect on the motion or the reactions:
  # the mass of link 1 sits at the fixed pivot (node 1) in a horizontal plane.
  m1: 1.0
  m2: 15.0
  m3: 6.0
  J1: 1.6
  J2: 0.195625
  J3: 0.01
