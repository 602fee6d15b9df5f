"""The hot-path readers and writers of serialized messages agree with rclpy (and rosbags) on
every message they handle."""

import random
import struct

import pytest

pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from quadftc_ros.core.vehicle.model import TrueState  # noqa: E402
from quadftc_ros.core.vehicle.state import odometry_values  # noqa: E402
from quadftc_ros.nodes import wire  # noqa: E402
from quadftc_ros.nodes.conversions import odometry_from_state, rotor_message, stamped_values  # noqa: E402

pytestmark = pytest.mark.ros
rng = random.Random(7)


def _state():
    u = rng.uniform
    return TrueState.initial(
        [u(-50, 50) for _ in range(3)],
        [u(-5, 5) for _ in range(3)],
        [u(-1, 1) for _ in range(3)],
        [u(-3, 3) for _ in range(3)],
    )


@pytest.mark.parametrize("frames", [("world", "base_link"), ("w", "b"), ("odom_frame_x", "uav1/base_link_xy")])
def test_odometry_read_and_written_as_rclpy_does(frames):
    writer = wire.OdometryWriter(*frames)
    for _ in range(100):
        s, t_ns = _state(), rng.randrange(0, 2**40)
        msg = odometry_from_state(t_ns, s, *frames)
        msg.pose.covariance[0] = rng.random()  # covariances are skipped, wherever they are
        got = wire.odometry(serialize_message(msg))
        p, o, tw = msg.pose.pose, msg.pose.pose.orientation, msg.twist.twist
        assert got == (
            t_ns,
            *frames,
            (p.position.x, p.position.y, p.position.z),
            (o.x, o.y, o.z, o.w),
            (tw.linear.x, tw.linear.y, tw.linear.z),
            (tw.angular.x, tw.angular.y, tw.angular.z),
        )
        packed = writer.pack(t_ns, *odometry_values(s))
        assert deserialize_message(packed, Odometry) == odometry_from_state(t_ns, s, *frames)


def test_joint_states_read_and_written_as_rclpy_does():
    for n in range(1, 9):
        names = [f"rotor_{k + 1}" for k in range(n)]
        values = [rng.uniform(-10, 10) for _ in range(n)]
        t_ns = rng.randrange(0, 2**40)
        full = JointState(name=names, position=[1.0] * (n % 3), velocity=[2.0] * (n % 2), effort=values)
        full.header.frame_id = "x" * n  # alignment after strings of every length
        ns_to = full.header.stamp
        ns_to.sec, ns_to.nanosec = divmod(t_ns, 1_000_000_000)
        assert wire.joint_state(serialize_message(full)) == (t_ns, names, tuple(values))
        assert deserialize_message(wire.JointStateWriter(names).pack(t_ns, values), JointState) == rotor_message(
            t_ns, values, names
        )
        packed = wire.JointStateWriter(names, "position").pack(t_ns, values)
        assert deserialize_message(packed, JointState) == stamped_values(t_ns, values, names)


def test_packed_messages_are_exactly_as_long_as_their_content_so_bag_readers_take_them():
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    odom = wire.OdometryWriter("world", "base_link").pack(
        5, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0), (4.0, 5.0, 6.0), (7.0, 8.0, 9.0)
    )
    assert ts.deserialize_cdr(odom, "nav_msgs/msg/Odometry").twist.twist.angular.z == 9.0
    js = wire.JointStateWriter(["V"], "position").pack(5, (3.5,))
    assert list(ts.deserialize_cdr(js, "sensor_msgs/msg/JointState").position) == [3.5]


def test_clock_and_what_is_not_classic_cdr():
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 12, 345
    data = serialize_message(msg)
    assert wire.clock(data) == 12_000_000_345
    other = b"\x00\x07" + data[2:]  # another encapsulation (XCDR2): left to rclpy
    assert wire.clock(other) is None and wire.odometry(other) is None and wire.joint_state(other) is None
    with pytest.raises(struct.error):
        wire.odometry(serialize_message(Odometry())[:100])  # cut short: an error, never garbage numbers


def test_wrench_pose_and_clock_written_as_rclpy_does():
    from geometry_msgs.msg import PoseStamped, WrenchStamped

    from quadftc_ros.core.vehicle.frames import euler_to_quaternion
    from quadftc_ros.nodes.conversions import pose_from_reference, wrench_message

    wrench = wire.StampedWriter(WrenchStamped, "base_link", 6)
    pose = wire.StampedWriter(PoseStamped, "world", 7)
    clock = wire.ClockWriter()
    for _ in range(50):
        t_ns = rng.randrange(0, 2**40)
        w = tuple(rng.uniform(-20, 20) for _ in range(4))
        assert deserialize_message(wrench.pack(t_ns, (0.0, 0.0, *w)), WrenchStamped) == wrench_message(t_ns, w)
        ref = (float("nan"), rng.uniform(-5, 5), rng.uniform(-5, 5), *(rng.uniform(-1, 1) for _ in range(3)))
        got = deserialize_message(pose.pack(t_ns, (*ref[:3], *euler_to_quaternion(*ref[3:]))), PoseStamped)
        want = pose_from_reference(t_ns, ref)
        assert got.header == want.header
        assert (got.pose.orientation, got.pose.position.y, got.pose.position.z) == (
            want.pose.orientation,
            want.pose.position.y,
            want.pose.position.z,
        ) and got.pose.position.x != got.pose.position.x  # NaN x: the thesis reference has none
        c = deserialize_message(clock.pack(t_ns), Clock)
        assert c.clock.sec * 1_000_000_000 + c.clock.nanosec == t_ns


