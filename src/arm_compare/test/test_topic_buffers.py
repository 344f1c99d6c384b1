"""compare_node's topic buffers are bounded (a player looping for hours must not exhaust
the node's memory): the newest messages, trials and frames are kept."""
from arm_compare.node.compare_node import _Received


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
    for trial in range(5):
        rx._new_segment = True
        seg = rx.segment()
        seg["label"] = trial
        for frame in range(9):
            seg["angles"].append((frame, None, float(frame)))
    # each trial's 9 frames cut to the newest 5; when a trial starts, the older ones keep
    # at most 5 frames in all: one full trial besides the one being received
    assert [s["label"] for s in rx.segments] == [3, 4]
    assert all([f for f, _, _ in s["angles"]] == [4, 5, 6, 7, 8] for s in rx.segments)
    for trial in range(4):                # 2 frames each: the newest trials within 5
        rx._new_segment = True
        seg = rx.segment()
        seg["label"] = 10 + trial
        seg["angles"].extend([(0, None, 0.0), (1, None, 1.0)])
    assert [s["label"] for s in rx.segments] == [11, 12, 13]
    assert len(rx.segments) <= _Small.MAX_SEGMENTS
    rx.clear()
    assert not rx.raw and not rx.pred and not rx.segments
