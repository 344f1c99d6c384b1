"""arm_mocap: motion capture of the human upper limb (thesis chapter 5) for the arm suite.

The core (everything here except :mod:`arm_mocap.node`) imports no ROS:

* :mod:`arm_mocap.io`: NDI Optotrak 3D / ODAU analog files (read and write), C3D (ezc3d),
  the lab's file naming scheme (``c#NNN.tsk`` ...);
* :mod:`arm_mocap.protocol`: markers (Table 5.2), segments (section 5.3.2), tasks
  (section 5.2.4), trial order (Table 5.1), EMG channels (section 5.4.1);
* :mod:`arm_mocap.synth`: a synthetic subject and a whole session in the thesis's protocol;
* :mod:`arm_mocap.reconstruction`: segment frames, best rotations, joint centres, relative
  rotations, Euler angles, segment lengths, the best plane of motion (sections 5.3.4, 5.8.1);
* :mod:`arm_mocap.emg`: EMG envelopes (section 5.4.3);
* :mod:`arm_mocap.trials`: movement start/end, clipping, time normalisation, task
  statistics (sections 5.6.2-5.6.3);
* :mod:`arm_mocap.session`: the whole processing of a session directory;
* :mod:`arm_mocap.bags`: rosbag2 MCAP bags of trials (rosbags, no ROS needed).
"""

__version__ = '0.1.0'