def test_repeating_layout_readers_follow_a_layout_that_changes_between_messages():
    """cdr.Repeating caches a message's layout after the first; a message whose frame id, names or
    array lengths differ (same size or not) is read afresh, never at the old places."""
    from geometry_msgs.msg import WrenchStamped

    from quadftc_ros import cdr

    joints, odom, wrench = cdr.joint_state_reader(), cdr.odometry_reader(), cdr.stamped_reader(6)
    layouts = [(["a", "b"], 2, 0, 2), (["a", "b"], 2, 0, 2), (["a", "c"], 0, 2, 2), (["a", "b"], 2, 2, 0)]
    layouts += [(["ab", "c"], 1, 0, 3), (["a", "bc"], 1, 0, 3), (["a"], 0, 0, 4), (["a", "b"], 2, 0, 2)]
    for names, npos, nvel, neff in layouts * 3:
        msg = JointState(name=names, position=[rng.uniform(-1, 1) for _ in range(npos)])
        msg.velocity = [rng.uniform(-1, 1) for _ in range(nvel)]
        msg.effort = [rng.uniform(-1, 1) for _ in range(neff)]
        t_ns = rng.randrange(0, 2**40)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        assert joints.read(serialize_message(msg)) == (t_ns, tuple(msg.position), tuple(msg.effort))
    for frames in [("world", "base_link"), ("world", "base_link"), ("w", "b"), ("world", "base_lin_")] * 3:
        s, t_ns = _state(), rng.randrange(0, 2**40)
        msg = odometry_from_state(t_ns, s, *frames)
        p, o, tw = msg.pose.pose, msg.pose.pose.orientation, msg.twist.twist
        assert odom.read(serialize_message(msg)) == (
            t_ns,
            (p.position.x, p.position.y, p.position.z),
            (o.x, o.y, o.z, o.w),
            (tw.linear.x, tw.linear.y, tw.linear.z),
            (tw.angular.x, tw.angular.y, tw.angular.z),
        )
    for frame in ("base_link", "base_link", "x", "base_lin_"):
        msg = WrenchStamped()
        msg.header.frame_id = frame
        msg.header.stamp.sec = rng.randrange(0, 2**30)
        f, m = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, m.x, m.y, m.z = (rng.uniform(-5, 5) for _ in range(6))
        want = (msg.header.stamp.sec * 1_000_000_000, (f.x, f.y, f.z, m.x, m.y, m.z))
        assert wrench.read(serialize_message(msg)) == want
    data = serialize_message(JointState(name=["a"], effort=[1.0]))
    assert joints.read(b"\x00\x07" + data[2:]) is None  # not classic CDR: the caller deserializes it
    assert joints.read(data) == (0, (), (1.0,))
    assert joints.read(b"\x00\x07" + data[2:]) is None  # ... also in the layout just cached


def test_the_array_reader_reads_what_rclpy_deserializes_whatever_the_layout():
    """cdr.array_reader (the saturation report, the Qball's equivalent effectiveness, read from
    their bytes) gives the data rclpy deserializes, through layouts that change between messages
    (labels, dimensions, lengths; the cached layout is not reused for another)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from quadftc_ros import cdr

    arrays = cdr.array_reader()
    # (dimensions as (label, size), data length): a saturation report, the same, another rotor
    # count, no layout, two dimensions, a label of another length at the same size
    layouts = [([("s1,s2,s3,s4", 9)], 9), ([("s1,s2,s3,s4", 9)], 9), ([("b1", 4)], 4), ([], 0), ([], 3)]
    layouts += [([("a", 2), ("bc", 3)], 6), ([("b2", 4)], 4), ([("b22", 4)], 4), ([("s1,s2,s3,s4", 9)], 9)]
    for dims, n in layouts * 3:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=size) for label, size in dims]
        msg.data = [rng.uniform(-3, 3) for _ in range(n)]
        raw = serialize_message(msg)
        assert arrays.read(raw) == tuple(deserialize_message(raw, Float64MultiArray).data), (dims, n)
    assert arrays.read(b"\x00\x07" + raw[2:]) is None  # not classic CDR: the caller deserializes it
