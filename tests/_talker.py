#!/usr/bin/env python3
"""Tiny std_msgs/String talker for the harness smoke test (not a test module).

    python tests/_talker.py [--topic chatter] [--period 0.1] [--prefix hello] [--service NAME]

With --service, also serves arm_interfaces/srv/ListModels (names: [prefix]), a custom
interface built by colcon. Prints 'talker ready' once up, exits 0 on SIGINT/SIGTERM.
"""

import argparse
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args
from std_msgs.msg import String


def main(argv=None):
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser()
    parser.add_argument('--topic', default='chatter')
    parser.add_argument('--period', type=float, default=0.1)
    parser.add_argument('--prefix', default='hello')
    parser.add_argument('--service', default='')
    args = parser.parse_args(remove_ros_args(argv)[1:])

    rclpy.init(args=argv)
    # rclpy handles SIGINT; treat SIGTERM the same way.
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = rclpy.create_node('harness_talker')
    pub = node.create_publisher(String, args.topic, 10)
    count = [0]

    def tick():
        msg = String()
        msg.data = '%s %d' % (args.prefix, count[0])
        count[0] += 1
        pub.publish(msg)

    node.create_timer(args.period, tick)
    if args.service:
        from arm_interfaces.srv import ListModels

        def list_models(request, response):
            response.names = [args.prefix]
            response.descriptions = ['harness talker']
            return response

        node.create_service(ListModels, args.service, list_models)
    print('talker ready on %s' % pub.topic_name, flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print('talker: shutting down after %d messages' % count[0], flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
