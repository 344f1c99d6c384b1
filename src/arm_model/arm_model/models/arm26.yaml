# OpenSim's arm26 (Models/Arm26/arm26.osim of opensim-org/opensim-models @ 20a888b, a copy of
# ../shared/data/opensim/arm26.osim shipped beside this file): 2 DOF (r_shoulder_elev,
# r_elbow_flex: CustomJoints about tilted axes), 6 muscles along 32 path points.
# Licence: CC BY 3.0. Credits (from the file): The OpenSim Development Team (Reinbolt, J;
# Seth, A; Habib, A; Hamner, S), adapted from Holzbaur, K.R.S., Murray, W.M., Delp, S.L.
# (2005) A Model of the Upper Extremity for Simulating Musculoskeletal Surgery and Analyzing
# Neuromuscular Control. Annals of Biomedical Engineering 33:829-840.
# Imported by arm_model.graph.opensim_import: the muscles get the pull-only rigid-tendon
# De Groote (2016) law with their Thelen2003Muscle parameters.
name: arm26
description: OpenSim arm26 (2 DOF, 6 Hill muscles, pull-only rigid-tendon De Groote 2016 law), CC BY 3.0
osim: arm26.osim
osim_options:
  # straight paths between the path points: its 2 wrap cylinders and 2 wrap ellipsoids are
  # ignored here (like for like with OpenSim's wrapping off: tests and
  # bench/arm26_crosscheck.py), and imported by the built-in arm26_wrapped
  wrap: ignore
  # arm26 has no hand marker: the hand point is 0.33 m down the forearm's long axis from the
  # elbow (ulna ~0.25 m plus half a hand); it carries the load eff_load (kg)
  end_effector: [r_ulna_radius_hand, [0.0, -0.33, 0.0]]
# The thesis's planar q1, q2 of a posture (as arm_mocap measures the trials; arm_compare.planar):
# node 5 is the r_shoulder joint centre (base (-0.0175, -0.007, 0.17) m: 0.793 m up), node 7
# the r_elbow joint centre (humerus (0.0061, -0.2904, -0.0123) m), the hand the end effector
planar_points: {shoulder: 5, elbow: 7}
# The muscle each actuator is, by the names of the trials' EMG channels (arm_compare.emg):
# no channel records brachialis (BRA), so it stays unmatched
emg_muscles: {TRIlong: triceps, TRIlat: triceps, TRImed: triceps, BIClong: biceps,
              BICshort: biceps, BRA: brachialis}
