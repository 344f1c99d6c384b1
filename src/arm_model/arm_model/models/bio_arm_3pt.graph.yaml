# The thesis's arm graph (Appendix A.2.1, Figure 2.5) with the "3 pt" muscle geometry of
# Figure 6.1 (section 6.4.1): every muscle's path runs from its origin through one via node
# to its insertion. Edges 1-28 and nodes 1-18 are bio_arm.graph's (written out by
# arm_model.graph.yaml_format.graph_to_yaml); nodes 19-23 are the via points, fixed on the
# humerus (body node 3) or the forearm (body node 6) by the arm elements 29-33. Where they
# are and why: bio_arm_3pt.yaml.
name: bio_arm_3pt
nodes: 23
datum: 1
edges:
  - {number: 1, from: 1, to: 16, tree: true, type: arm, coords: [r1x, r1y, 0]}
  - {number: 2, from: 3, to: 2, tree: true, type: arm, coords: [r2, 0, 0]}
  - {number: 3, from: 3, to: 4, tree: true, type: arm, coords: [r3, 0, 0]}
  - {number: 4, from: 6, to: 5, tree: true, type: arm, coords: [r4, 0, 0]}
  - {number: 5, from: 6, to: 7, tree: true, type: arm, coords: [r5, 0, 0]}
  - {number: 6, from: 3, to: 12, tree: true, type: arm, coords: [r6x, r6y, 0]}
  - {number: 7, from: 3, to: 13, tree: true, type: arm, coords: [r7x, r7y, 0]}
  - {number: 8, from: 1, to: 17, tree: true, type: arm, coords: [r8x, r8y, 0]}
  - {number: 9, from: 6, to: 10, tree: true, type: arm, coords: [r9x, r9y, 0]}
  - {number: 10, from: 6, to: 18, tree: true, type: arm, coords: [r10x, r10y, 0]}
  - {number: 11, from: 3, to: 11, tree: true, type: arm, coords: [r11x, r11y, 0]}
  - {number: 12, from: 3, to: 14, tree: true, type: arm, coords: [r12x, r12y, 0]}
  - {number: 13, from: 6, to: 9, tree: true, type: arm, coords: [r13x, r13y, 0]}
  - {number: 14, from: 1, to: 2, tree: true, type: revolute}
  - {number: 15, from: 4, to: 5, tree: true, type: revolute}
  - {number: 16, from: 7, to: 8, tree: true, type: weld}
  - {number: 17, from: 1, to: 3, tree: false, type: body, mass: m1, inertia: [[0, 0, 0], [0, 0, 0], [0, 0, J1]]}
  - {number: 18, from: 1, to: 6, tree: false, type: body, mass: m2, inertia: [[0, 0, 0], [0, 0, 0], [0, 0, J2]]}
  - {number: 19, from: 1, to: 8, tree: false, type: body, mass: m3, inertia: [[0, 0, 0], [0, 0, 0], [0, 0, J3]]}
  - {number: 20, from: 16, to: 12, tree: false, type: spring_damper_actuator, stiffness: k20, damping: d20, actuator: f20, via: [19]}
  - {number: 21, from: 17, to: 10, tree: false, type: spring_damper_actuator, stiffness: k21, damping: d21, actuator: f21, via: [20]}
  - {number: 22, from: 11, to: 18, tree: false, type: spring_damper_actuator, stiffness: k22, damping: d22, actuator: f22, via: [21]}
  - {number: 23, from: 14, to: 9, tree: false, type: spring_damper_actuator, stiffness: k23, damping: d23, actuator: f23, via: [22]}
  - {number: 24, from: 15, to: 13, tree: false, type: spring_damper_actuator, stiffness: k24, damping: d24, actuator: f24, via: [23]}
  - {number: 25, from: 1, to: 3, tree: false, type: point_force, force: [0, W1, 0], frame: global}
  - {number: 26, from: 1, to: 6, tree: false, type: point_force, force: [0, W2, 0], frame: global}
  - {number: 27, from: 1, to: 8, tree: false, type: point_force, force: [0, W3, 0], frame: global}
  - {number: 28, from: 1, to: 15, tree: true, type: arm, coords: [r28x, r28y, 0]}
  - {number: 29, from: 3, to: 19, tree: true, type: arm, coords: [r29x, r29y, 0]}
  - {number: 30, from: 3, to: 20, tree: true, type: arm, coords: [r30x, r30y, 0]}
  - {number: 31, from: 6, to: 21, tree: true, type: arm, coords: [r31x, r31y, 0]}
  - {number: 32, from: 3, to: 22, tree: true, type: arm, coords: [r32x, r32y, 0]}
  - {number: 33, from: 3, to: 23, tree: true, type: arm, coords: [r33x, r33y, 0]}
