"""Shared data of the arm_mocap unit tests: the shared real recordings and synthetic
sessions (generated once per test process)."""
import functools
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]          # the repository
DATA = (ROOT / ".." / "shared" / "data").resolve()  # ../shared/data relative to the repo root
OPTOTRAK = DATA / "optotrak"
C3D = DATA / "c3d"
SEEDS = (1, 2, 3)


@functools.lru_cache(maxsize=None)
def session(seed):
    from arm_mocap.synth import generate_session
    return generate_session(seed)


@functools.lru_cache(maxsize=None)
def model(seed):
    from arm_mocap.reconstruction import KinematicModel
    s = session(seed)
    cal = s.trials[0]
    end = s.trials[-1]
    return KinematicModel.build(cal.observed, [t.observed for t in s.trials[1:]],
                                end_calibration=end.observed, rate=s.rate)


_TMP = []


def _tmp():
    if not _TMP:
        import atexit
        import shutil
        import tempfile
        d = tempfile.mkdtemp(prefix="arm_mocap_test_")
        atexit.register(shutil.rmtree, d, True)
        _TMP.append(Path(d))
    return _TMP[0]


@functools.lru_cache(maxsize=None)
def written_session(seed):
    """The session of ``seed`` written as NDI files (a temporary directory, removed at exit)."""
    from arm_mocap.synth import write_session
    d = _tmp() / f"session_{seed}"
    write_session(session(seed), d)
    return d


@functools.lru_cache(maxsize=None)
def processed(seed):
    """process_session() of the written session of ``seed``."""
    from arm_mocap.session import process_session
    return process_session(written_session(seed))


@functools.lru_cache(maxsize=None)
def converted(seed):
    """(summary, bag paths, output dir) of converting the written session of ``seed``."""
    from arm_mocap.convert import convert
    out = _tmp() / f"bags_{seed}"
    summary, bags = convert([written_session(seed)], out)
    return summary, bags, out
