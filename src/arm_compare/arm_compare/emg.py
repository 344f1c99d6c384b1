"""Controls against EMG envelopes (thesis sections 5.6.3 and 5.8.3).

The model's actuators (bio_arm: u1..u5, the activations of deltoid, biceps, brachioradialis,
triceps and teres major, section 2.2 / Figure 2.5) are compared with the subject's EMG
envelopes of the same muscles: the thesis sets the predicted controls (Figures 4.8, 4.11)
beside the anterior deltoid, biceps, brachioradialis, triceps and teres major activations of
tasks 1 and 7 (Figures 5.26-5.29) and finds they "bear no resemblance" (5.8.3).

EMG envelopes of the trials are clipped with the movement's start and end, normalised in time
and averaged on a common grid (section 5.6.3, which samples 1000 intervals and keeps regions
before and after the movement). Numbers per actuator: onset and peak timing (normalised time)
of the control and of the mean envelope and their differences, and the normalised
cross-correlation of the control with the envelope (:func:`sliding_correlation`: zero-lag
value = Pearson's r, the peak and its lag).
"""
from __future__ import annotations

import math
import re

import numpy as np

from .errors import CompareError

# bio_arm (src/arm_model/arm_model/models/bio_arm.yaml): muscles of edges 20..24 driven by u1..u5
BIO_ARM_MUSCLES = {"u1": "deltoid", "u2": "biceps", "u3": "brachioradialis",
                   "u4": "triceps", "u5": "teres_major"}

# When several channels match a model muscle: the qualifiers to prefer, in order. The model's
# single deltoid is a shoulder flexor, compared with the anterior deltoid in 5.8.3.
PREFERRED_QUALIFIERS = {"deltoid": ["anterior", "middle", "medial", "posterior"]}
ONSET_FRACTION = 0.25


def model_muscles(model="bio_arm"):
    """{actuator: muscle} of an arm_model model, read from its YAML (no derivation): the
    model file's ``emg_muscles`` (also through ``extends``), else the actuator edge's
    ``activation`` control and the ``muscles`` name of that edge."""
    try:
        from arm_model.model import read_model_file

        spec = read_model_file(model)       # with what it extends, as the loader reads it
        if spec.get("emg_muscles"):
            return {str(k): str(v) for k, v in spec["emg_muscles"].items()}
        muscles = {int(k): str(v) for k, v in (spec.get("muscles") or {}).items()}
        out = {}
        for name, act in (spec.get("actuators") or {}).items():
            edge = int(re.sub(r"\D", "", name) or -1)
            if isinstance(act, dict) and act.get("activation") and edge in muscles:
                out[str(act["activation"])] = muscles[edge]
        if out:
            return dict(sorted(out.items(), key=lambda kv: _natural(kv[0])))
    except Exception:  # noqa: BLE001 - arm_model absent or another layout: the thesis table
        pass
    if model == "bio_arm":
        return dict(BIO_ARM_MUSCLES)
    return {}


def _natural(s):
    return [int(x) if x.isdigit() else x for x in re.split(r"(\d+)", s)]


def _tokens(name):
    return [t for t in re.split(r"[^a-z0-9]+", str(name).lower()) if t]


def match_channel(muscle, channels):
    """The recorded channel for a model muscle, by name: every token of the muscle's name
    (``teres_major``) must begin a token of the channel's (``teres_major``, ``biceps`` in
    ``biceps_brachii``); among several, the preferred qualifier (deltoid: anterior first),
    then the fewest extra tokens. None when no channel matches."""
    mt = _tokens(muscle)
    if not mt:
        return None
    cands = []
    for ch in channels:
        ct = _tokens(ch)
        if all(any(c.startswith(m) or m.startswith(c) and len(c) >= 4 for c in ct) for m in mt):
            cands.append(ch)
    if not cands:
        return None
    prefs = PREFERRED_QUALIFIERS.get(mt[0], [])

    def rank(ch):
        ct = _tokens(ch)
        q = next((i for i, p in enumerate(prefs) if p in ct), len(prefs))
        return (q, len(ct) - len(mt), channels.index(ch))

    return sorted(cands, key=rank)[0]


