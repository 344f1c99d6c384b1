"""Synthetic EMG of the eight muscles of section 5.4.1, at 2400 Hz, whose envelopes follow
the motion.

Each muscle's activation is the part of the joint moment it can deliver: the moments that
the shoulder and the elbow must supply to hold and accelerate the arm (segment masses, a
5 kg load in tasks 7-9, gravity), split into flexion / abduction / horizontal adduction at
the shoulder and flexion at the elbow, normalised, plus a floor; it leads the motion by an
electromechanical delay. The raw signal is that activation times band-limited (20-450 Hz)
Gaussian noise with a channel gain, plus the amplifier's DC offset, background noise and
60 Hz mains (section 5.4.3), in volts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfilt

from ..protocol import EMG_CHANNELS, EMG_PER_FRAME

G_MM = np.array([0.0, -9810.0, 0.0])      # mm/s^2
DELAY = 0.06                               # s, electromechanical delay
FLOOR = 0.03


@dataclass
class Amplifier:
    """Per-channel amplifier: DC offset (V), gain (V at full activation), mains pick-up (V)."""
    offset: np.ndarray
    gain: np.ndarray
    hum: np.ndarray
    hum_phase: np.ndarray
    noise: float = 0.004

    def to_dict(self):
        return {"channels": list(EMG_CHANNELS), "offset_V": self.offset.tolist(),
                "gain_V": self.gain.tolist(), "mains_V": self.hum.tolist(),
                "background_noise_V": self.noise}


def make_amplifier(rng):
    n = len(EMG_CHANNELS)
    return Amplifier(offset=rng.uniform(-0.05, 0.05, n), gain=rng.uniform(0.4, 1.2, n),
                     hum=rng.uniform(0.0005, 0.002, n), hum_phase=rng.uniform(0, 2 * np.pi, n))


def activations(pose, subject, rate, load_kg=0.0):
    """(F, 8) activations in [FLOOR, 1] from the trial's kinematics (order of EMG_CHANNELS)."""
    G, o = pose.G, pose.o
    L = subject.lengths
    coms = {
        "humerus": (2.0, o["humerus"] + 0.44 * (o["forearm"] - o["humerus"])),
        "forearm": (1.2, o["forearm"] + 0.43 * (o["hand"] - o["forearm"])),
        "hand": (0.45 + load_kg, o["hand"] + G["hand"] @ np.array([0.0, -0.5 * L["hand"], 0.0])),
    }
    dt = 1.0 / rate

    def moment(about, parts):
        tau = np.zeros_like(about)
        for name in parts:
            m, r = coms[name]
            a = np.gradient(np.gradient(r, dt, axis=0), dt, axis=0)
            tau += np.cross(r - about, m * (a - G_MM))
        return tau * 1e-6      # kg mm^2/s^2 -> N m

    tau_s = moment(pose.joints["shoulder"], ["humerus", "forearm", "hand"])
    tau_e = moment(pose.joints["elbow"], ["forearm", "hand"])
    flex = tau_s[:, 2] / 50.0          # about +Z: raises the arm forward
    abd = -tau_s[:, 0] / 50.0          # about -X: raises the arm sideways
    hadd = tau_s[:, 1] / 50.0          # about +Y: swings a raised arm forward / across
    e = np.einsum("fi,fi->f", tau_e, G["humerus"][:, :, 2]) / 25.0   # elbow flexion
    pos = lambda x: np.maximum(x, 0.0)  # noqa: E731
    act = np.stack([
        0.6 * pos(-flex) + 0.6 * pos(-abd),                 # teres major
        pos(flex) + 0.3 * pos(abd) + 0.3 * pos(hadd),       # deltoid anterior
        pos(abd) + 0.2 * pos(flex),                         # deltoid middle
        pos(-flex) + 0.5 * pos(-hadd) + 0.2 * pos(abd),     # deltoid posterior
        pos(hadd) + 0.3 * pos(-abd),                        # pectoralis major
        pos(e),                                             # biceps brachii
        pos(-e) + 0.15 * pos(e),                            # triceps brachii
        0.7 * pos(e),                                       # brachioradialis
    ], axis=-1)
    act = np.clip(FLOOR + act, FLOOR, 1.0)
    # the muscles lead the motion
    t = np.arange(act.shape[0]) * dt
    return np.stack([np.interp(t + DELAY, t, act[:, k]) for k in range(act.shape[1])], -1)


def raw_emg(act, amp: Amplifier, rng, rate):
    """(F * 30, 8) raw EMG (V) at 30 x ``rate`` for (F, 8) activations at ``rate``."""
    F, C = act.shape
    fs = rate * EMG_PER_FRAME
    n = F * EMG_PER_FRAME
    t_emg = np.arange(n) / fs
    t_mk = np.arange(F) / rate
    a = np.stack([np.interp(t_emg, t_mk, act[:, c]) for c in range(C)], -1)
    sos = butter(4, [20.0, 450.0], btype="bandpass", fs=fs, output="sos")
    carrier = sosfilt(sos, rng.normal(0.0, 1.0, (n + 600, C)), axis=0)[600:]
    carrier /= carrier.std(axis=0, keepdims=True)
    hum = amp.hum * np.sin(2 * np.pi * 60.0 * t_emg[:, None] + amp.hum_phase)
    return (amp.offset + amp.gain * a * carrier + hum
            + rng.normal(0.0, amp.noise, (n, C)))


def background_emg(amp: Amplifier, rng, rate, frames):
    """The background recording (``o#NNN.0mg``): offset, noise and mains only."""
    return raw_emg(np.zeros((frames, len(amp.offset))), amp, rng, rate)
