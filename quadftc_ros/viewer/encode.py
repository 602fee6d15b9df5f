"""The standard views as CDR bytes (little endian, as a rosbag2 bag holds them), written with
``struct`` straight from the field dicts of viewer/standard.py.

The recorder draws a TFMessage and a MarkerArray 30 times a simulated second into the bag. Built
as rosbags message objects and serialized by rosbags, a MarkerArray with a 600-point path cost
about 1.9 ms (one nested object per point), a second of every 30 s trial spent on the lockstep
loop's thread; written here it costs a few percent of that. Only the two types the views use are
covered, with every field of each (what a field dict leaves out gets its type's default). The
tests hold these bytes equal to rosbags' serialization of the same fields.
"""

import struct

_HEADER = b"\x00\x01\x00\x00"  # CDR, little endian
_II = struct.Struct("<iI")
_I = struct.Struct("<I")
_III = struct.Struct("<iii")
_D3 = struct.Struct("<3d")
_D4 = struct.Struct("<4d")
_D7 = struct.Struct("<7d")
_F4 = struct.Struct("<4f")
_ORIGIN = {"position": {}, "orientation": {}}


class _Out:
    """A CDR body being written; alignment is relative to its start (after the encapsulation)."""

    __slots__ = ("buf",)

    def __init__(self):
        self.buf = bytearray(_HEADER)

    def align(self, n):
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += bytes(pad)

    def pack(self, s, *values):
        self.align(8 if s.format[-1] == "d" else 4)
        self.buf += s.pack(*values)

    def u32(self, v):
        self.align(4)
        self.buf += _I.pack(v)

    def boolean(self, v):
        self.buf.append(1 if v else 0)

    def string(self, s):
        data = s.encode()
        self.u32(len(data) + 1)  # the length counts the terminating NUL
        self.buf += data
        self.buf.append(0)

    def octets(self, data):
        self.u32(len(data))
        self.buf += bytes(data)

    def header(self, h):
        stamp = h.get("stamp", {})
        self.pack(_II, stamp.get("sec", 0), stamp.get("nanosec", 0))
        self.string(h.get("frame_id", ""))


def _xyz(p):
    return p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0)


def _xyzw(q):
    return q.get("x", 0.0), q.get("y", 0.0), q.get("z", 0.0), q.get("w", 0.0)


def _rgba(c):
    return c.get("r", 0.0), c.get("g", 0.0), c.get("b", 0.0), c.get("a", 0.0)


def tf_message(fields):
    """tf2_msgs/msg/TFMessage."""
    out = _Out()
    transforms = fields.get("transforms", ())
    out.u32(len(transforms))
    for t in transforms:
        out.header(t.get("header", {}))
        out.string(t.get("child_frame_id", ""))
        tr = t.get("transform", {})
        out.pack(_D7, *_xyz(tr.get("translation", {})), *_xyzw(tr.get("rotation", {})))
    return bytes(out.buf)


def _marker(out, m):
    out.header(m.get("header", {}))
    out.string(m.get("ns", ""))
    out.pack(_III, m.get("id", 0), m.get("type", 0), m.get("action", 0))
    pose = m.get("pose", _ORIGIN)
    out.pack(_D7, *_xyz(pose.get("position", {})), *_xyzw(pose.get("orientation", {})))
    out.pack(_D3, *_xyz(m.get("scale", {})))
    out.pack(_F4, *_rgba(m.get("color", {})))
    lifetime = m.get("lifetime", {})
    out.pack(_II, lifetime.get("sec", 0), lifetime.get("nanosec", 0))
    out.boolean(m.get("frame_locked", False))
    points = m.get("points", ())
    out.u32(len(points))
    if points:  # (8-aligned already: scale, color and lifetime are 40 bytes, then a bool and the count)
        out.buf += struct.pack(f"<{3 * len(points)}d", *(v for p in points for v in _xyz(p)))
    colors = m.get("colors", ())
    out.u32(len(colors))
    if colors:
        out.buf += struct.pack(f"<{4 * len(colors)}f", *(v for c in colors for v in _rgba(c)))
    out.string(m.get("texture_resource", ""))
    texture = m.get("texture", {})
    out.header(texture.get("header", {}))
    out.string(texture.get("format", ""))
    out.octets(texture.get("data", b""))
    uv = m.get("uv_coordinates", ())
    out.u32(len(uv))
    if uv:
        out.buf += struct.pack(f"<{2 * len(uv)}f", *(v for c in uv for v in (c.get("u", 0.0), c.get("v", 0.0))))
    out.string(m.get("text", ""))
    out.string(m.get("mesh_resource", ""))
    mesh = m.get("mesh_file", {})
    out.string(mesh.get("filename", ""))
    out.octets(mesh.get("data", b""))
    out.boolean(m.get("mesh_use_embedded_materials", False))


def marker_array(fields):
    """visualization_msgs/msg/MarkerArray."""
    out = _Out()
    markers = fields.get("markers", ())
    out.u32(len(markers))
    for m in markers:
        _marker(out, m)
    return bytes(out.buf)
