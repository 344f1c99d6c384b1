# Upper-limb model of Figure 2.4/2.5: humerus, forearm and hand in the vertical plane, shoulder
# and elbow revolute, wrist welded, five Hill muscles (eq. 2.1), gravity. Graph of Appendix
# A.2.1, parameter values of the Appendix A.2.2 listing (bioArm input for Dynopt).
# The listing names the graph's arm-element coordinates r2..r5 as r2x..r5x.
name: bio_arm
description: Planar 2-DOF arm with five Hill-type muscles and gravity (thesis Figure 2.4/2.5, A.2.1-A.2.2)
graph: bio_arm.graph
coordinates: [q1, q2]
controls: [u1, u2, u3, u4, u5]
control_bounds: {u1: [0.0, 1.0], u2: [0.0, 1.0], u3: [0.0, 1.0], u4: [0.0, 1.0], u5: [0.0, 1.0]}   # eq. 4.25
end_effector: 8
# Muscle names follow their attachments (origin -> insertion) and the muscles the thesis
# discusses (sections 4.2.4, 5.8.3); the listing calls them f1..f5 in edge order 20..24.
muscles: {20: deltoid, 21: biceps, 22: brachioradialis, 23: triceps, 24: teres_major}
actuators:
  f20: {law: hill, activation: u1, max_force: FM1, rest_length: lo1, max_velocity: vmax, alpha: alpha, beta: beta}
  f21: {law: hill, activation: u2, max_force: FM2, rest_length: lo2, max_velocity: vmax, alpha: alpha, beta: beta}
  f22: {law: hill, activation: u3, max_force: FM3, rest_length: lo3, max_velocity: vmax, alpha: alpha, beta: beta}
  f23: {law: hill, activation: u4, max_force: FM4, rest_length: lo4, max_velocity: vmax, alpha: alpha, beta: beta}
  f24: {law: hill, activation: u5, max_force: FM5, rest_length: lo5, max_velocity: vmax, alpha: alpha, beta: beta}
parameters:
  eff_load: 0.0        # end-effector load in kg (5.0 for the lift task of section 4.2)
  g: -9.81
  # rigid arm elements (m)
  r1x: 0.005
  r1y: 0.03
  r2: -0.155
  r3: 0.175
  r4: -0.11
  r5: 0.17
  r6x: -0.02
  r6y: 0.015
  r7x: r2 + 0.01
  r7y: -0.0567
  r8x: 0.005
  r8y: 0.02
  r9x: -0.085
  r9y: 0.007
  r10x: r5
  r10y: 0.01
  r11x: 0.12
  r11y: 0.015
  r12x: -0.135
  r12y: -0.015
  r13x: -0.135
  r13y: -0.019
  r28x: -0.065
  r28y: 0.0
  # masses (kg) and inertias (kg m^2) as printed
  m1: 2.7
  m2: 1.8
  m_hand: 0.4          # the hand (m3 less the load in it; arm_model.scaling sets it)
  m3: m_hand + eff_load
  J1: (1/12)*m1*(3*(2*r11y)**2 + (r3 - r2)**2)
  J2: (1/12)*m2*(3*(1.5*r10y)**2 + (r5 - r4)**2)
  J3: (1/2)*m3*0.004**2
  W1: m1*g
  W2: m2*g
  W3: m3*g
  # parallel elastic and viscous elements are zero in the listing
  k20: 0.0
  k21: 0.0
  k22: 0.0
  k23: 0.0
  k24: 0.0
  d20: 0.0
  d21: 0.0
  d22: 0.0
  d23: 0.0
  d24: 0.0
  # Hill law (eq. 2.1): maximum isometric force (N), rest length (m), maximum velocity (m/s)
  FM1: 1800.0
  FM2: 1500.0
  FM3: 600.0
  FM4: 2600.0
  FM5: 4400.0
  lo1: 0.15
  lo2: 0.2845
  lo3: 0.3257
  lo4: 0.31
  lo5: 0.065
  vmax: 20.0
  alpha: 0.5
  beta: 0.5
