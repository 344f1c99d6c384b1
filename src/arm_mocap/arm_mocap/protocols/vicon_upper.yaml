# The upper-limb marker set of ../shared/data/c3d/Vicon.c3d (pyomeca/ezc3d test files: a right
# shoulder/arm study, 51 markers at 100 Hz), found by C3D label (a "Subject:" prefix is
# ignored). Segments as the thesis's chain (section 5.3.4): the thorax markers make the
# sternum segment (IJ = STER, PX = XIPH, C7 = T1, T8 = T10), the clavicle its six markers, the
# humerus its cluster with the epicondyles, the forearm its markers with the styloids, the hand
# its four. Frames by the thesis's rule (first marker origin, second - first z, third in the yz
# plane; the others carried). Joint centres: sternoclavicular and glenohumeral functional
# (eq. 5.9, over every frame of every trial), the elbow between the epicondyles and the wrist
# between the styloids (landmarks, as ISB, Wu et al. 2005). The scapula markers (ACRO_tip,
# SCAP_*) and WRIST are not used: this version's chain has no scapula.
format: arm_mocap.protocol/1
name: vicon_upper
markers:
  STER: {c3d: STER}
  XIPH: {c3d: XIPH}
  T1: {c3d: T1}
  T10: {c3d: T10}
  STERr: {c3d: STERr}
  STERl: {c3d: STERl}
  CLAV_SC: {c3d: CLAV_SC}
  CLAV_AC: {c3d: CLAV_AC}
  CLAV_ant: {c3d: CLAV_ant}
  CLAVm: {c3d: CLAVm}
  CLAV_post: {c3d: CLAV_post}
  CLAVl: {c3d: CLAVl}
  EPICl: {c3d: EPICl}
  ARMp_up: {c3d: ARMp_up}
  EPICm: {c3d: EPICm}
  DELT: {c3d: DELT}
  ARMl: {c3d: ARMl}
  ARMm: {c3d: ARMm}
  ARMp_do: {c3d: ARMp_do}
  LARM_elb: {c3d: LARM_elb}
  STYLr: {c3d: STYLr}
  STYLu: {c3d: STYLu}
  LARMm: {c3d: LARMm}
  LARMl: {c3d: LARMl}
  LARM_ant: {c3d: LARM_ant}
  STYLr_up: {c3d: STYLr_up}
  MEDH: {c3d: MEDH}
  INDEX: {c3d: INDEX}
  LASTC: {c3d: LASTC}
  LATH: {c3d: LATH}
segments:
  sternum: {frame: thesis, markers: [STER, XIPH, T1, T10, STERr, STERl]}
  clavicle: {frame: thesis, markers: [CLAV_SC, CLAV_AC, CLAV_ant, CLAVm, CLAV_post, CLAVl]}
  humerus: {frame: thesis, markers: [EPICl, ARMp_up, EPICm, DELT, ARMl, ARMm, ARMp_do]}
  forearm: {frame: thesis, markers: [LARM_elb, STYLr, STYLu, LARMm, LARMl, LARM_ant, STYLr_up]}
  hand: {frame: thesis, markers: [MEDH, INDEX, LASTC, LATH]}
chain: [sternum, clavicle, humerus, forearm, hand]
joints:
  sternoclavicular: {between: [sternum, clavicle], method: functional}
  shoulder: {between: [clavicle, humerus], method: functional}
  elbow: {between: [humerus, forearm], method: landmarks, markers: [EPICl, EPICm]}
  wrist: {between: [forearm, hand], method: landmarks, markers: [STYLr, STYLu]}
hand_marker: INDEX
