"""ROS-free core: vehicle model, rotor geometry and allocation, faults, controllers, metrics, scenarios.

Nothing in this package imports rclpy, so the offline engine and the ROS nodes run the
same code.
"""
