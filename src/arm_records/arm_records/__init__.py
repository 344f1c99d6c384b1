"""The suite's record formats, owned in one place (issue 11): every topic name and message
type (:mod:`.topics`), the rosbags type store (:mod:`.typestore`), exact stamp arithmetic
(:mod:`.stamps`), Float64MultiArray layouts (:mod:`.layout`), the one bag writer and reader
(:mod:`.bagio`) and the checked, versioned records (:mod:`.session`, :mod:`.prediction`,
:mod:`.motion`). No ROS imports: arm_mocap, arm_optimizer and arm_compare (cores and nodes)
write and read through these."""
