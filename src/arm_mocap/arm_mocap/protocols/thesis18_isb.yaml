# The thesis's 18 markers plus four ISB anatomical landmarks (Wu et al. 2005): the lateral and
# medial epicondyles and the radial and ulnar styloids, as palpated. The synthetic subject's
# C3D sessions carry them (arm_mocap.synth.c3d: `arm-mocap synth --format c3d`). The elbow is
# the midpoint of the epicondyles, the wrist of the styloids (landmarks, from the static
# trial: a palpated landmark is needed there only, and the segments are tracked by their
# technical markers); the shoulder and sternoclavicular centres stay functional (eq. 5.9).
# With --sequences isb the humerus and forearm angles are those of Wu et al.'s anatomical
# frames built from these landmarks (and the GH centre).
format: arm_mocap.protocol/1
name: thesis18_isb
extends: thesis18
markers:
  EL: {index: 19, c3d: EL, description: "lateral epicondyle (ISB landmark, palpated)"}
  EM: {index: 20, c3d: EM, description: "medial epicondyle (ISB landmark, palpated)"}
  RS: {index: 21, c3d: RS, description: "radial styloid (ISB landmark, palpated)"}
  US: {index: 22, c3d: US, description: "ulnar styloid (ISB landmark, palpated)"}
joints:
  elbow: {between: [humerus, forearm], method: landmarks, markers: [EL, EM]}
  wrist: {between: [forearm, hand], method: landmarks, markers: [RS, US]}
isb_landmarks: {EL: EL, EM: EM, RS: RS, US: US}   # the humerus and forearm frames of Wu et al.
