"""Readers and writers of the serialized messages on the lockstep loop's hot path.

rclpy turns every message it receives into Python objects: an Odometry is fourteen nested message
objects, 100-190 us here, more than the physics and the control law of a step together. The plant
and the controller need a dozen numbers of each message, so they subscribe raw and read the
numbers straight from the CDR bytes (the readers in quadftc_ros/cdr.py), and publish from
templates of rclpy's own serialization with the numbers packed in. A message in any other encoding
is deserialized by rclpy as usual. The tests check both paths give the same numbers for the same
messages.
"""

import struct

from ..cdr import BYTE_ORDER, Reader, clock, joint_state, odometry

__all__ = ["clock", "joint_state", "odometry"]  # (the readers, for the nodes that import them from here)

# What the nodes call: the readers of quadftc_ros/cdr.py, and rclpy's deserializer for any other encoding.
# Bytes neither can read raise (forged bytes on a topic: the caller refuses the message).


def _stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def decode_odometry(data):
    """``odometry(data)``'s tuple, whatever the encoding."""
    out = odometry(data)
    if out is None:
        from nav_msgs.msg import Odometry
        from rclpy.serialization import deserialize_message

        m = deserialize_message(data, Odometry)
        p, o, tw = m.pose.pose, m.pose.pose.orientation, m.twist.twist
        out = (
            _stamp_ns(m.header.stamp),
            m.header.frame_id,
            m.child_frame_id,
            (p.position.x, p.position.y, p.position.z),
            (o.x, o.y, o.z, o.w),
            (tw.linear.x, tw.linear.y, tw.linear.z),
            (tw.angular.x, tw.angular.y, tw.angular.z),
        )
    return out


def decode_joint_state(data):
    """``joint_state(data)``'s tuple, whatever the encoding."""
    out = joint_state(data)
    if out is None:
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        m = deserialize_message(data, JointState)
        out = (_stamp_ns(m.header.stamp), list(m.name), tuple(m.effort))
    return out


def decode_clock(data):
    """``clock(data)``, whatever the encoding."""
    out = clock(data)
    if out is None:
        from rclpy.serialization import deserialize_message
        from rosgraph_msgs.msg import Clock

        out = _stamp_ns(deserialize_message(data, Clock).clock)
    return out


class _Template:
    """A serialized message whose layout is fixed (frame ids, names and array lengths do not change
    from step to step): each step packs the stamp and the numbers into a copy of it, in place of
    rclpy's field-by-field conversion. Built from rclpy's own serialization of a sample."""

    def __init__(self, sample, number_offset, count, size):
        from rclpy.serialization import serialize_message

        self._buf = bytearray(serialize_message(sample))
        order = BYTE_ORDER[bytes(self._buf[:2])]
        self._stamp = struct.Struct(order + "iI")
        self._numbers = struct.Struct(f"{order}{count}d")
        self._offset = number_offset(Reader(self._buf, order))
        # rclpy's buffer can be longer than the message (spare capacity); the wire carries the message
        del self._buf[size(Reader(self._buf, order)) :]

    def pack(self, t_ns, numbers):
        sec, nanosec = divmod(int(t_ns), 1_000_000_000)
        self._stamp.pack_into(self._buf, 4, sec, nanosec)
        self._numbers.pack_into(self._buf, self._offset, *numbers)
        return bytes(self._buf)


def _odometry_numbers(r):
    r.stamp_ns()
    r.string(), r.string()
    r._align(8)
    return r.off  # pose: 7 doubles, covariance 36, then the twist's 6 (contiguous, 8-aligned)


class OdometryWriter:
    """Serialized nav_msgs/Odometry with fixed frame ids and zero covariances."""

    def __init__(self, frame_id, child_frame_id):
        from nav_msgs.msg import Odometry

        sample = Odometry()
        sample.header.frame_id, sample.child_frame_id = frame_id, child_frame_id
        self._pose = _Template(sample, _odometry_numbers, 7, lambda r: _odometry_numbers(r) + (7 + 36 + 6 + 36) * 8)
        self._twist = struct.Struct(self._pose._numbers.format[0] + "6d")

    def pack(self, t_ns, position, quaternion, linear, angular):
        t = self._pose
        self._twist.pack_into(t._buf, t._offset + 43 * 8, *linear, *angular)
        return t.pack(t_ns, (*position, *quaternion))


class JointStateWriter:
    """Serialized sensor_msgs/JointState with fixed names and ``len(names)`` values in ``field``
    (effort: rotor thrusts; position: the stamped scalar values), the other arrays empty."""

    def __init__(self, names, field="effort"):
        from sensor_msgs.msg import JointState

        sample = JointState()
        sample.name = list(names)
        setattr(sample, field, [0.0] * len(names))
        skip = ("position", "velocity", "effort").index(field)

        def numbers(r):
            r.stamp_ns()
            r.string()
            r.string_seq()
            for _ in range(skip):
                r.double_seq()
            r.u32()
            r._align(8)
            return r.off

        def size(r):
            r.stamp_ns()
            r.string()
            r.string_seq()
            for _ in range(3):
                r.double_seq()
            return r.off

        self._t = _Template(sample, numbers, len(names), size)

    def pack(self, t_ns, values):
        return self._t.pack(t_ns, values)


class StampedWriter:
    """Serialized message of a header with a fixed frame id followed by ``count`` doubles
    (geometry_msgs WrenchStamped: force, torque; PoseStamped: position, orientation x-y-z-w)."""

    def __init__(self, cls, frame_id, count):
        sample = cls()
        sample.header.frame_id = frame_id

        def numbers(r):
            r.stamp_ns()
            r.string()
            r._align(8)
            return r.off

        self._t = _Template(sample, numbers, count, lambda r: numbers(r) + 8 * count)

    def pack(self, t_ns, values):
        return self._t.pack(t_ns, values)


class ClockWriter:
    """Serialized rosgraph_msgs/Clock."""

    def __init__(self):
        from rosgraph_msgs.msg import Clock

        self._t = _Template(Clock(), lambda r: 12, 0, lambda r: 12)

    def pack(self, t_ns):
        return self._t.pack(t_ns, ())
