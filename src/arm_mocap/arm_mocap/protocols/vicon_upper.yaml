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
  sternum: {frame: thesis, markers: [XIPH, STER, T10, T1, STERr, STERl]}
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
laboratory: {forward: -X, up: +Z}   # Vicon's lab: Z up, the subject facing -X
# ISB anatomical frames (Wu et al. 2005) for --sequences isb: the humerus from GH and the
# epicondyles, the forearm from the epicondyles and the styloids, the thorax from IJ (STER),
# PX (XIPH) and the spinous processes this set has, T1 and T10, standing in for ISB's C7 and
# T8 (an approximation: one vertebra off at the top, two at the bottom).
isb_landmarks: {EL: EPICl, EM: EPICm, RS: STYLr, US: STYLu, IJ: STER, PX: XIPH, C7: T1, T8: T10}
# the 16 surface EMG channels (the 16 "IM EMG" channels and the force-plate voltages are not)
emg_channels: [Delt_ant.EMG1, Delt_med.EMG2, Delt_post.EMG3, Biceps.EMG4, Triceps.EMG5,
               Trap_sup.EMG6, Trap_inf.EMG7, Gd_dent.EMG8, Supra.EMG9, Infra.EMG10,
               Subscap.EMG11, Sensor 12.EMG12, Sensor 13.EMG13, Sensor 14.EMG14,
               Sensor 15.EMG15, Sensor 16.EMG16]
