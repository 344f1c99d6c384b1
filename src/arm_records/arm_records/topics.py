"""Every topic, service and action name of the suite, and the message type on each topic.

The suite's bags carry the same topics as its nodes publish, so a bag replayed by
``mocap_player`` is what a live pipeline would see. Names, not node-relative ``~/``
forms, so a client finds a node's interfaces without knowing how they are declared.
"""
from __future__ import annotations

# ---- message types (rosbag2 / rosbags spelling) ----------------------------------------
STRING = "std_msgs/msg/String"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
JOINT_STATE = "sensor_msgs/msg/JointState"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
MOTION_COMPARISON = "arm_interfaces/msg/MotionComparison"

# ---- observed trials (arm_mocap bags, replayed by mocap_player) ------------------------
MOCAP_SESSION = "/mocap/session"              # the session summary (YAML), once per bag
MOCAP_MARKERS = "/mocap/markers"              # markers x 3 per frame, metres
MOCAP_PLANAR = "/mocap/planar_angles"         # q1, q2 (rad, rad/s) in the best plane
MOCAP_ANGLES = "/mocap/joint_angles"          # relative-rotation angles per joint
MOCAP_EMG_RAW = "/mocap/emg/raw"              # analog samples per marker frame
MOCAP_EMG_ENVELOPE = "/mocap/emg/envelope"    # their envelopes (section 5.4.3)

MOCAP_TOPICS = {
    MOCAP_SESSION: STRING,
    MOCAP_MARKERS: FLOAT64_ARRAY,
    MOCAP_PLANAR: JOINT_STATE,
    MOCAP_ANGLES: JOINT_STATE,
    MOCAP_EMG_RAW: FLOAT64_ARRAY,
    MOCAP_EMG_ENVELOPE: FLOAT64_ARRAY,
}

# ---- predicted motion (arm_optimizer result bags) --------------------------------------
OPTIMIZER_TRAJECTORY = "/optimizer/trajectory"   # JointState per sample
OPTIMIZER_CONTROLS = "/optimizer/controls"       # 1 x m controls per sample
OPTIMIZER_FEEDBACK = "/optimizer/feedback"       # 1 x 8 per generation (FEEDBACK_FIELDS)
OPTIMIZER_RESULT = "/optimizer/result"           # the solution summary (YAML), once

OPTIMIZER_TOPICS = {
    OPTIMIZER_TRAJECTORY: JOINT_STATE,
    OPTIMIZER_CONTROLS: FLOAT64_ARRAY,
    OPTIMIZER_FEEDBACK: FLOAT64_ARRAY,
    OPTIMIZER_RESULT: STRING,
}

# ---- identification (inverse optimal control; its bag also holds the /optimizer/* topics
# of the identified prediction)
IDENTIFY_RESULT = "/identify/result"             # the identification summary (YAML), once

IDENTIFY_TOPICS = {IDENTIFY_RESULT: STRING}

# ---- the comparison bag (arm_compare, for Foxglove Studio) -----------------------------
TF = "/tf"
TF_STATIC = "/tf_static"
COMPARE_RESULT = "/compare/result"
COMPARE_REPORT = "/compare/report"


#: topics published latched (transient-local durability, the last message kept): a late
#: subscriber still gets it. Bags record them so (their offered QoS, as rosbag2 does) and
#: mocap_player offers them so again on replay.
LATCHED = frozenset({MOCAP_SESSION, OPTIMIZER_RESULT, IDENTIFY_RESULT, TF_STATIC})


def compare_arm(who):
    """The MarkerArray topic of one arm (``who``: 'predicted' or 'observed')."""
    return f"/compare/{who}/arm"


def compare_joint_states(who, sd=False):
    """The JointState topic of one arm, or of the observed arm's +-1 SD band."""
    return f"/compare/{who}/joint_states" + ("_sd" if sd else "")


# ---- nodes: their topics, services and actions -----------------------------------------
CLOCK = "/clock"
PLAYER_NODE = "mocap_player"
PLAYER_DONE = "/mocap_player/done"            # std_msgs/String: a replay ended
PLAYER_PLAY = "/mocap_player/play"            # arm_interfaces/srv/PlayBag
PLAYER_STOP = "/mocap_player/stop"            # std_srvs/srv/Trigger
OPTIMIZER_NODE = "optimizer_server"
OPTIMIZE_ACTION = "/optimizer_server/optimize"  # arm_interfaces/action/OptimizeMotion
COMPARE_NODE = "compare_node"
COMPARE_SERVICE = "/compare_node/compare"     # arm_interfaces/srv/CompareMotion
COMPARE_NODE_RESULT = "/compare_node/result"  # arm_interfaces/msg/MotionComparison
COMPARE_TOPICS_SERVICE = "/compare_node/compare_topics"   # std_srvs/srv/Trigger
COMPARE_RESET_SERVICE = "/compare_node/reset_topics"      # std_srvs/srv/Trigger
COMPARE_STATUS_SERVICE = "/compare_node/topics_status"    # std_srvs/srv/Trigger
MODEL_NODE = "model_server"
IDENTIFY_NODE = "identify_server"
IDENTIFY_ACTION = "/identify_server/identify"   # arm_interfaces/action/IdentifyCriterion


def model_service(name):
    """A model_server service: describe_model, load_graph, evaluate, simulate."""
    return f"/{MODEL_NODE}/{name}"


def relative(name, node):
    """``name`` as the node ``node`` declares it (``~/done`` for /mocap_player/done)."""
    prefix = f"/{node}/"
    if not name.startswith(prefix):
        raise ValueError(f"{name} is not an interface of node {node}")
    return "~/" + name[len(prefix):]