def parse_mapping(spec):
    """A mapping override from ``{"u1": "deltoid_anterior"}``, ``["u1=deltoid_anterior"]`` or
    ``"u1=deltoid_anterior,u2=biceps_brachii"`` (``:`` works as ``=``; keys may be actuators
    or model muscle names). Empty gives {}."""
    if not spec:
        return {}
    if isinstance(spec, dict):
        return {str(k): str(v) for k, v in spec.items()}
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    out = {}
    for item in items:
        item = str(item).strip()
        if not item:
            continue
        m = re.match(r"^([^=:]+)[=:](.*)$", item)
        if not m:
            raise CompareError(f"mapping entry '{item}' is not ACTUATOR=CHANNEL")
        out[m.group(1).strip()] = m.group(2).strip()
    return out


def actuator_mapping(actuators, muscles, channels, override=None):
    """{actuator: channel or None} for the predicted controls ``actuators``.

    ``muscles``: {actuator: model muscle}; ``override``: {actuator or muscle: channel} (a
    channel "" or "none" leaves the actuator unmapped). An override naming a channel the
    trials did not record is an error; so is one naming an unknown actuator or muscle.
    """
    override = parse_mapping(override)
    by_muscle = {m: a for a, m in muscles.items()}
    fixed = {}
    for key, ch in override.items():
        act = key if key in actuators else by_muscle.get(key)
        if act is None or act not in actuators:
            raise CompareError(f"mapping names '{key}', which is neither a predicted control "
                               f"({', '.join(actuators)}) nor a model muscle "
                               f"({', '.join(muscles.values()) or 'none known'})")
        if ch.lower() in ("", "none", "-"):
            fixed[act] = None
            continue
        if ch not in channels:
            raise CompareError(f"mapping {key}={ch}: no EMG channel '{ch}' in the trials "
                               f"(channels: {', '.join(channels) or 'none'})")
        fixed[act] = ch
    out = {}
    for act in actuators:
        if act in fixed:
            out[act] = fixed[act]
        else:
            m = muscles.get(act)
            out[act] = match_channel(m, channels) if m else None
    return out


def onset_time(tau, y, fraction=ONSET_FRACTION):
    """First normalised time ``y`` reaches baseline + fraction (peak - baseline), baseline
    its minimum over ``tau`` (linear interpolation of the crossing); NaN if flat."""
    y = np.asarray(y, dtype=float)
    lo, hi = float(np.min(y)), float(np.max(y))
    if not hi > lo:
        return float("nan")
    thr = lo + fraction * (hi - lo)
    k = int(np.flatnonzero(y >= thr)[0])
    if k == 0:
        return float(tau[0])
    a, b = y[k - 1], y[k]
    f = (thr - a) / (b - a) if b != a else 1.0
    return float(tau[k - 1] + f * (tau[k] - tau[k - 1]))


def peak_time(tau, y):
    return float(tau[int(np.argmax(y))])


def normalised_xcorr(a, b, dtau, max_lag=0.5):
    """Normalised cross-correlation of ``a`` (control) with ``b`` (EMG envelope), both on one
    uniform grid of step ``dtau``: r(lag) = sum_n a0[n] b0[n - lag] / (|a0| |b0|) with the means
    removed (Matlab's xcorr 'coeff'). Returns (r at zero lag, peak r, lag of the peak in
    normalised time, + meaning the control comes later than the EMG), |lag| <= max_lag."""
    a = np.asarray(a, dtype=float) - np.mean(a)
    b = np.asarray(b, dtype=float) - np.mean(b)
    den = math.sqrt(float(a @ a) * float(b @ b))
    if not den > 0:
        return float("nan"), float("nan"), float("nan")
    full = np.correlate(a, b, mode="full") / den       # index k: lag k - (len(b) - 1)
    lags = np.arange(-(len(b) - 1), len(a))
    zero = float(full[len(b) - 1])
    ok = np.abs(lags * dtau) <= max_lag + 1e-12
    k = int(np.argmax(np.where(ok, full, -np.inf)))
    return zero, float(full[k]), float(lags[k] * dtau)


def sliding_correlation(u, tau, e_tau, e, max_lag=0.25):
    """Normalised cross-correlation of a control ``u`` on ``tau`` (0..1) with an EMG curve
    ``e`` on the wider uniform grid ``e_tau`` (same step, covering tau +/- max_lag): for each
    lag L, Pearson's r of u(tau) with e(tau - L), so the window slides over recorded EMG
    before and after the movement and nothing is padded. Returns (r at zero lag, peak r, its
    lag in normalised time; + : the control comes later than the EMG)."""
    u = np.asarray(u, dtype=float)
    d = float(tau[1] - tau[0])
    i0 = int(round((tau[0] - e_tau[0]) / d))
    n = len(u)
    u0 = u - u.mean()
    nu = math.sqrt(float(u0 @ u0))
    if not nu > 0:
        return float("nan"), float("nan"), float("nan")
    k_max = min(int(round(max_lag / d)), i0, len(e) - n - i0)
    best, best_lag, zero = -np.inf, float("nan"), float("nan")
    for k in range(-k_max, k_max + 1):
        seg = np.asarray(e[i0 - k:i0 - k + n], dtype=float)
        s0 = seg - seg.mean()
        ns = math.sqrt(float(s0 @ s0))
        r = float(u0 @ s0 / (nu * ns)) if ns > 0 else float("nan")
        if k == 0:
            zero = r
        if r > best:
            best, best_lag = r, k * d
    return zero, (best if np.isfinite(best) else float("nan")), best_lag


