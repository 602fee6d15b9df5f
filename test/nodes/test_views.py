"""The views node live: fed a vehicle, states, thrusts and a reference as a trial publishes them, it
publishes /quadftc/markers by sim time (and /tf where tf2_msgs is installed, saying so where not)."""

import json
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from quadftc_ros import topics as T  # noqa: E402
from quadftc_ros.core.scenario import load_scenario  # noqa: E402
from quadftc_ros.nodes.qos import LATCHED, RELIABLE  # noqa: E402
from quadftc_ros.nodes.runtime import make_executor  # noqa: E402

pytestmark = pytest.mark.ros


def _spin_until(ex, cond, timeout=10.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
    return cond()


def test_the_views_node_draws_what_the_trial_publishes_by_sim_time():
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    from quadftc_ros.nodes import views

    sc = load_scenario("flight_quad_x_rotor1_loss50")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = views.ViewsNode(context=ctx)
    probe = rclpy.create_node("views_probe", context=ctx)
    ex = make_executor(ctx)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        got = []
        sub = probe.create_subscription(MarkerArray, T.MARKERS, got.append, 10)
        vehicle = probe.create_publisher(String, T.VEHICLE, LATCHED)
        vehicle.publish(String(data=json.dumps(sc.vehicle.geometry.describe())))
        odom = probe.create_publisher(Odometry, T.ODOM, RELIABLE)
        thrust = probe.create_publisher(JointState, T.ROTOR_THRUST, RELIABLE)
        reference = probe.create_publisher(PoseStamped, T.REFERENCE_ACTIVE, RELIABLE)
        assert _spin_until(
            ex, lambda: node.views is not None and sub.get_publisher_count() > 0 and odom.get_subscription_count() > 0
        )
        assert (node.pub_tf is None) == (views.TFMessage is None)  # the PyPI wheels have no tf2_msgs
        for k in range(100):  # 0.1 s at 1 kHz: views at 0, 34 and 67 ms
            stamp = Time(sec=0, nanosec=k * 1_000_000)
            f = JointState()
            f.header.stamp, f.effort = stamp, [1.0 + k * 0.01, 2.0, 3.0, 4.0]
            thrust.publish(f)
            r = PoseStamped()
            r.header.stamp, r.pose.position.z = stamp, 2.0
            reference.publish(r)
            m = Odometry()
            m.header.stamp, m.header.frame_id, m.child_frame_id = stamp, "world", "base_link"
            m.pose.pose.position.z, m.pose.pose.orientation.w = 1.0 + k * 0.001, 1.0
            odom.publish(m)
            _spin_until(ex, lambda: False, 0.002)
        assert _spin_until(ex, lambda: len(got) >= 3, 5)
        stamps = [a.markers[0].header.stamp.nanosec for a in got]
        assert stamps == [0, 34_000_000, 67_000_000]
        last = got[-1].markers
        assert (last[0].points[1].z - last[0].points[0].z) / 0.05 == pytest.approx(1.67, rel=1e-12)
        assert last[-1].type == 2 and last[-1].pose.position.z == 2.0  # the reference sphere
        assert [p.z for p in last[5].points] == pytest.approx([1.0, 1.034, 1.067])  # the path so far
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _bag_views_in_order(order, vehicle_at=0):
    """What BagViews writes for 60 steps of a flight trial when each step's state and partners
    arrive in ``order`` (the state's place among them) and the partners of step k may come after
    the state of step k + 1 (``late``); /quadftc/vehicle arrives as message ``vehicle_at``."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from quadftc_ros.nodes.recorder import BagViews

    class Bag:
        def __init__(self):
            self.written = []

        def write(self, topic, typename, t_ns, data):
            self.written.append((topic, t_ns, bytes(data)))

    sc = load_scenario("flight_quad_x_rotor1_loss50")
    views, bag = BagViews(sc, 30.0), Bag()
    vehicle = (T.VEHICLE, serialize_message(String(data=json.dumps(sc.vehicle.geometry.describe()))), None)
    queue = []
    for k in range(60):
        stamp = Time(sec=0, nanosec=k * 1_000_000)
        f = JointState()
        f.header.stamp, f.effort = stamp, [1.0 + k * 0.01, 2.0, 3.0, 4.0]
        r = PoseStamped()
        r.header.stamp, r.pose.position.z = stamp, 2.0 + k * 0.01
        m = Odometry()
        m.header.stamp, m.header.frame_id, m.child_frame_id = stamp, "world", "base_link"
        m.pose.pose.position.z, m.pose.pose.orientation.w = 1.0 + k * 0.001, 1.0
        step = {"odom": (T.ODOM, m), "thrust": (T.ROTOR_THRUST, f), "reference": (T.REFERENCE_ACTIVE, r)}
        queue.append([(topic, serialize_message(msg), k * 1_000_000) for topic, msg in (step[o] for o in order)])
    # the partners of each step come after the next step's state when the state leads
    arrivals = []
    for k, msgs in enumerate(queue):
        arrivals.extend(msgs if order[0] != "odom" else msgs[:1])
        if order[0] == "odom" and k > 0:
            arrivals.extend(queue[k - 1][1:])
    if order[0] == "odom":
        arrivals.extend(queue[-1][1:])
    arrivals.insert(vehicle_at, vehicle)
    for topic, data, stamp in arrivals:
        views.feed(topic, data, stamp, bag)
    views.flush(bag)
    return bag.written


def test_bag_views_are_the_same_whatever_order_the_topics_arrive_in():
    # a loaded machine delivers the next state before this step's thrust and reference: each view
    # is still drawn with its own step's partners, so the bag's /tf and markers are the same
    first = _bag_views_in_order(("thrust", "reference", "odom"))
    assert len(first) == 2 * 2  # views at 0 and 34 ms (30 Hz), a /tf and a markers message each
    assert [t for _, t, _ in first] == [0, 0, 34_000_000, 34_000_000]
    for order in (("odom", "thrust", "reference"), ("reference", "odom", "thrust"), ("odom", "reference", "thrust")):
        assert _bag_views_in_order(order) == first, order
    # the latched vehicle description matched after the first states (discovery's order): the
    # recorder draws from its scenario's frame, so the views of those states are there all the same
    assert _bag_views_in_order(("thrust", "reference", "odom"), vehicle_at=16) == first
