"""EMG envelopes (section 5.4.3), alignment with the marker frames, movement detection,
clipping, time normalisation and task statistics (sections 5.6.2-5.6.3)."""
import numpy as np
import pytest
from scipy.signal import butter, filtfilt

from arm_mocap.emg import envelope, frame_blocks, samples_per_frame
from arm_mocap.io import read_ndi
from arm_mocap.protocol import EMG_CHANNELS
from arm_mocap.trials import detect_movement, task_statistics, time_normalise

from mocap_testutil import processed, session, written_session


def test_mocap_emg_envelope_equals_a_scipy_filtfilt_reference():
    """The pipeline's envelopes of a session (read back from its ODAU files) equal
    filtfilt(butter(2, 10 Hz)) of |raw - background mean| within 1e-9."""
    d = written_session(1)
    res = processed(1)
    bg = read_ndi(d / "o#001.0mg").analog
    offset = bg.mean(axis=0)
    b, a = butter(2, 10.0 / (2400.0 / 2.0))
    checked = 0
    for tr in res.trials[:6] + res.trials[-2:]:
        raw = read_ndi(tr.emg_source).analog
        ref = filtfilt(b, a, np.abs(raw - offset), axis=0)
        assert tr.emg_envelope.shape == ref.shape == (tr.n_frames * 30, 8)
        np.testing.assert_allclose(tr.emg_envelope, ref, rtol=0, atol=1e-9)
        checked += 1
    assert checked == 8
    np.testing.assert_allclose(res.emg_offset, offset, atol=1e-12)


def test_mocap_emg_envelope_follows_the_activation():
    """The envelope tracks the synthetic muscle activation (the carrier's randomness leaves
    ~20 % fluctuation, so single channels with little modulation correlate less)."""
    s = session(1)
    res = processed(1)
    rs = []
    for syn in s.task_trials[:12]:
        tr = next(t for t in res.trials if t.number == syn.number and t.kind == "task")
        env = tr.emg_envelope[::30]                         # at the marker frames
        for c in range(8):
            act = syn.activation[:, c]
            if np.ptp(act) < 0.1:
                continue
            r = np.corrcoef(env[:, c], act)[0, 1]
            assert r > 0.5, (syn.name, EMG_CHANNELS[c], r)
            rs.append(r)
    assert len(rs) > 20 and np.mean(rs) > 0.85, np.mean(rs)


def test_mocap_emg_alignment_2400_is_30_x_80():
    assert samples_per_frame(2400.0, 80.0) == 30
    assert samples_per_frame(2000.0, 100.0) == 20
    with pytest.raises(ValueError, match="not an integer multiple"):
        samples_per_frame(2000.0, 70.0)
    x = np.arange(95 * 2, dtype=float).reshape(95, 2)
    blocks = frame_blocks(x, 30, 4)
    assert blocks.shape == (4, 30, 2)
    np.testing.assert_array_equal(blocks[1, 0], x[30])              # frame k <- sample 30 k
    assert np.isnan(blocks[3, 5:]).all() and np.isfinite(blocks[3, :5]).all()
    with pytest.raises(ValueError, match="channels expected"):
        envelope(np.zeros((100, 3)), 2400.0, offset=np.zeros(2))


def _minimum_jerk_path(n=200, rate=80.0, t0=0.6, T=1.1, length=500.0):
    t = np.arange(n) / rate
    tau = np.clip((t - t0) / T, 0, 1)
    s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    return np.column_stack([length * s, 0 * s, 0 * s])


def test_mocap_movement_detection_thresholds_and_runs():
    rate = 80.0
    p = _minimum_jerk_path(rate=rate)
    mv = detect_movement(p, rate, fraction=0.05)
    # analytic: speed = L/T * 30 tau^2 (1 - tau)^2; peak 1.875 L/T; 5 % crossings
    tau = np.linspace(0, 1, 100001)
    sp = 30 * tau ** 2 * (1 - tau) ** 2
    lo = tau[np.argmax(sp > 0.05 * 1.875)]
    hi = tau[len(tau) - 1 - np.argmax(sp[::-1] > 0.05 * 1.875)]
    assert abs(mv.start - (0.6 + lo * 1.1) * rate) <= 1.5
    assert abs(mv.end - (0.6 + hi * 1.1) * rate) <= 1.5
    assert mv.complete and mv.performance_time == pytest.approx((mv.end - mv.start) / rate)
    # a blip of five frames above threshold is no movement start ("more than five frames")
    q = np.zeros((200, 3))
    q[50:55, 0] = np.linspace(0, 40, 5)
    q[55:, 0] = 40
    assert detect_movement(q, rate, threshold=200.0, cutoff=39.0) is None \
        or detect_movement(q, rate, threshold=200.0, cutoff=39.0).start > 55
    assert detect_movement(np.zeros((100, 3)) + 5.0, rate, threshold=10.0) is None
    with pytest.raises(ValueError, match="never visible"):
        detect_movement(np.full((50, 3), np.nan), rate)
    for bad in (np.nan, 0.0, 1.0, -0.5):
        with pytest.raises(ValueError, match="threshold fraction must be between 0 and 1"):
            detect_movement(p, rate, fraction=bad)
    with pytest.raises(ValueError, match="threshold must be a positive speed"):
        detect_movement(p, rate, threshold=np.nan)