def envelope_curves(trials, channel, tau):
    """Each trial's envelope of ``channel`` on normalised time ``tau`` (may extend beyond
    [0, 1]: regions before and after the movement, as in section 5.6.3); trials without the
    channel are skipped. Returns (curves (k, P), trial names)."""
    curves, names = [], []
    for tr in trials:
        if tr.emg is None or channel not in tr.emg_channels:
            continue
        j = tr.emg_channels.index(channel)
        y = tr.emg[:, j]
        good = np.isfinite(y)
        if good.sum() < 2:
            continue
        tq = tr.start + tau * (tr.end - tr.start)
        curves.append(np.interp(tq, tr.emg_t[good], y[good]))
        names.append(tr.name)
    return np.asarray(curves), names


def compare_controls(tau, controls, control_names, muscles, trials, mapping_override=None,
                     onset_fraction=ONSET_FRACTION, emg_tau=None):
    """Per actuator: mapping, onset/peak timing and cross-correlation (section 5.8.3).

    ``controls`` (P, m) on the normalised grid ``tau`` (0..1, uniform). ``emg_tau``: the grid
    for the envelope band (default: tau extended by 25 % before and after). Returns
    (per-actuator dict, band dict {channel: (emg_tau, mean, sd, n)}, warnings).
    """
    channels = []
    for tr in trials:
        for c in tr.emg_channels:
            if c not in channels:
                channels.append(c)
    mapping = actuator_mapping(list(control_names), muscles, channels, mapping_override)
    if emg_tau is None:
        d = tau[1] - tau[0]
        n_pre = int(round(0.25 / d))
        emg_tau = np.concatenate([tau[0] - d * np.arange(n_pre, 0, -1), tau,
                                  tau[-1] + d * np.arange(1, n_pre + 1)])
    warnings, out, bands = [], {}, {}
    for j, act in enumerate(control_names):
        ch = mapping.get(act)
        u = controls[:, j]
        entry = {"muscle": muscles.get(act), "channel": ch,
                 "control_onset": onset_time(tau, u, onset_fraction),
                 "control_peak": peak_time(tau, u)}
        nan = float("nan")
        entry.update({"emg_onset": nan, "emg_onset_sd": nan, "emg_peak": nan,
                      "onset_difference": nan, "peak_difference": nan, "correlation": nan,
                      "xcorr_peak": nan, "xcorr_lag": nan, "trials": 0})
        if ch is None:
            warnings.append(f"{act} ({muscles.get(act, '?')}): no matching EMG channel "
                            f"(channels: {', '.join(channels) or 'none'})")
            out[act] = entry
            continue
        curves, names = envelope_curves(trials, ch, emg_tau)
        if len(curves) == 0:
            warnings.append(f"{act}: no trial has EMG channel {ch}")
            out[act] = entry
            continue
        mean = curves.mean(axis=0)
        sd = curves.std(axis=0, ddof=1) if len(curves) > 1 else np.zeros_like(mean)
        bands[ch] = (emg_tau, mean, sd, len(curves))
        onsets = [onset_time(emg_tau, c, onset_fraction) for c in curves]
        e_on = onset_time(emg_tau, mean, onset_fraction)
        e_pk = peak_time(emg_tau, mean)
        r0, rpk, lag = sliding_correlation(u, tau, emg_tau, mean)
        entry.update({
            "emg_onset": e_on,
            "emg_onset_sd": float(np.nanstd(onsets, ddof=1)) if len(onsets) > 1 else 0.0,
            "emg_peak": e_pk,
            "onset_difference": entry["control_onset"] - e_on,
            "peak_difference": entry["control_peak"] - e_pk,
            "correlation": r0, "xcorr_peak": rpk, "xcorr_lag": lag,
            "trials": len(curves)})
        out[act] = entry
    return out, bands, warnings
