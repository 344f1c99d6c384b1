"""EMG activation signals (section 5.4.3) and their alignment with the marker frames.

1. the background offset is removed: the per-channel mean of the background recording
   (``o#NNN.0mg``), or of the trial itself when there is none;
2. full-wave rectification (the absolute value of every sample);
3. a second-order Butterworth low-pass at 10 Hz run forward and backward (scipy
   ``butter(2, 10 / (fs / 2))`` + ``filtfilt`` with its default odd padding): zero phase,
   as the thesis's "bidirectional" filter.

Alignment (section 5.4.2): the analog rate is an integer multiple of the marker rate
(2400 Hz = 30 x 80 Hz); EMG sample ``30 k + s`` (s = 0..29) belongs to marker frame ``k``,
i.e. the block that starts at the frame's instant k / 80 s. Another lab's analog rate need not
be a multiple, nor above the marker rate: :func:`align_to_frames` then resamples it,
band-limited, up to ``ceil(analog / marker rate)`` samples per frame (always up, so nothing
aliases), the first analog sample at the first frame's instant.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.signal import butter, filtfilt

CUTOFF_HZ = 10.0
ORDER = 2


def background_offset(background):
    """Per-channel offset (C,) of a background recording (N, C)."""
    b = np.asarray(background, float)
    if b.ndim != 2 or b.shape[0] == 0:
        raise ValueError(f"background EMG must be (samples, channels), got {b.shape}")
    return np.nanmean(b, axis=0)


def envelope(raw, rate, offset=None, cutoff=CUTOFF_HZ, order=ORDER):
    """Linear envelope (N, C) of raw EMG (N, C) at ``rate`` Hz (steps 1-3 above)."""
    x = np.asarray(raw, float)
    if x.ndim == 1:
        x = x[:, None]
    off = np.nanmean(x, axis=0) if offset is None else np.asarray(offset, float)
    if off.shape != (x.shape[1],):
        raise ValueError(f"offset has shape {off.shape}, {x.shape[1]} channels expected")
    if not 0 < cutoff < rate / 2:
        raise ValueError(f"cut-off {cutoff} Hz must be between 0 and half the rate {rate} Hz")
    rect = np.abs(x - off)
    b, a = butter(order, cutoff / (rate / 2.0))
    if rect.shape[0] <= 3 * max(len(a), len(b)):
        raise ValueError(f"{rect.shape[0]} samples are too few to filter")
    return filtfilt(b, a, rect, axis=0)


def samples_per_frame(analog_rate, marker_rate):
    """The integer ratio analog / marker rate (30 for 2400 / 80), or raise."""
    r = float(analog_rate) / float(marker_rate)
    k = int(round(r))
    if k < 1 or abs(r - k) > 1e-6:
        raise ValueError(f"analog rate {analog_rate} Hz is not an integer multiple of the marker "
                         f"rate {marker_rate} Hz")
    return k


def align_to_frames(raw, analog_rate, marker_rate, n_frames):
    """The analog samples of ``n_frames`` marker frames: ``(samples (n_frames * per, C),
    per, rate, resampled_from)``. An integer multiple keeps the samples as recorded
    (``resampled_from`` None). Any other rate is resampled up to ``per = ceil(analog_rate /
    marker_rate)`` samples per frame at ``rate = per * marker_rate``, band-limited (scipy's
    polyphase ``resample_poly`` at the ratio rate / analog_rate, as a fraction; linear
    interpolation would lower a broadband EMG's rectified amplitude by up to a third),
    sample j at j / rate from the first analog sample; ``resampled_from`` the recorded rate.
    Frames past the recording's end are NaN."""
    from fractions import Fraction

    from scipy.signal import resample_poly

    x = np.asarray(raw, float)
    try:
        per = samples_per_frame(analog_rate, marker_rate)
        return x, per, float(analog_rate), None
    except ValueError:
        pass
    if not (analog_rate > 0 and marker_rate > 0):
        raise ValueError(f"rates must be positive, got analog {analog_rate} Hz and marker "
                         f"{marker_rate} Hz")
    per = max(1, math.ceil(float(analog_rate) / float(marker_rate) - 1e-9))
    rate = per * float(marker_rate)
    ratio = Fraction(rate / float(analog_rate)).limit_denominator(10000)
    n = n_frames * per
    out = np.full((n, x.shape[1]), np.nan)
    if x.shape[0]:
        y = resample_poly(x, ratio.numerator, ratio.denominator, axis=0)
        m = min(n, y.shape[0], int(np.floor(x.shape[0] * rate / analog_rate + 1e-9)))
        out[:m] = y[:m]
    return out, per, rate, float(analog_rate)


def frame_blocks(x, per_frame, n_frames):
    """(n_frames, per_frame, C) blocks of (N, C) samples; NaN where the recording is short."""
    x = np.asarray(x, float)
    out = np.full((n_frames * per_frame, x.shape[1]), np.nan)
    n = min(x.shape[0], out.shape[0])
    out[:n] = x[:n]
    return out.reshape(n_frames, per_frame, x.shape[1])
