"""Observed trials from what arrives on the replay topics (compare_node's topic mode).

A replay (mocap_player, or any other publisher) sends, per trial bag, the session summary
(/mocap/session, String), one JointState per marker frame (/mocap/planar_angles, header
stamps increasing within the trial), one EMG envelope per frame (/mocap/emg/envelope), and,
at its end, the bag's name on /mocap_player/done. Each topic is delivered in order, but
the topics are independent streams: a done message can overtake its trial's last frames,
a session message the first ones. :class:`TrialSegmenter` therefore cuts trials on one
stream only and places the others by what cannot be reordered:

- trials: the angle stream, cut where the header stamp does not increase (a new replay
  pass) or jumps ahead by more than :data:`GAP_NS` (the next trial on the session's clock:
  arm_mocap starts each trial at least 1 s after the previous one ended, while frames are
  1/80 s apart);
- EMG: when every trial's frames got one envelope message each (the envelope count equals
  the frame count in all), the envelope stream is split by the trials' frame counts (the
  k-th envelope of a trial is its frame k); otherwise each envelope goes to the trial whose
  frames were being received then (receive times);
- done messages label the trials in order (the k-th done message the k-th trial): a
  player sends one after each bag, and receive times cannot place it, since a node with a
  backlog takes its topics' messages in whatever order its executor picks;
- a trial's session summary is the latest one received before its last frame (the first
  one when none came before).

Bounded (a player looping for hours must not exhaust memory): at most ``max_trials``
trials and ``max_frames`` frames in all; when a trial starts, the oldest are dropped until
the others hold at most ``max_frames`` frames; one trial keeps its newest ``max_frames``.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field


SKEW_NS = 100_000_000     # an envelope may arrive up to 0.1 s before its trial's first frame
GAP_NS = 500_000_000      # a stamp this far past the previous frame's starts another trial


@dataclass
class ReceivedTrial:
    """One trial as received: frames (receive ns, JointState, stamp ns), envelopes (receive
    ns, message), its session summary text and its done label (None if not given)."""
    frames: list = field(default_factory=list)
    emg: list = field(default_factory=list)
    session: str | None = None
    label: str | None = None


class TrialSegmenter:
    """See the module docstring. Feed it with :meth:`frame`, :meth:`envelope`,
    :meth:`session` and :meth:`done` as messages arrive (receive times in ns); read the
    trials with :meth:`trials`."""

    def __init__(self, max_frames=200_000, max_trials=1000):
        self.max_frames, self.max_trials = int(max_frames), int(max_trials)
        self.clear()

    def clear(self):
        self._owed = 0              # done messages still to come for trials dropped
        self._trials = deque()      # {"frames": deque, "label": str|None}
        self._emg = deque()         # (t_recv, msg)
        self._sessions = deque()    # (t_recv, text)
        self._dones = deque()       # (t_recv, label), not yet placed

    # ---- input ------------------------------------------------------------------------
    def frame(self, t_recv, stamp_ns, msg):
        cur = self._trials[-1] if self._trials else None
        if cur is None or not 0 < stamp_ns - cur["frames"][-1][2] <= GAP_NS:
            self._start()
            cur = self._trials[-1]
        cur["frames"].append((int(t_recv), msg, int(stamp_ns)))

    def envelope(self, t_recv, msg):
        self._emg.append((int(t_recv), msg))
        while len(self._emg) > self.max_frames:
            self._emg.popleft()

    def session(self, t_recv, text):
        self._sessions.append((int(t_recv), text))
        while len(self._sessions) > self.max_trials + 1:
            self._sessions.popleft()

    def done(self, t_recv, label):
        if self._owed:                   # the done message of a trial already dropped
            self._owed -= 1
            return
        self._dones.append((int(t_recv), str(label)))
        while len(self._dones) > self.max_trials:
            self._dones.popleft()

    def _start(self):
        frames = sum(len(t["frames"]) for t in self._trials)
        while self._trials and (frames > self.max_frames
                                or len(self._trials) >= self.max_trials):
            old = self._trials.popleft()
            frames -= len(old["frames"])
            for _ in range(min(len(old["frames"]), len(self._emg))):
                self._emg.popleft()              # its envelopes: the oldest ones
            if self._dones:
                self._dones.popleft()            # its label
            else:
                self._owed += 1
        self._trials.append({"frames": deque(maxlen=self.max_frames)})

    # ---- output -----------------------------------------------------------------------
    def trials(self):
        """The trials received so far (:class:`ReceivedTrial`), oldest first."""
        out = [ReceivedTrial(frames=list(t["frames"])) for t in self._trials if t["frames"]]
        if not out:
            return out
        starts = [t.frames[0][0] for t in out]
        for trial, (_, label) in zip(out, self._dones):    # in order
            trial.label = label
        for trial in out:
            end = trial.frames[-1][0]
            before = [text for t, text in self._sessions if t <= end]
            trial.session = before[-1] if before else (
                self._sessions[0][1] if self._sessions else None)
        emg = list(self._emg)
        counts = [len(t.frames) for t in out]
        if emg and len(emg) == sum(counts):
            k = 0
            for trial, n in zip(out, counts):
                trial.emg = emg[k:k + n]
                k += n
        else:
            bounds = starts[1:] + [float("inf")]
            i = 0
            for t_recv, msg in emg:
                while i < len(out) - 1 and t_recv >= bounds[i]:
                    i += 1
                if t_recv >= starts[0] - SKEW_NS:    # not of a trial dropped earlier
                    out[i].emg.append((t_recv, msg))
        return out

    def status(self):
        """(frames, envelopes, has a session, label) per trial, for ~/topics_status."""
        return [(len(t.frames), len(t.emg), t.session is not None, t.label)
                for t in self.trials()]