def test_mocap_time_normalisation_and_task_statistics():
    x = np.arange(100, dtype=float)[:, None] * np.array([1.0, 2.0])
    y = time_normalise(x, 20, 60, samples=5)
    np.testing.assert_allclose(y[:, 0], [20, 30, 40, 50, 60])
    emg = np.arange(100 * 30, dtype=float)[:, None]
    z = time_normalise(emg, 20, 60, samples=3, per_frame=30)
    np.testing.assert_allclose(z[:, 0], [600, 1200, 1800])

    class M:
        def __init__(self, a, b):
            self.start, self.end, self.rate = a, b, 80.0
            self.performance_time = (b - a) / 80.0
    items = [{"name": f"t{i}", "movement": M(10, 50 + 10 * i),
              "curves": {"ramp": (np.linspace(0, 1, 100)[:, None] * (1 + i), 1, ["a"])}}
             for i in range(3)]
    st = task_statistics(1, items, samples={"ramp": 11})
    curves = np.stack([time_normalise(it["curves"]["ramp"][0], it["movement"].start,
                                      it["movement"].end, 11) for it in items])
    np.testing.assert_allclose(st.curves["ramp"]["mean"], curves.mean(0))
    np.testing.assert_allclose(st.curves["ramp"]["sd"], curves.std(0, ddof=1))
    assert st.mean_performance_time == pytest.approx(np.mean([0.5, 0.625, 0.75]))
    assert st.trials == ["t0", "t1", "t2"] and st.labels["ramp"] == ["a"]


def test_mocap_session_task_statistics():
    res = processed(1)
    s = session(1)
    assert sorted(res.task_stats) == list(range(1, 10))
    for task, st in res.task_stats.items():
        assert len(st.trials) == 5
        # truth: the generator's 5 %-of-peak span of the true wrist centre; the detector's
        # runs of more than five frames end before a small late bump of the true speed
        # (test_mocap_reconstruction), which shortens a trial by up to 6 frames
        truth = [t.timing.performance_time for t in s.task_trials if t.task == task]
        assert abs(st.mean_performance_time - np.mean(truth)) < 4.0 / 80.0
        assert st.curves["emg_envelope"]["mean"].shape == (1000, 8)      # section 5.6.3
        assert st.curves["planar_angles"]["mean"].shape == (101, 2)
        assert st.curves["joint_angles"]["sd"].shape == (101, 15)
        assert (st.curves["planar_angles"]["sd"] >= 0).all()
    # the fast diagonal reach (task 4) is faster than the diagonal reach (task 3)
    assert res.task_stats[4].mean_performance_time < 0.8 * res.task_stats[3].mean_performance_time


def test_mocap_analog_of_any_rate_aligns_with_the_marker_frames():
    """Issue 10: another lab's analog rate need not be 30 x the marker rate, nor above it.
    An integer multiple keeps the samples; any other rate is resampled (band-limited) up to
    ceil(rate / marker rate) samples per frame."""
    from scipy.signal import resample_poly

    from arm_mocap.emg import align_to_frames, envelope

    rng = np.random.default_rng(3)
    x = rng.standard_normal((2400, 2))
    same, per, rate, frm = align_to_frames(x, 2400.0, 80.0, 80)
    assert (per, rate, frm) == (30, 2400.0, None) and same is not None
    np.testing.assert_array_equal(same, x)
    # a 5 Hz sinusoid recorded at 1000 Hz comes back at 1040 Hz (13 per frame) on its curve
    t = np.arange(1000) / 1000.0
    sine = np.column_stack([np.sin(2 * np.pi * 5 * t), np.cos(2 * np.pi * 3 * t)])
    y, per, rate, frm = align_to_frames(sine, 1000.0, 80.0, 81)     # one frame past its end
    assert (per, rate, frm, y.shape) == (13, 1040.0, 1000.0, (1053, 2))
    tn = np.arange(1053) / 1040.0
    good = np.isfinite(y).all(axis=1)
    assert good[:1040].all() and not good[1040:].any()     # past the recording: NaN
    mid = good & (tn > 0.05) & (tn < 0.9)
    truth = np.column_stack([np.sin(2 * np.pi * 5 * tn), np.cos(2 * np.pi * 3 * tn)])
    assert np.abs(y[mid] - truth[mid]).max() < 1e-3
    # below the marker rate: one sample per frame, at the frames
    y, per, rate, _ = align_to_frames(sine[::20], 50.0, 80.0, 80)
    assert (per, rate) == (1, 80.0)
    # a real (synthetic) EMG recorded at 1000 Hz: its envelope after alignment matches the
    # envelope of the same muscle activity recorded at 2400 Hz (the generator's signal)
    s = session(1)
    trial = s.task_trials[0]
    raw = trial.emg
    at1000 = resample_poly(raw, 5, 12, axis=0)                 # what a 1000 Hz ODAU records
    y, per, rate, _ = align_to_frames(at1000, 1000.0, 80.0, trial.n_frames)
    good = np.isfinite(y).all(axis=1)
    env = envelope(y[good], rate)
    ref = envelope(raw, 2400.0)
    tt = np.arange(good.sum()) / rate
    ref_at = np.column_stack([np.interp(tt, np.arange(len(ref)) / 2400.0, ref[:, c])
                              for c in range(ref.shape[1])])
    err = np.abs(env - ref_at)[50:-50].max(axis=0) / ref.max(axis=0)
    assert err.max() < 0.12, err          # linear interpolation instead: 20-60 % of the peak
