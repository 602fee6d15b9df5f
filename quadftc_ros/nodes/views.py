"""views: the standard ROS views of a running trial, for rviz2 and Foxglove: /tf (world ->
base_link, REP-105) and /quadftc/markers (rotor thrust arrows, the arms, the path flown, the
reference), ``rate`` times per simulated second (viewer/standard.py draws them; the recorder
writes the same into the bag). ``ros2 run quadftc_ros views`` beside any trial.

/tf needs the tf2_msgs package, which every full ROS install has and the PyPI wheels do not: there
the node says so once and publishes the markers only (the bag has /tf either way). It subscribes
best effort: it never holds the lockstep loop back.
"""

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import MarkerArray

from .. import topics as T
from ..topics import rel
from ..viewer.scene import Frame
from ..viewer.standard import StandardViews, to_rclpy
from .conversions import stamp_to_ns
from .diagnostics import Diagnostics
from .parameters import ParameterTable
from .qos import LATCHED, VIEW
from .runtime import spin_nodes
from .specs import VIEWS

try:  # a full ROS install
    from tf2_msgs.msg import TFMessage
except ImportError:  # the PyPI wheels: no tf2_msgs
    TFMessage = None

NO_TF = (
    "tf2_msgs is not installed (the ROS 2 PyPI wheels have no such package; a full ROS install has it): "
    "/tf is not published live, /quadftc/markers is, and the recorder's bag has both"
)


class ViewsNode(Node):
    def __init__(self, **kwargs):
        super().__init__("views", **kwargs)
        self.table = ParameterTable(self, VIEWS)
        p = self.table.values()
        self.rate, self.path_points = p["rate"], p["path_points"]
        self.views = None  # once /quadftc/vehicle arrives
        self.truth = False  # a sensor model: draw the true state (/quadftc/ground_truth), not the measurement
        self.published = 0
        self.pub_markers = self.create_publisher(MarkerArray, rel(T.MARKERS), 10)
        self.pub_tf = self.create_publisher(TFMessage, "/tf", 100) if TFMessage is not None else None
        self.diag = Diagnostics(self, "views")
        if self.pub_tf is None:
            self.get_logger().warning(NO_TF)
            self.diag.publish("warn", NO_TF)
        sub = self.create_subscription
        sub(String, rel(T.VEHICLE), self._on_vehicle, LATCHED)
        sub(Odometry, rel(T.ODOM), lambda m: self._on_state(m, False), VIEW)
        sub(Odometry, rel(T.GROUND_TRUTH), lambda m: self._on_state(m, True), VIEW)
        sub(JointState, rel(T.ROTOR_THRUST), self._on_thrust, VIEW)
        sub(PoseStamped, rel(T.REFERENCE_ACTIVE), self._on_reference, VIEW)
        sub(Float64MultiArray, rel(T.EFFECTIVENESS), self._on_effectiveness, LATCHED)

    def _on_vehicle(self, msg):
        if self.views is not None:
            return
        try:
            frame = Frame.from_json(msg.data)
        except ValueError as exc:
            self.get_logger().error(f"ignored a vehicle description: {exc}")
            return
        self.views = StandardViews(frame, self.rate, path_points=self.path_points)

    def _on_thrust(self, msg):
        if self.views is not None:
            self.views.set_thrust(msg.effort)

    def _on_reference(self, msg):
        if self.views is not None:
            p = msg.pose.position
            self.views.set_reference((p.x, p.y, p.z))

    def _on_effectiveness(self, msg):
        if self.views is not None:
            self.views.set_effectiveness(msg.data)

    def _on_state(self, msg, truth):
        if truth:
            self.truth = True
        elif self.truth or self.views is None:
            return
        v = self.views
        v.frame_id, v.child_frame_id = msg.header.frame_id, msg.child_frame_id
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        drawn = v.state(stamp_to_ns(msg.header.stamp), (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
        if drawn is None:
            return
        if self.pub_tf is not None:
            self.pub_tf.publish(to_rclpy(TFMessage, drawn[0]))
        self.pub_markers.publish(to_rclpy(MarkerArray, drawn[1]))
        self.published += 1


def main(args=None):
    return spin_nodes([ViewsNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
