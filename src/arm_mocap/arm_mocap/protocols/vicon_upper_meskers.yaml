# vicon_upper with the glenohumeral centre from the scapular landmarks of Vicon.c3d by the
# published regression of Meskers et al. (1998, J. Biomech. 31:93-96; arm_mocap.reconstruction
# .regression): AC the acromioclavicular joint (CLAV_AC), AA the angulus acromialis
# (SCAP_AA), TS the trigonum spinae, the root of the spine (SCAP_RS, "racine de l'epine"), AI
# the angulus inferior (SCAP_IA), PC the coracoid process (SCAP_CP). A right shoulder. The
# centre is computed in every frame of the static trial (the first recording when no
# --static is given) and fixed in the clavicle and humerus frames, like a landmark centre;
# the residual says how well the two segments then agree on it over every trial.
format: arm_mocap.protocol/1
name: vicon_upper_meskers
extends: vicon_upper
markers:
  SCAP_AA: {c3d: SCAP_AA, description: "angulus acromialis"}
  SCAP_RS: {c3d: SCAP_RS, description: "trigonum spinae (root of the spine)"}
  SCAP_IA: {c3d: SCAP_IA, description: "angulus inferior"}
  SCAP_CP: {c3d: SCAP_CP, description: "processus coracoideus"}
joints:
  shoulder:
    between: [clavicle, humerus]
    method: regression
    regression: meskers1998
    side: right
    markers: {AC: CLAV_AC, AA: SCAP_AA, TS: SCAP_RS, AI: SCAP_IA, PC: SCAP_CP}
