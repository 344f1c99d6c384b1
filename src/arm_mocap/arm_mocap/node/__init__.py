"""Thin ROS 2 node wrappers of the arm_mocap core (the only modules that import rclpy)."""
