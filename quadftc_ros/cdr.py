"""Readers of serialized ROS messages in classic CDR (the encoding rmw_fastrtps uses for ROS
types, and what a rosbag2 bag holds), with ``struct``: the dozen numbers of an Odometry or a
JointState without building the message. The nodes read their lockstep loop's messages this way
(nodes/wire.py: rclpy would build an Odometry as fourteen nested objects, 100-190 us here), and the
bag reader the per-step topics (analysis/bagio.py: the rosbags library's deserializer, 20 us a
message, was most of the time a run folder's figures took). A message in any other encoding
returns None; the caller then deserializes it in full. The tests hold both paths to the same
numbers for the same messages.
"""

import struct

BYTE_ORDER = {b"\x00\x00": ">", b"\x00\x01": "<"}  # encapsulation id -> byte order (CDR big / little endian)


class Reader:
    """Sequential CDR reader; alignment is relative to the body, after the 4-byte encapsulation."""

    __slots__ = ("data", "off", "order", "spans")

    def __init__(self, data, order):
        self.data, self.off, self.order = data, 4, order
        self.spans = []  # (offset, count) of each run of doubles read

    def _align(self, n):
        self.off += -(self.off - 4) % n

    def u32(self):
        self._align(4)
        (v,) = struct.unpack_from(self.order + "I", self.data, self.off)
        self.off += 4
        return v

    def stamp_ns(self):
        self._align(4)
        sec, nanosec = struct.unpack_from(self.order + "iI", self.data, self.off)
        self.off += 8
        return sec * 1_000_000_000 + nanosec

    def string(self):
        n = self.u32()  # length including the terminating NUL
        s = bytes(self.data[self.off : self.off + max(n - 1, 0)]).decode("utf-8", "replace")
        self.off += n
        return s

    def doubles(self, k):
        if k == 0:
            return ()
        self._align(8)
        v = struct.unpack_from(f"{self.order}{k}d", self.data, self.off)
        self.spans.append((self.off, k))
        self.off += 8 * k
        return v

    def double_seq(self):
        return self.doubles(self.u32())

    def string_seq(self):
        return [self.string() for _ in range(self.u32())]


def _reader(data):
    order = BYTE_ORDER.get(bytes(data[:2]))
    return None if order is None else Reader(data, order)


def odometry(data):
    """(stamp ns, frame_id, child_frame_id, position, quaternion x-y-z-w, linear, angular) of a
    serialized nav_msgs/Odometry, or None when it is not in classic CDR. struct.error when short."""
    r = _reader(data)
    if r is None:
        return None
    t_ns = r.stamp_ns()
    frame_id, child = r.string(), r.string()
    pose = r.doubles(7)
    r.doubles(36)  # pose covariance
    twist = r.doubles(6)
    return t_ns, frame_id, child, pose[:3], pose[3:], twist[:3], twist[3:]


def joint_state_values(data):
    """(stamp ns, names, position, velocity, effort) of a serialized sensor_msgs/JointState, or
    None (not classic CDR)."""
    r = _reader(data)
    if r is None:
        return None
    t_ns = r.stamp_ns()
    r.string()  # frame_id
    names = r.string_seq()
    position, velocity = r.double_seq(), r.double_seq()
    return t_ns, names, position, velocity, r.double_seq()


def joint_state(data):
    """(stamp ns, names, effort) of a serialized sensor_msgs/JointState, or None (not classic CDR)."""
    out = joint_state_values(data)
    return None if out is None else (out[0], out[1], out[4])


def clock(data):
    """Stamp ns of a serialized rosgraph_msgs/Clock, or None (not classic CDR)."""
    r = _reader(data)
    return None if r is None else r.stamp_ns()


class Repeating:
    """Reads the messages of one topic whose layout repeats (frame ids, names and array lengths the
    same from message to message, as a node publishes them) with two struct calls each. The first
    message of a layout is read by ``parse`` (a function of a Reader past the stamp, returning how
    many doubles each of its numeric fields held); a later one of the same size whose bytes
    outside the stamp and the doubles are the same is unpacked at the places the doubles were.
    ``read(data)``: ``shape(stamp ns, every double in order, the fields' counts)``, or None when
    the message is not in classic CDR. ``stamped``: False for a message without a header (the
    stamp is then None and ``parse`` starts at the body)."""

    def __init__(self, parse, shape, stamped=True):
        self._parse, self._shape, self._stamped = parse, shape, stamped
        self._layout = None  # size, fixed byte ranges with their bytes, stamp and doubles Structs, first, counts

    def read(self, data):
        out = self._read(data)
        return None if out is None else self._shape(*out)

    def _read(self, data):
        lay = self._layout
        if lay is not None and len(data) == lay[0] and all(data[a:b] == v for a, b, v in lay[1]):
            if lay[2] is None:
                return None, lay[3].unpack_from(data, lay[4]), lay[5]
            sec, nanosec = lay[2].unpack_from(data, 4)
            return sec * 1_000_000_000 + nanosec, lay[3].unpack_from(data, lay[4]), lay[5]
        r = _reader(data)
        if r is None:
            return None
        t_ns = r.stamp_ns() if self._stamped else None
        counts = self._parse(r)
        # the encapsulation is part of the layout: bytes of another encoding are never read at these places
        values, fixed, fmt, at = [], [(0, 4, bytes(data[:4]))], [r.order], 12 if self._stamped else 4  # (a stamp: 4-12)
        for off, k in r.spans:
            values.extend(struct.unpack_from(f"{r.order}{k}d", data, off))
            fixed.append((at, off, bytes(data[at:off])))
            fmt.append(f"{off - at}x{k}d" if len(fmt) > 1 else f"{k}d")
            at = off + 8 * k
        fixed.append((at, len(data), bytes(data[at:])))
        if r.spans:
            doubles = struct.Struct("".join(fmt))
            stamp = struct.Struct(r.order + "iI") if self._stamped else None
            self._layout = (len(data), fixed, stamp, doubles, r.spans[0][0], counts)
        return t_ns, tuple(values), counts


def _odometry_doubles(r):
    r.string(), r.string()  # frame ids
    return (len(r.doubles(7 + 36 + 6 + 36)),)  # pose, its covariance, twist, its covariance


def _joint_state_doubles(r):
    r.string()  # frame id
    r.string_seq()
    return len(r.double_seq()), len(r.double_seq()), len(r.double_seq())  # position, velocity, effort


def _stamped_doubles(count):
    def parse(r):
        r.string()  # frame id
        return (len(r.doubles(count)),)

    return parse


def _array_doubles(r):
    for _ in range(r.u32()):  # layout.dim: label, size, stride
        r.string(), r.u32(), r.u32()
    r.u32()  # layout.data_offset
    return (len(r.double_seq()),)


def odometry_reader():
    """Reads nav_msgs/Odometry: (stamp ns, position, quaternion x-y-z-w, body velocity, body rates)."""
    return Repeating(_odometry_doubles, lambda t, d, _: (t, d[0:3], d[3:7], d[43:46], d[46:49]))


def joint_state_reader():
    """Reads sensor_msgs/JointState: (stamp ns, position, effort)."""
    return Repeating(_joint_state_doubles, lambda t, d, n: (t, d[: n[0]], d[n[0] + n[1] :]))


def stamped_reader(count):
    """Reads a header and ``count`` doubles: (stamp ns, the doubles)."""
    return Repeating(_stamped_doubles(count), lambda t, d, _: (t, d))


def array_reader():
    """Reads std_msgs/Float64MultiArray (no header): its data."""
    return Repeating(_array_doubles, lambda t, d, _: d, stamped=False)
