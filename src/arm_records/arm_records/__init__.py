"""The suite's record formats, owned in one place (issue 11): every topic name and message
type (:mod:`.topics`), the rosbags type store (:mod:`.typestore`), exact stamp arithmetic
(:mod:`.stamps`) and Float64MultiArray layouts (:mod:`.layout`). No ROS imports: arm_mocap,
arm_optimizer and arm_compare (cores and nodes) write and read through these."""
