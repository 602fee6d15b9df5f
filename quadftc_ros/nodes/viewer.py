"""viewer: shows a running graph in a browser (rerun's web viewer, the live extra), beside any
trial: ``ros2 run quadftc_ros viewer`` prints the URL. One entity per vehicle namespace
(parameter ``namespaces``); sim time from the stamps is the time axis; the state, rotor thrusts,
the controller's reference, the true effectiveness, the controller's modes and the detector's
verdicts. It subscribes best effort and decimates by sim time (``rate``): it never holds the
lockstep loop back, and it writes nothing unless ``save`` names an .rrd.
"""

import json
import math
import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from .. import topics as T
from ..core.vehicle.frames import euler_of_quaternion
from ..viewer import live
from ..viewer.scene import Frame
from .conversions import stamp_to_ns
from .parameters import ParameterTable
from .qos import LATCHED, VIEW
from .runtime import spin_nodes
from .specs import VIEWER

NAN = float("nan")


def _topic(namespace, name):
    ns = namespace.strip("/")
    return f"/{ns}{name}" if ns else name


class _Vehicle:
    """What the node knows of one vehicle: its geometry (once /quadftc/vehicle arrives), the newest
    thrust, reference and effectiveness, and its view."""

    def __init__(self, node, namespace):
        self.node, self.namespace = node, namespace
        self.root = "world" if not namespace.strip("/") else f"world/{namespace.strip('/')}"
        self.view = None
        self.thrust = self.effectiveness = None
        self.reference = (NAN,) * 6
        self.truth = False  # a sensor model: draw the true state (/quadftc/ground_truth), not the measurement
        sub = node.create_subscription
        sub(String, _topic(namespace, T.VEHICLE), self._on_vehicle, LATCHED)
        sub(Odometry, _topic(namespace, T.ODOM), lambda m: self._on_state(m, False), VIEW)
        sub(Odometry, _topic(namespace, T.GROUND_TRUTH), lambda m: self._on_state(m, True), VIEW)
        sub(JointState, _topic(namespace, T.ROTOR_THRUST), self._on_thrust, VIEW)
        sub(PoseStamped, _topic(namespace, T.REFERENCE_ACTIVE), self._on_reference, VIEW)
        sub(Float64MultiArray, _topic(namespace, T.EFFECTIVENESS), self._on_effectiveness, LATCHED)
        sub(String, _topic(namespace, T.CONTROLLER_MODE), self._on_mode, LATCHED)
        sub(String, _topic(namespace, T.FAULT_DETECTION), self._on_detection, LATCHED)
        self._said = set()
        self._last_wall = -math.inf

    def _on_vehicle(self, msg):
        if self.view is not None:
            return
        try:
            frame = Frame.from_json(msg.data)
        except ValueError as exc:
            self.node.get_logger().error(f"{self.namespace or '/'}: ignored a vehicle description: {exc}")
            return
        # the colours' range where the rotors are unlimited: twice a guess of hover (limits are what flight uses)
        self.view = live.VehicleView(self.node.stream, frame, 1.5, self.root, self.node.rate)
        self.thrust = [NAN] * frame.count
        self.effectiveness = [1.0] * frame.count

    def _on_thrust(self, msg):
        if self.thrust is not None and len(msg.effort) == len(self.thrust):
            self.thrust = list(msg.effort)

    def _on_reference(self, msg):
        p, q = msg.pose.position, msg.pose.orientation
        self.reference = (p.x, p.y, p.z, *euler_of_quaternion(q.x, q.y, q.z, q.w))

    def _on_effectiveness(self, msg):
        if self.effectiveness is not None and len(msg.data) >= len(self.effectiveness):
            self.effectiveness = list(msg.data[: len(self.effectiveness)])

    def _on_mode(self, msg):
        try:
            modes = json.loads(msg.data)
        except ValueError:
            return
        for mode, d in modes.items() if isinstance(modes, dict) else ():
            if isinstance(d, dict):  # engaged (None until then)
                self._event(json.dumps({"engaged_at": d.get("engaged_at"), **d}), mode)

    def _on_detection(self, msg):
        self._event(msg.data, "detection")

    def _event(self, text, what):
        if text in self._said:
            return
        self._said.add(text)
        try:
            d = json.loads(text)
        except ValueError:
            d = {}
        t = d.get("engaged_at", d.get("time")) if isinstance(d, dict) else None
        label = f"{self.namespace.strip('/')}: " if self.namespace.strip("/") else ""
        self.node.stream.event(t if isinstance(t, (int, float)) else 0.0, f"{label}{what}: {text}", "WARN")

    def _on_state(self, msg, truth):
        if truth:
            self.truth = True
        elif self.truth:
            return
        if self.view is None:
            return
        t = stamp_to_ns(msg.header.stamp) * 1e-9
        if not self.view.decimator.keep(t):
            return
        # a lockstep trial may run faster than real time: the browser takes only so many samples
        # a wall second, so past that some are skipped (the view is not the record: the bag is)
        now = time.monotonic()
        if now - self._last_wall < self.node.min_wall_period:
            return
        self._last_wall = now
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        roll, pitch, yaw = euler_of_quaternion(q.x, q.y, q.z, q.w)
        row = {"t": t, "x": p.x, "y": p.y, "z": p.z, "roll": roll, "pitch": pitch, "yaw": yaw}
        for k, name in enumerate(("x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref")):
            row[name] = self.reference[k]
        for i, (f, b) in enumerate(zip(self.thrust, self.effectiveness)):
            row[f"f{i + 1}"], row[f"b{i + 1}"] = f, b
        if all(math.isfinite(v) for v in (p.x, p.y, p.z, roll, pitch, yaw)):
            self.view.log_row(row)


class ViewerNode(Node):
    def __init__(self, **kwargs):
        super().__init__("viewer", **kwargs)
        self.table = ParameterTable(self, VIEWER)
        p = self.table.values()
        self.rate = p["rate"]
        self.min_wall_period = 1.0 / p["wall_rate"]
        namespaces = list(p["namespaces"]) or [""]
        roots = ["world" if not n.strip("/") else f"world/{n.strip('/')}" for n in namespaces]
        self.stream = live.Stream(
            "ros", roots, serve=True, web_port=p["web_port"], grpc_port=p["grpc_port"], save=p["save"] or None
        )
        self.get_logger().info(f"live view: {self.stream.url}")
        self.vehicles = [_Vehicle(self, n) for n in namespaces]

    def destroy_node(self):
        self.stream.close()
        return super().destroy_node()


def main(args=None):
    return spin_nodes([ViewerNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
