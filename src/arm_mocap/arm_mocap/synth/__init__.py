"""A synthetic subject and session in the thesis's protocol (chapter 5), with ground truth.

    from arm_mocap.synth import generate_session, write_session
    session = generate_session(seed=1)
    write_session(session, "session_dir")     # NDI files + trial_list.yaml + truth.json/.yaml
"""
from .session import SynthSession, SynthTrial, generate_session, truth_dict, write_session

__all__ = ["SynthSession", "SynthTrial", "generate_session", "truth_dict", "write_session"]
