"""The subject's kinematic model from a session (section 5.3.4) and the reconstruction of
trials with it.

:meth:`KinematicModel.build`: local segment frames from the calibration trial
(eq. 5.1-5.4), the best rotation of every segment in every frame of every trial (eq. 5.5),
the joint centres over all those frames (eq. 5.6-5.9), the segment lengths (Table 5.4) and,
for the ISB option, the anatomical alignment of each segment in the calibration posture.

:meth:`KinematicModel.reconstruct`: for one trial, segment rotations, joint-centre
trajectories, relative rotations (eq. 5.11) and their angles, the best plane of motion and
the planar angles (section 5.8.1), and the markers re-created from the rotations with their
residuals (Figures 5.7-5.8).

Marker arrays are (F, N, 3) in mm with marker number m at index m - 1 (Table 5.2).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..protocol import CHAIN, JOINTS, SEGMENTS, SEGMENT_LENGTH_ENDS
from . import angles as angles_mod
from .frames import best_rotation, calibrate_segment, recreate_markers
from .joint_centres import (fit_joint_centre, fixed_joint_centre, joint_centre_positions,
                            landmark_joint_centre)
from .regression import regression_centre
from .planar import Plane, best_plane, planar_angles

LAB_AXES = np.eye(3)


def _unit(v):
    return v / np.linalg.norm(v)


def _columns(markers, numbers, source="markers"):
    X = np.asarray(markers, float)
    if X.ndim != 3 or X.shape[2] != 3:
        raise ValueError(f"{source}: marker array must be (frames, markers, 3), got {X.shape}")
    top = max(numbers)
    if X.shape[1] < top:
        raise ValueError(f"{source}: {X.shape[1]} markers, but the segment definitions use "
                         f"marker {top}")
    return X[:, [m - 1 for m in numbers]]


@dataclass
class TrialKinematics:
    """Everything reconstructed from one trial (angles in rad, lengths in mm)."""
    motions: dict                 # segment -> SegmentMotion
    joint_positions: dict         # joint -> (F, 3)
    relative: dict                # segment -> (F, 3, 3) relative rotation R_i (eq. 5.11)
    angles: np.ndarray            # (F, 15)
    angle_names: list
    plane: Plane
    planar: np.ndarray            # (F, 2) q1, q2
    planar_velocity: np.ndarray   # (F, 2) rad/s
    recreated: dict               # segment -> (F, M, 3)
    residual_rms: dict            # segment -> {marker: RMS |observed - recreated| (mm)}
    defined_fraction: dict        # segment -> fraction of frames with a rotation
    segment_markers: dict = None  # segment -> marker numbers (order of ``recreated``)

    def marker_recreated(self, number, segment):
        seg_markers = self.segment_markers[segment]
        return self.recreated[segment][:, seg_markers.index(number)]


@dataclass
class KinematicModel:
    segments: dict                    # name -> SegmentDefinition
    joints: dict                      # name -> JointCentre
    lengths: dict                     # segment -> mm (Table 5.4)
    alignment: dict                   # segment -> 3x3, anatomical axes in local coordinates
    calibration_check: dict = field(default_factory=dict)   # segment -> mm
    rate: float = 80.0
    hand_in_forearm: np.ndarray = None   # marker 1 in the forearm frame, calibration posture
    joint_defs: list = field(default_factory=lambda: list(JOINTS))   # name, proximal, distal
    hand_number: int = 1              # the hand marker (movement start/end), Table 5.2's 1

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls, calibration, trials, segments=None, end_calibration=None, rate=80.0,
              joints=None, hand_marker=1, isb_landmarks=None, trial_names=None):
        """From the calibration trial (F, N, 3) and all trials (list of (F, N, 3)) used for
        the joint centres (the calibration trial is added to them); ``segments`` (marker
        numbers) and ``joints`` (name, proximal, distal) of a protocol, by default the
        thesis's (arm_mocap.protocol)."""
        segments = dict(segments or SEGMENTS)
        for name in CHAIN:
            if name not in segments:
                raise ValueError(f"segment definitions lack {name!r} (chain: {CHAIN})")
        defs = {}
        for name in CHAIN:
            nums = segments[name]
            defs[name] = calibrate_segment(name, nums, _columns(calibration, nums,
                                                                "calibration trial"))
        check = {}
        if end_calibration is not None:
            for name in CHAIN:
                nums = segments[name]
                try:
                    d = calibrate_segment(name, nums, _columns(end_calibration, nums,
                                                               "end calibration"))
                except ValueError:
                    check[name] = float("nan")
                    continue
                # compare shapes independent of the frame: inter-marker distances
                a, b = defs[name].local, d.local
                da = np.linalg.norm(a[:, None] - a[None], axis=2)
                db = np.linalg.norm(b[:, None] - b[None], axis=2)
                check[name] = float(np.abs(da - db).max())
        model = cls(segments=defs, joints={}, lengths={}, alignment={},
                    calibration_check=check, rate=float(rate),
                    joint_defs=list(joints or JOINTS), hand_number=int(hand_marker))
        all_trials = [np.asarray(calibration, float)] + [np.asarray(t, float) for t in trials]
        motions = [model.segment_motions(t) for t in all_trials]
        for j in model.joint_defs:
            if getattr(j, "method", "functional") == "regression":
                C = regression_centre(j.regression, _columns(calibration, j.landmarks,
                                                             "calibration trial"), j.side)
                model.joints[j.name] = fixed_joint_centre(
                    j.name, j.proximal, j.distal, C, motions[0][j.proximal],
                    motions[0][j.distal], [m[j.proximal] for m in motions],
                    [m[j.distal] for m in motions], method=f"regression {j.regression}")
                continue
            if getattr(j, "method", "functional") == "landmarks":
                model.joints[j.name] = landmark_joint_centre(
                    j.name, j.proximal, j.distal, _columns(calibration, j.landmarks,
                                                           "calibration trial"),
                    motions[0][j.proximal], motions[0][j.distal],
                    [m[j.proximal] for m in motions], [m[j.distal] for m in motions])
                continue
            use = motions
            if getattr(j, "trials", ()):
                names = ["calibration"] + list(trial_names or [])
                use = [m for m, n in zip(motions, names) if n in j.trials]
                if not use:
                    raise ValueError(f"joint {j.name}: none of its trials "
                                     f"{', '.join(j.trials)} is among the session's "
                                     f"({', '.join(names[1:])})")
            model.joints[j.name] = fit_joint_centre(
                j.name, j.proximal, j.distal, [m[j.proximal] for m in use],
                [m[j.distal] for m in use])
        model.lengths = model._segment_lengths()
        model.alignment = model._anatomical_alignment(motions[0])
        if isb_landmarks:
            model.alignment.update(model._isb_landmark_alignment(
                np.asarray(calibration, float), motions[0], isb_landmarks))
        fm = motions[0]["forearm"]
        cal = np.asarray(calibration, float)
        if cal.shape[1] >= model.hand_number:
            v = np.einsum("fij,fj->fi", fm.R, cal[:, model.hand_number - 1] - fm.o)
            with np.errstate(invalid="ignore"):
                model.hand_in_forearm = np.nanmean(v, axis=0)
        return model

    def segment_motions(self, markers):
        """Best rotation (eq. 5.5) of every segment in every frame: segment -> SegmentMotion."""
        return {name: best_rotation(d.local, _columns(markers, d.markers))
                for name, d in self.segments.items()}

    def _segment_lengths(self):
        J = self.joints
        out = {}
        for seg, (a, b) in SEGMENT_LENGTH_ENDS.items():
            pts = []
            for kind, what in (a, b):
                if kind == "origin":
                    pts.append(np.zeros(3))
                elif kind == "marker":
                    d = self.segments[seg]
                    what = self.hand_number if what == 1 else what
                    pts.append(d.local[d.markers.index(what)])
                else:
                    jc = J[what]
                    pts.append(jc.c_proximal if jc.proximal == seg else jc.c_distal)
            out[seg] = float(np.linalg.norm(pts[1] - pts[0]))
        return out

    def _anatomical_alignment(self, calib_motions):
        """Constant C per segment so that R^T C is the anatomical frame (ISB option)."""
        Gm = {s: angles_mod.mean_rotation(m.G) for s, m in calib_motions.items()}
        jp = {}
        for j in self.joint_defs:
            pos = joint_centre_positions(self.joints[j.name], calib_motions[j.proximal],
                                         calib_motions[j.distal])
            jp[j.name] = np.nanmean(pos, axis=0)
        hand = self.segments["hand"]
        m = calib_motions["hand"]
        h = self.hand_number
        tip = np.nanmean(m.o + np.einsum("fji,j->fi", m.R, hand.local[hand.markers.index(h)])
                         if h in hand.markers else np.full((1, 3), np.nan), axis=0)
        X, Y, Z = LAB_AXES
        axes = {"sternum": np.eye(3)}
        zc = _unit(jp["shoulder"] - jp["sternoclavicular"])
        xc = _unit(np.cross(Y, zc))
        axes["clavicle"] = np.column_stack([xc, np.cross(zc, xc), zc])
        for seg, (prox, dist) in {"humerus": (jp["shoulder"], jp["elbow"]),
                                  "forearm": (jp["elbow"], jp["wrist"]),
                                  "hand": (jp["wrist"], tip)}.items():
            y = _unit(prox - dist)
            z = _unit(Z - np.dot(Z, y) * y)
            axes[seg] = np.column_stack([np.cross(y, z), y, z])
        return {s: Gm[s].T @ axes[s] for s in CHAIN if np.isfinite(axes[s]).all()}

    def _isb_landmark_alignment(self, cal, calib_motions, roles):
        """Anatomical frames of Wu et al. (2005) from landmarks in the calibration trial,
        where the protocol names them (``roles``: EL, EM, RS, US -> marker numbers):

        * humerus: origin GH; Y from the epicondyles' midpoint E to GH; X perpendicular to
          the plane of GH, EL and EM, forward (Y x (EL - EM)); Z = X x Y;
        * forearm: Y from the ulnar styloid to E; X perpendicular to the plane of US, RS
          and E (Y x (RS - US)); Z = X x Y;
        * thorax (the sternum segment): Y from the midpoint of PX and T8 to the midpoint of
          IJ and C7; Z perpendicular to the plane of IJ, C7 and mid(PX, T8), to the right;
          X = Y x Z (forward).

        Returned as the constant C of each segment (its anatomical axes in the segment's
        technical frame, averaged over the calibration frames), as _anatomical_alignment."""
        def pos(role):
            return cal[:, roles[role] - 1] if role in roles else None

        def frame(y, lateral):
            y = y / np.linalg.norm(y, axis=1, keepdims=True)
            x = np.cross(y, lateral)
            x /= np.linalg.norm(x, axis=1, keepdims=True)
            return np.stack([x, y, np.cross(x, y)], axis=2)          # columns X, Y, Z

        out = {}
        EL, EM, RS, US = (pos(r) for r in ("EL", "EM", "RS", "US"))
        if EL is None or EM is None:
            EL = EM = None
        axes = {}
        if EL is not None:
            E = 0.5 * (EL + EM)
            gh = joint_centre_positions(self.joints["shoulder"], calib_motions["clavicle"],
                                        calib_motions["humerus"])
            axes["humerus"] = frame(gh - E, EL - EM)
        IJ, PX, C7, T8 = (pos(r) for r in ("IJ", "PX", "C7", "T8"))
        if IJ is not None:       # thorax: Y from mid(PX, T8) to mid(IJ, C7), Z right
            low = 0.5 * (PX + T8)
            y = 0.5 * (IJ + C7) - low
            z = np.cross(C7 - IJ, low - IJ)
            z /= np.linalg.norm(z, axis=1, keepdims=True)
            yn = y / np.linalg.norm(y, axis=1, keepdims=True)
            x = np.cross(yn, z)
            x /= np.linalg.norm(x, axis=1, keepdims=True)
            axes["sternum"] = np.stack([x, yn, np.cross(x, yn)], axis=2)
        if EL is not None and RS is not None and US is not None:
            axes["forearm"] = frame(E - US, RS - US)
        for seg, A in axes.items():
            G = calib_motions[seg].G                                   # (F, 3, 3) columns
            C = np.einsum("fji,fjk->fik", G, A)                        # G^T A per frame
            ok = np.isfinite(C).all(axis=(1, 2))
            if ok.any():
                out[seg] = angles_mod.mean_rotation(C[ok])
        return out

    # ------------------------------------------------------------------ trials
    def joint_positions(self, motions):
        return {j.name: joint_centre_positions(self.joints[j.name], motions[j.proximal],
                                               motions[j.distal]) for j in self.joint_defs}

    def reconstruct(self, markers, sequences="thesis", plane=None):
        """:class:`TrialKinematics` of one trial (F, N, 3)."""
        X = np.asarray(markers, float)
        motions = self.segment_motions(X)
        jp = self.joint_positions(motions)
        seqs = angles_mod.sequences(sequences)
        isb = sequences.lower() == "isb"
        relative, cols, names = {}, [], []
        prev = None
        for seq in seqs:
            seg = seq.segment
            Rp = motions[prev].R if prev else None
            relative[seg] = angles_mod.relative_rotations(Rp, motions[seg].R)
            O = angles_mod.orientation(
                seqs, Rp, motions[seg].R,
                align_prox=self.alignment.get(prev) if (isb and prev) else None,
                align_dist=self.alignment.get(seg) if isb else None)
            cols.append(angles_mod.decompose(O, seq))
            names += list(seq.names)
            prev = seg
        if plane is None:
            plane = best_plane([motions["humerus"].G, motions["forearm"].G])
        q = planar_angles(jp["shoulder"], jp["elbow"], jp["wrist"], plane)
        qd = np.gradient(q, 1.0 / self.rate, axis=0) if len(q) > 1 else np.zeros_like(q)
        recreated, resid, frac = {}, {}, {}
        for name, d in self.segments.items():
            rec = recreate_markers(d, motions[name])
            recreated[name] = rec
            obs = _columns(X, d.markers)
            err = np.linalg.norm(obs - rec, axis=2)
            with np.errstate(invalid="ignore"):
                resid[name] = {int(m): (float(np.sqrt(np.nanmean(err[:, i] ** 2)))
                                        if np.isfinite(err[:, i]).any() else float("nan"))
                               for i, m in enumerate(d.markers)}
            frac[name] = float(motions[name].defined.mean()) if len(X) else 0.0
        tk = TrialKinematics(motions=motions, joint_positions=jp, relative=relative,
                             angles=np.column_stack(cols), angle_names=names, plane=plane,
                             planar=q, planar_velocity=qd, recreated=recreated,
                             residual_rms=resid, defined_fraction=frac,
                             segment_markers={n: list(d.markers)
                                              for n, d in self.segments.items()})
        return tk

    def hand_marker(self, markers, kin, number=None):
        """Marker ``number``'s (default the protocol's hand marker, Table 5.2's 1) path with
        its gaps filled.

        Where the marker is hidden, its position follows the forearm (the hand held at the
        wrist angle of the gap's edges): the difference between the observed marker and its
        position carried rigidly by the forearm frame (calibration posture) is interpolated
        linearly across the gap and added to the forearm-carried position. Where the forearm
        is undefined as well, the path is interpolated linearly.
        """
        from ..trials import fill_gaps
        number = self.hand_number if number is None else int(number)
        X = np.asarray(markers, float)[:, number - 1].copy()
        if number != self.hand_number or self.hand_in_forearm is None or \
                "forearm" not in kin.motions:
            return fill_gaps(X)
        fm = kin.motions["forearm"]
        carried = fm.o + np.einsum("fji,j->fi", fm.R, self.hand_in_forearm)
        diff = fill_gaps(X - carried)
        filled = np.where(np.isfinite(X), X, carried + diff)
        return fill_gaps(filled)

    # ------------------------------------------------------------------ summary
    def to_dict(self, unit=1.0):
        """Summary (lengths in mm times ``unit``; 1e-3 gives metres)."""
        return {
            "segments": {n: {"markers": [int(m) for m in d.markers],
                             "calibration_frames": int(d.frames_used),
                             "local": {f"M{int(m)}": [float(x) * unit for x in d.local[i]]
                                       for i, m in enumerate(d.markers)}}
                         for n, d in self.segments.items()},
            "joint_centres": {n: jc.to_dict(unit) for n, jc in self.joints.items()},
            "segment_lengths": {n: float(v) * unit for n, v in self.lengths.items()},
            "calibration_check_max_distance_change": {n: float(v) * unit
                                                      for n, v in self.calibration_check.items()},
        }
