"""quadftc_ros: Lyapunov-based fault tolerant control of a quadrotor, as a ROS 2 package.

The math lives in ``quadftc_ros.core`` and ``quadftc_ros.qball`` and never imports rclpy;
``quadftc_ros.nodes`` wraps it in thin rclpy nodes.
"""

__version__ = "0.1.0"

from . import qball  # noqa: E402,F401 - registers the scenario files' qball section
