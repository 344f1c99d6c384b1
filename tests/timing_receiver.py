"""A subscriber in a process of its own that records what a player sends, for timing tests.

    python timing_receiver.py OUT DONE_TOPIC TOPIC=TYPE [TOPIC=TYPE ...]

Subscribes (raw, reliable, depth 1000) to every TOPIC (TYPE like sensor_msgs/msg/JointState)
and to DONE_TOPIC (std_msgs/String). Prints "receiver ready" once its subscriptions exist;
at the first message on DONE_TOPIC it waits 0.3 s for stragglers, writes OUT (pickle: a list
of (topic, reception time s, source time s, bytes) in arrival order, the middleware's own
timestamps) and exits 0.

The process asks for SCHED_RR (priority from ARM_RECEIVER_RT_PRIORITY, default 10) before
creating its middleware context, so the middleware's receive threads inherit it: a receiver
that a loaded machine does not starve, which is what a recording's timing needs on the
receiving side too. Without the permission it runs at normal priority and says so.
"""
import importlib
import os
import pickle
import sys
import threading
import time


def _message_type(name):
    pkg, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


def _realtime():
    prio = int(os.environ.get("ARM_RECEIVER_RT_PRIORITY", "10"))
    if prio <= 0 or not hasattr(os, "sched_setscheduler"):
        return "normal priority"
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(prio))
        return f"SCHED_RR {prio}"
    except (PermissionError, OSError) as exc:
        return f"normal priority ({exc})"


def main(argv):
    out, done_topic, specs = argv[0], argv[1], argv[2:]
    scheduling = _realtime()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node("timing_receiver")
    got, lock, finished = [], threading.Lock(), threading.Event()

    def record(topic):
        def cb(raw, info):
            with lock:
                got.append((topic, info["received_timestamp"] * 1e-9,
                            info["source_timestamp"] * 1e-9, bytes(raw)))
        return cb

    subs = []
    for spec in specs:
        topic, typ = spec.split("=", 1)
        subs.append(node.create_subscription(_message_type(typ), topic, record(topic), 1000,
                                             raw=True))
    subs.append(node.create_subscription(String, done_topic, lambda m: finished.set(), 10))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print(f"receiver ready ({scheduling})", flush=True)
    try:
        while not finished.is_set():
            executor.spin_once(timeout_sec=0.1)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        with lock:
            records = list(got)
        tmp = out + ".tmp"
        with open(tmp, "wb") as f:
            pickle.dump(records, f)
        os.replace(tmp, out)
        print(f"saved {len(records)} messages", flush=True)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
