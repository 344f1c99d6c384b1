# bio_arm with a spherical shoulder (section 2.3.3's remark: the same graph gives a 4-DOF arm).
# Everything not stated here comes from bio_arm.yaml (parameters merged key by key).
# Coordinates: the shoulder's X-Y-Z Cardan angles (shoulder_x, shoulder_y, q1) and the elbow
# q2; with shoulder_x = shoulder_y = 0 the arm moves in the vertical plane exactly as bio_arm
# with (q1, q2). The representation is singular at shoulder_y = +-pi/2.
extends: bio_arm
name: bio_arm_spatial
description: Spatial 4-DOF arm (spherical shoulder, revolute elbow) with five Hill muscles and gravity (thesis 2.3.3 remark)
graph: bio_arm_spatial.graph.yaml
coordinates: [shoulder_x, shoulder_y, q1, q2]
parameters:
  # axial moments of inertia of humerus and forearm as cylinders of the radii the planar
  # model's transverse moments J1, J2 use (2 r11y and 1.5 r10y)
  J1a: (1/2)*m1*(2*r11y)**2
  J2a: (1/2)*m2*(1.5*r10y)**2
