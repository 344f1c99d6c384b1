"""Segment kinematics from markers (thesis section 5.3.4, 5.6, 5.8.1); no ROS.

* :mod:`.frames`: segment frames (eq. 5.1-5.2), local frames (eq. 5.3-5.4), best rotation
  (eq. 5.5), markers re-created from rotations;
* :mod:`.joint_centres`: joint centres (eq. 5.6-5.9);
* :mod:`.angles`: relative rotations (eq. 5.11), Euler decompositions (thesis, ISB);
* :mod:`.planar`: the best plane of motion and planar angles (section 5.8.1);
* :mod:`.model`: :class:`KinematicModel` tying them together for a session.
"""
from .angles import ISB, SEQUENCES, THESIS, angle_names, decompose, relative_rotations
from .frames import (SegmentDefinition, SegmentMotion, best_rotation, calibrate_segment,
                     recreate_markers, segment_frame)
from .joint_centres import JointCentre, fit_joint_centre, joint_centre_positions
from .model import KinematicModel, TrialKinematics
from .planar import Plane, best_plane, plane_axes, planar_angles

__all__ = ["ISB", "SEQUENCES", "THESIS", "JointCentre", "KinematicModel", "Plane",
           "SegmentDefinition", "SegmentMotion", "TrialKinematics", "angle_names",
           "best_plane", "best_rotation", "calibrate_segment", "decompose",
           "fit_joint_centre", "joint_centre_positions", "plane_axes", "planar_angles",
           "recreate_markers", "relative_rotations", "segment_frame"]
