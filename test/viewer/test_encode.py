"""The views' CDR bytes (viewer/encode.py) are, byte for byte, what the rosbags library serializes
for the same fields: every view of a trial's worth of states (the path from 1 to 600 points), a
view of every marker kind, and messages with every field of both types set (strings of odd
lengths, so that each alignment falls differently), and the defaults of empty dicts."""

import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.vehicle.frames import euler_to_quaternion
from quadftc_ros.viewer.encode import marker_array, tf_message
from quadftc_ros.viewer.scene import Frame
from quadftc_ros.viewer.standard import MARKERS_TYPE, TF_TYPE, StandardViews

STORE = get_typestore(Stores.ROS2_JAZZY)
_DTYPES = {"uint8": "uint8", "float32": "float32", "float64": "float64", "int32": "int32", "uint32": "uint32"}


def _rosbags(typename, fields):
    """A rosbags message of ``typename`` from a dict of its fields (defaults where not given),
    built field by field from the type store's definitions: the reference the encoder is held to."""
    _, defs = STORE.fielddefs[typename]
    kwargs = {}
    for name, (kind, sub) in defs:
        value = fields.get(name)
        if kind == Nodetype.NAME:
            kwargs[name] = _rosbags(sub, value or {})
        elif kind == Nodetype.BASE:
            base = sub[0]
            default = "" if base == "string" else False if base == "bool" else 0.0 if base.startswith("float") else 0
            kwargs[name] = value if value is not None else default
        else:
            (element_kind, element), _ = sub
            assert kind == Nodetype.SEQUENCE  # (the two types have no fixed-length arrays)
            if element_kind == Nodetype.NAME:
                kwargs[name] = [_rosbags(element, v) for v in value or ()]
            else:
                kwargs[name] = np.array(value or [], dtype=_DTYPES[element[0]])
    return STORE.types[typename](**kwargs)


def _reference(typename, fields):
    return bytes(STORE.serialize_cdr(_rosbags(typename, fields), typename))


def test_every_view_of_a_flight_is_the_bytes_rosbags_writes():
    sc = load_scenario("flight_quad_x_rotor1_loss50")
    v = StandardViews(Frame.of(sc.vehicle.geometry), 30.0, hover=sc.vehicle.hover_thrust / 4)
    v.set_reference((0.5, -0.25, 1.0))
    checked = 0
    for k in range(0, 25_000, 7):  # sim ms; the decimation keeps about one in 33
        t = k / 1000
        v.set_thrust([1.5 + math.sin(t + i) for i in range(4)])
        if k > 10_000:
            v.set_effectiveness([0.5, 1.0, 1.0, 1.0])
        drawn = v.state(k * 1_000_000, (math.sin(t), math.cos(t), 1.0 + 0.1 * t), euler_to_quaternion(0.1 * t, -0.2, t))
        if drawn is None:
            continue
        assert tf_message(drawn[0]) == _reference(TF_TYPE, drawn[0])
        assert marker_array(drawn[1]) == _reference(MARKERS_TYPE, drawn[1])
        checked, last = checked + 1, drawn
    assert checked > 700 and len(last[1]["markers"][5]["points"]) == 600  # the path at its bound


def test_altitude_only_reference_and_a_hexarotor_are_the_same_bytes():
    for name in ("ch4_rotor_3_loss50", "flight_hexa_x_rotor1_failure"):
        sc = load_scenario(name)
        n = sc.vehicle.geometry.count
        v = StandardViews(Frame.of(sc.vehicle.geometry), 30.0, hover=sc.vehicle.hover_thrust / n)
        v.set_reference((math.nan, math.nan, 1.0))
        v.set_thrust([float(i) for i in range(n)])
        drawn = v.state(123_456_789, (0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 1.0))
        assert len(drawn[1]["markers"]) == n + 3
        assert marker_array(drawn[1]) == _reference(MARKERS_TYPE, drawn[1])


@pytest.mark.parametrize("odd", [0, 1, 2, 3, 4, 5, 6, 7])
def test_every_field_set_with_strings_of_every_alignment(odd):
    s = "x" * odd
    header = {"stamp": {"sec": -3, "nanosec": 999_999_999}, "frame_id": s}
    full = {
        "header": header,
        "ns": s + "ns",
        "id": -7,
        "type": 11,
        "action": 2,
        "pose": {"position": {"x": 1.0, "y": -2.0, "z": 3.5}, "orientation": {"x": 0.5, "y": 0.5, "z": -0.5, "w": 0.5}},
        "scale": {"x": 0.1, "y": 0.2, "z": 0.3},
        "color": {"r": 0.1, "g": 0.2, "b": 0.3, "a": 0.4},
        "lifetime": {"sec": 1, "nanosec": 2},
        "frame_locked": True,
        "points": [{"x": float(i), "y": -float(i), "z": 0.5 * i} for i in range(odd)],
        "colors": [{"r": 0.5, "g": 0.25, "b": 0.125, "a": 1.0}] * (odd % 3),
        "texture_resource": s + "t",
        "texture": {"header": header, "format": "png" * (odd % 2), "data": list(range(odd))},
        "uv_coordinates": [{"u": 0.5, "v": 0.75}] * (odd % 4),
        "text": "é" * odd,  # two bytes in UTF-8 each: the length counts bytes
        "mesh_resource": s,
        "mesh_file": {"filename": s + "mesh", "data": [7] * odd},
        "mesh_use_embedded_materials": bool(odd % 2),
    }
    for fields in ({"markers": [full, {}, full]}, {"markers": [{}]}, {"markers": []}):
        assert marker_array(fields) == _reference(MARKERS_TYPE, fields)
    tf = {
        "transforms": [
            {
                "header": header,
                "child_frame_id": s + "child",
                "transform": {"translation": {"x": 1.0}, "rotation": {"w": 1.0}},
            },
            {},
        ]
        * (odd % 3)
    }
    assert tf_message(tf) == _reference(TF_TYPE, tf)
