# The thesis's 18-marker Optotrak protocol (Seth 1999, Table 5.2, section 5.3.2) as data:
# what arm_mocap reconstructs NDI sessions with by default (`--protocol thesis18`).
# Segment frames "thesis" (section 5.3.2): the first marker is the origin, the second
# minus the first the z axis, the third lies in the yz plane; every other marker is
# carried in the frame (eq. 5.3-5.5). Each marker is assigned to the bone it lies on
# (the styloid markers 4-7 to the forearm, 12 to the humerus; section 5.6.1 lumps radius
# and ulna into one forearm); the sternum frame borrows the clavicle's marker 16. Joint centres "functional": eq. 5.6-5.9, over every frame
# of every trial.
format: arm_mocap.protocol/1
name: thesis18
markers:            # label: NDI marker number (its item in a 3D file), C3D label, description
  M1: {index: 1, c3d: M1, description: "distal end of the middle finger proximal phalanx"}
  M2: {index: 2, c3d: M2, description: "head of little finger metacarpal"}
  M3: {index: 3, c3d: M3, description: "head of index finger metacarpal"}
  M4: {index: 4, c3d: M4, description: "posterior of ulnar styloid process"}
  M5: {index: 5, c3d: M5, description: "posterior of radial styloid process"}
  M6: {index: 6, c3d: M6, description: "anterior of radial styloid process"}
  M7: {index: 7, c3d: M7, description: "anterior of ulnar styloid process"}
  M8: {index: 8, c3d: M8, description: "anterior ridge of the radius (2/3 proximal to distal)"}
  M9: {index: 9, c3d: M9, description: "posterior ridge of the ulna (1/3 proximal to distal)"}
  M10: {index: 10, c3d: M10, description: "olecranon (ulna)"}
  M11: {index: 11, c3d: M11, description: "medial epicondyle (humerus)"}
  M12: {index: 12, c3d: M12, description: "lateral epicondyle (humerus)"}
  M13: {index: 13, c3d: M13, description: "greater tubercle (humerus)"}
  M14: {index: 14, c3d: M14, description: "acromion (acromioclavicular junction)"}
  M15: {index: 15, c3d: M15, description: "anterior ridge of clavicle (1/2 proximal to distal)"}
  M16: {index: 16, c3d: M16, description: "sternoclavicular junction (on clavicle)"}
  M17: {index: 17, c3d: M17, description: "angle of the 7th rib, left side of the thoracic cage"}
  M18: {index: 18, c3d: M18, description: "sternum immediately above the xiphoid process"}
segments:           # name: frame rule, markers (the first three define the frame)
  sternum: {frame: thesis, markers: [M18, M16, M17], borrowed: [M16]}   # 16 is on the clavicle
  clavicle: {frame: thesis, markers: [M16, M14, M15]}
  humerus: {frame: thesis, markers: [M13, M12, M11]}
  forearm: {frame: thesis, markers: [M10, M5, M4, M8, M6, M7, M9]}
  hand: {frame: thesis, markers: [M1, M3, M2]}
chain: [sternum, clavicle, humerus, forearm, hand]   # proximal to distal (section 5.3.4)
joints:             # name: the two segments it joins, how its centre is found
  sternoclavicular: {between: [sternum, clavicle], method: functional}
  shoulder: {between: [clavicle, humerus], method: functional}
  elbow: {between: [humerus, forearm], method: functional}
  wrist: {between: [forearm, hand], method: functional}
hand_marker: M1     # movement start and end (section 5.6.2)
