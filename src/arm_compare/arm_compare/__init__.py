"""arm_compare: predicted arm motion against observed human trials (Seth 1999, section 5.8).

The core (every module but ``node/``) imports no ROS: it reads rosbag2 MCAP bags with
``rosbags``, computes the comparison in normalised time (sections 5.6.2-5.6.3), detects the
counter-movement (5.8.2), compares controls with EMG envelopes (5.8.3), draws the figures a
movement scientist expects (Figures 4.6-4.8, 5.22-5.29) and writes a report.

    from arm_compare import compare_bags
    result = compare_bags("pred_bag", ["trial_1", "trial_2"], "out")
    result.metrics["joints"]["q1"]["rms_error"], result.report_path
"""
from .errors import CompareError

__version__ = "0.1.0"

__all__ = ["CompareError", "compare_bags", "compare_motions", "__version__"]


def __getattr__(name):  # lazy: importing the package stays cheap (no matplotlib)
    if name in ("compare_bags", "compare_motions", "ComparisonResult"):
        from . import compare
        return getattr(compare, name)
    raise AttributeError(name)
