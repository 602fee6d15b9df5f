"""The standard ROS views of a trial, as plain numbers (no rclpy, no rosbags): the transform of the
body in the world (REP-105: ``world`` -> ``base_link``, the frames of /quadftc/odom) and
visualization markers (one thrust arrow per rotor, the arms, the reference, the path flown).

``StandardViews`` keeps the newest thrusts, reference and effectiveness and, for each state it is
given that the sim-time decimation keeps, returns the two messages as nested dicts of their fields
(``TFMessage`` and ``MarkerArray``). ``to_rclpy`` fills them into rclpy messages (the views node,
live) and viewer/encode.py writes them as CDR bytes (the recorder, into the bag), so rviz2 and
Foxglove show the same live and from the bag. Marker stamps are sim time.
"""

import math
from collections import deque

from .scene import ARROW_M_PER_N, Decimator, display_limits, rotor_colours

TF_TYPE = "tf2_msgs/msg/TFMessage"
MARKERS_TYPE = "visualization_msgs/msg/MarkerArray"
NS = "quadftc"
ARROW, SPHERE, LINE_STRIP, LINE_LIST = 0, 2, 4, 5  # visualization_msgs/Marker types
ADD = 0
SHAFT_M, HEAD_M = 0.012, 0.03  # arrow shaft and head diameter
REFERENCE_M = 0.08  # diameter of the reference sphere
LINE_M = 0.01  # width of the path and the arms
REFERENCE_RGBA = (0.2, 0.4, 1.0, 0.7)
PATH_RGBA = (0.9, 0.9, 0.9, 1.0)
ARMS_RGBA = (0.3, 0.3, 0.3, 1.0)


def _stamp(t_ns):
    return {"sec": int(t_ns // 1_000_000_000), "nanosec": int(t_ns % 1_000_000_000)}


def _header(t_ns, frame_id):
    return {"stamp": _stamp(t_ns), "frame_id": frame_id}


def _point(p):
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _rgba(c):
    return {"r": float(c[0]), "g": float(c[1]), "b": float(c[2]), "a": float(c[3])}


def transform(t_ns, position, quaternion, frame_id="world", child_frame_id="base_link"):
    """A TFMessage with one transform: the body's pose in the world (quaternion x, y, z, w)."""
    x, y, z, w = quaternion
    return {
        "transforms": [
            {
                "header": _header(t_ns, frame_id),
                "child_frame_id": child_frame_id,
                "transform": {"translation": _point(position), "rotation": {"x": x, "y": y, "z": z, "w": w}},
            }
        ]
    }


def _marker(t_ns, frame_id, ident, kind, scale, rgba, points=(), position=(0.0, 0.0, 0.0), body=False):
    return {
        "header": _header(t_ns, frame_id),
        "ns": NS,
        "id": ident,
        "type": kind,
        "action": ADD,
        "pose": {"position": _point(position), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "scale": _point(scale),
        "color": _rgba(rgba),
        "frame_locked": body,  # drawn in base_link: moves with the transform of its own stamp
        "points": [_point(p) for p in points],
    }


class StandardViews:
    """The views of one vehicle. ``frame``: a scene.Frame (rotor positions, axes, limits);
    ``rate``: views per simulated second; ``path_points``: how many of the kept positions the path
    shows; ``hover``: per-rotor hover thrust, N (the colours' range where rotors are unlimited)."""

    def __init__(self, frame, rate, frame_id="world", child_frame_id="base_link", path_points=600, hover=1.0):
        self.frame = frame
        self.frame_id, self.child_frame_id = frame_id, child_frame_id
        self.decimator = Decimator(rate)
        self.path = deque(maxlen=int(path_points))
        self.lo, self.hi = display_limits(frame, hover)
        self.thrust = [0.0] * frame.count
        self.effectiveness = [1.0] * frame.count
        self.reference = None

    def set_thrust(self, thrust):
        if len(thrust) == self.frame.count:
            self.thrust = [float(f) for f in thrust]

    def set_effectiveness(self, effectiveness):
        if len(effectiveness) >= self.frame.count:
            self.effectiveness = [float(b) for b in effectiveness[: self.frame.count]]

    def set_reference(self, position):
        self.reference = tuple(float(v) for v in position)

    def state(self, t_ns, position, quaternion):
        """(TFMessage, MarkerArray) as dicts for the state at ``t_ns``, or None where the decimation
        drops it (or the state is not finite: a diverged trial's last states draw nothing)."""
        if not all(math.isfinite(v) for v in (*position, *quaternion)):
            return None
        if not self.decimator.keep(t_ns * 1e-9):
            return None
        self.path.append(tuple(position))
        return transform(t_ns, position, quaternion, self.frame_id, self.child_frame_id), self.markers(t_ns)

    def markers(self, t_ns):
        """Ids 0..N-1: the rotors' thrust arrows (base_link, ARROW_M_PER_N m per N along each thrust
        axis, coloured as the live view colours them); N: the arms; N+1: the path (world); N+2: the
        reference (world), where the controller has one."""
        n, body, world = self.frame.count, self.child_frame_id, self.frame_id
        colours = rotor_colours(self.thrust, self.lo, self.hi, self.effectiveness)
        out = []
        for i, (p, axis, f) in enumerate(zip(self.frame.positions, self.frame.axes, self.thrust)):
            f = f if math.isfinite(f) else 0.0
            tip = tuple(pk + ak * f * ARROW_M_PER_N for pk, ak in zip(p, axis))
            rgba = tuple(c / 255.0 for c in colours[i])
            out.append(_marker(t_ns, body, i, ARROW, (SHAFT_M, HEAD_M, HEAD_M), rgba, (p, tip), body=True))
        arms = [q for p in self.frame.positions for q in ((0.0, 0.0, 0.0), p)]
        out.append(_marker(t_ns, body, n, LINE_LIST, (LINE_M, 0.0, 0.0), ARMS_RGBA, arms, body=True))
        out.append(_marker(t_ns, world, n + 1, LINE_STRIP, (LINE_M, 0.0, 0.0), PATH_RGBA, list(self.path)))
        if self.reference is not None and math.isfinite(self.reference[2]) and self.path:
            # a controller that holds altitude only (the thesis' laws) has no x, y reference: the
            # sphere then sits at the body's own x, y
            here = self.path[-1]
            at = tuple(r if math.isfinite(r) else h for r, h in zip(self.reference, here))
            out.append(_marker(t_ns, world, n + 2, SPHERE, (REFERENCE_M,) * 3, REFERENCE_RGBA, position=at))
        return {"markers": out}


def to_rclpy(cls, fields):
    """An rclpy message of class ``cls`` from a dict of its fields (nested dicts for messages,
    lists of dicts for sequences of messages); fields not given keep their defaults."""
    import importlib

    msg = cls()
    slots = dict(zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES))
    for name, value in fields.items():
        if isinstance(value, dict):
            setattr(msg, name, to_rclpy(type(getattr(msg, name)), value))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            element = slots[name].value_type  # a sequence of messages: rosidl's NamespacedType
            sub = getattr(importlib.import_module(".".join(element.namespaces)), element.name)
            setattr(msg, name, [to_rclpy(sub, v) for v in value])
        else:
            setattr(msg, name, value)
    return msg
