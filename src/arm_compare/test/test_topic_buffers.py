"""compare_node's topic mode, outside ROS: its bounded buffers, and the segmentation of
what a replay sends into trials (segmentation.TrialSegmenter), with the reorderings that
independent topics allow."""
import numpy as np

from arm_compare.node.compare_node import _Received
from arm_compare.segmentation import TrialSegmenter


class _Small(_Received):
    MAX_MESSAGES = 5
    MAX_SEGMENTS = 3


def test_buffers_keep_the_newest_and_drop_the_oldest():
    rx = _Small()
    for i in range(12):
        rx.raw.append(("/t", "std_msgs/msg/String", i, b""))
        rx.predicted("/pred").append((i, b""))
    assert [m[2] for m in rx.raw] == [7, 8, 9, 10, 11]
    assert [t for t, _ in rx.pred["/pred"]] == [7, 8, 9, 10, 11]
    seg = rx.trials
    t = 0
    for trial in range(5):
        for frame in range(9):
            t += 1
            seg.frame(t, frame, ("frame", trial, frame))
        seg.done(t, f"trial{trial}")
    # each trial's 9 frames cut to the newest 5; when a trial starts, the older ones keep
    # at most 5 frames in all: one full trial besides the one being received
    got = seg.trials()
    assert [tr.label for tr in got] == ["trial3", "trial4"]
    assert all([m[2] for _, m, _ in tr.frames] == [4, 5, 6, 7, 8] for tr in got)
    for trial in range(4):                # 2 frames each: the newest trials within 5
        for frame in range(2):
            t += 1
            seg.frame(t, frame, None)
        seg.done(t, f"short{trial}")
    assert [tr.label for tr in seg.trials()] == ["short1", "short2", "short3"]
    rx.clear()
    assert not rx.raw and not rx.pred and not rx.trials.trials()


def _replay(seed, trials=4, frames=(150, 90, 120, 60), skew=5):
    """Events of a replay of ``trials`` bags as compare_node may receive them: each topic
    in order, the topics shuffled against each other by up to ``skew`` frames (the done
    message overtaking the last frames, the session message coming after the first ones).
    Ground truth: the events themselves (trial k, frame j)."""
    rng = np.random.default_rng(seed)
    events, clock = [], 0
    for k in range(trials):
        clock += 1000
        events.append((clock, "session", f"summary {k}"))
        for j in range(frames[k]):
            clock += 10
            events.append((clock, "frame", (k, j)))
            events.append((clock + 1, "emg", (k, j)))
        events.append((clock + 2, "done", f"trial{k}"))
    # independent streams: delay each message of the non-angle topics by up to skew frames
    # either way, keeping each topic's own order
    out, last = [], {}
    for t, kind, what in events:
        if kind != "frame":
            t = max(t + int(rng.integers(-skew, skew + 1)) * 10, last.get(kind, 0) + 1)
            last[kind] = t
        out.append((t, kind, what))
    out.sort(key=lambda e: e[0])
    return out


def test_segmentation_is_what_was_replayed_whatever_the_topic_order():
    frames = (150, 90, 120, 60)
    for seed in range(20):
        seg = TrialSegmenter()
        for t, kind, what in _replay(seed, frames=frames):
            if kind == "frame":
                k, j = what
                seg.frame(t, 1_000_000_000 + j * 12_500_000, what)   # stamps restart per bag
            elif kind == "emg":
                seg.envelope(t, what)
            elif kind == "session":
                seg.session(t, what)
            else:
                seg.done(t, what)
        got = seg.trials()
        assert [len(tr.frames) for tr in got] == list(frames), seed
        assert [tr.label for tr in got] == [f"trial{k}" for k in range(4)], seed
        for k, tr in enumerate(got):
            assert [m for _, m, _ in tr.frames] == [(k, j) for j in range(frames[k])]
            assert [m for _, m in tr.emg] == [(k, j) for j in range(frames[k])], seed
            assert tr.session == f"summary {k}", seed


def test_segmentation_without_done_messages_or_envelopes():
    seg = TrialSegmenter()
    t = 0
    seg.session(0, "s")
    for k in range(3):                 # a looping replay: the same bag three times
        for j in range(10):
            t += 1
            seg.frame(t, j, (k, j))
    got = seg.trials()
    assert [len(tr.frames) for tr in got] == [10, 10, 10]
    assert all(tr.label is None and tr.session == "s" and tr.emg == [] for tr in got)
    assert seg.status() == [(10, 0, True, None)] * 3
    # fewer envelopes than frames: placed by receive time
    seg.envelope(12, "late")
    assert [len(tr.emg) for tr in seg.trials()] == [0, 1, 0]


def test_segmentation_of_a_node_working_through_a_backlog():
    """Receive times are processing times: a node with a queue may take every done message
    before the frames they follow (the CI failure of the live main job); labels still
    follow the replay order."""
    seg = TrialSegmenter()
    t = 0
    for k in range(5):
        t += 1
        seg.done(t, f"trial{k}")
    for k in range(5):
        seg.session(t, "s")
        for j in range(20 + k):
            t += 1
            seg.frame(t, j, (k, j))
            seg.envelope(t, (k, j))
    got = seg.trials()
    assert [tr.label for tr in got] == [f"trial{k}" for k in range(5)]
    assert [len(tr.frames) for tr in got] == [20, 21, 22, 23, 24]
    assert all([m for _, m in tr.emg] == [(k, j) for j in range(20 + k)]
               for k, tr in enumerate(got))


def test_segmentation_of_trials_on_one_session_clock():
    """arm_mocap puts a session's trials on one time base (each at least 1 s after the
    previous one ended, issue 10): stamps keep increasing from one trial to the next, and a
    jump of more than GAP_NS starts the next trial. A frame gap below it (a dropped
    message) does not."""
    from arm_compare.segmentation import GAP_NS

    seg = TrialSegmenter()
    t, first = 0, 1_000_000_000
    lengths = (40, 25, 30)
    for k, n in enumerate(lengths):
        t += 1
        seg.session(t, f"summary {k}")
        for j in range(n):
            if k == 0 and j == 20:
                continue                              # one message lost: a 25 ms gap
            t += 1
            seg.frame(t, first + j * 12_500_000, (k, j))
        first += (n - 1) * 12_500_000 + GAP_NS + 500_000_000   # the next, 1 s later
    got = seg.trials()
    assert [len(tr.frames) for tr in got] == [39, 25, 30]
    assert [tr.session for tr in got] == ["summary 0", "summary 1", "summary 2"]
