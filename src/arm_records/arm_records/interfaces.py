"""The definition of arm_interfaces/msg/MotionComparison, for rosbags (no ROS needed to write
it into a bag). arm_records/test/test_records.py checks it equals
src/arm_interfaces/msg/MotionComparison.msg (the definition the ROS nodes are built from)."""

from .topics import MOTION_COMPARISON as MOTION_COMPARISON_TYPE  # noqa: F401

MOTION_COMPARISON_MSG = """\
# A predicted motion compared with observed trials of the same task (thesis section 5.8).
# Kinematics in normalised time (0 = movement start, 1 = end) on a common grid; per-joint
# arrays follow joint_names; per-actuator arrays follow actuators. Angles in rad, times in s
# unless named "normalised". NaN where a number cannot be computed (e.g. no EMG).
std_msgs/Header header
string predicted_source            # bag path, or the topic in topic mode
string[] observed_sources
string problem                     # the optimizer's problem name (bio_reach, bio_lift, ...)
uint32 task                        # thesis task number (5.2.4): 1 vertical reach, 7 vertical lift
string task_name
uint32 trials                      # observed trials compared
uint32 grid_points

# Angle trajectories (Figures 5.23, 5.25): prediction against the observed mean +/- 1 SD
string[] joint_names
float64[] rms_error                # rad
float64[] max_error                # rad, largest |prediction - observed mean|
float64[] max_error_time           # normalised time of max_error
float64[] mean_error               # rad, mean of prediction - observed mean (bias)
float64[] correlation              # Pearson, prediction vs observed mean
float64[] fraction_in_band         # fraction of the grid inside observed mean +/- 1 SD

# Performance time (5.8.2)
float64 predicted_time             # s
float64 observed_time_mean         # s
float64 observed_time_sd           # s
float64 time_ratio                 # predicted / observed mean

# Counter-movement: initial shoulder extension (q1 below its start) before flexion (5.8.2)
bool predicted_counter_movement
float64 predicted_cm_amplitude     # rad
float64 predicted_cm_time          # normalised time of the deepest extension
bool observed_counter_movement     # detected in the majority of trials
float64 observed_cm_amplitude      # rad, mean over the trials
float64 observed_cm_amplitude_sd
float64 observed_cm_time           # normalised, mean over the trials
float64 observed_cm_time_sd

# Controls against EMG envelopes (5.8.3), one entry per mapped actuator
string[] actuators                 # u1 ...
string[] muscles                   # model muscle driven by the actuator (deltoid ...)
string[] emg_channels              # recorded channel it is compared with
float64[] emg_correlation          # normalised cross-correlation at zero lag
float64[] emg_xcorr_peak           # largest normalised cross-correlation
float64[] emg_xcorr_lag            # normalised time of that peak (+: control later than EMG)
float64[] onset_difference         # normalised time, predicted - observed onset
float64[] peak_difference          # normalised time, predicted - observed peak

string metrics_json                # every number, as JSON (arm_compare.compare_bags metrics)
string report_path                 # report.md
string bag_path                    # MCAP bag with both motions as MarkerArray and /tf
string[] warnings
"""
