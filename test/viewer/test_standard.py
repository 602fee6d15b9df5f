"""The standard ROS views (viewer/standard.py): the transform is the pose given, each rotor's arrow
is its thrust along its axis at 0.05 m/N, the decimation keeps the views the rate says, and the
bag's bytes (viewer/encode.py) and the rclpy messages of one view are the same message."""

import math

import pytest

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.vehicle.frames import euler_to_quaternion
from quadftc_ros.viewer.scene import ARROW_M_PER_N, FAILED, Frame
from quadftc_ros.viewer.standard import LINE_LIST, LINE_STRIP, SPHERE, StandardViews


def _views(name="flight_quad_x_rotor1_loss50", rate=30.0, **kw):
    sc = load_scenario(name)
    return sc, StandardViews(Frame.of(sc.vehicle.geometry), rate, hover=sc.vehicle.hover_thrust / 4, **kw)


def test_the_transform_is_the_pose_and_each_arrow_the_rotor_s_thrust_along_its_axis():
    sc, v = _views()
    v.set_thrust([1.0, 2.0, 3.0, 4.0])
    v.set_effectiveness([0.0, 1.0, 1.0, 1.0])  # rotor 1 failed: grey
    v.set_reference((1.0, -2.0, 3.0))
    q = euler_to_quaternion(0.1, -0.2, 0.3)
    tf, markers = v.state(2_500_000_000, (0.5, 0.25, 2.0), q)
    (t,) = tf["transforms"]
    assert t["header"] == {"stamp": {"sec": 2, "nanosec": 500_000_000}, "frame_id": "world"}
    assert t["child_frame_id"] == "base_link"
    assert t["transform"]["translation"] == {"x": 0.5, "y": 0.25, "z": 2.0}
    assert tuple(t["transform"]["rotation"][k] for k in "xyzw") == q
    m = markers["markers"]
    assert [x["id"] for x in m] == [0, 1, 2, 3, 4, 5, 6]
    for i, rotor in enumerate(sc.vehicle.geometry.rotors):
        base, tip = ((p["x"], p["y"], p["z"]) for p in m[i]["points"])
        assert base == pytest.approx(tuple(rotor.position), abs=0)
        arrow = [b - a for a, b in zip(base, tip)]
        assert math.dist(base, tip) == pytest.approx((i + 1) * ARROW_M_PER_N, rel=1e-12)
        assert arrow == pytest.approx([a * (i + 1) * ARROW_M_PER_N for a in rotor.axis], abs=1e-15)
        assert m[i]["header"]["frame_id"] == "base_link" and m[i]["frame_locked"] is True
    assert tuple(round(m[0]["color"][k] * 255) for k in "rgba") == FAILED
    assert m[1]["color"] != m[0]["color"]
    assert m[4]["type"] == LINE_LIST and len(m[4]["points"]) == 8  # one segment per arm
    assert m[5]["type"] == LINE_STRIP and m[5]["header"]["frame_id"] == "world"
    assert m[6]["type"] == SPHERE and m[6]["pose"]["position"] == {"x": 1.0, "y": -2.0, "z": 3.0}


def test_a_reference_of_altitude_only_sits_at_the_body_s_x_y_and_a_nan_state_draws_nothing():
    _, v = _views("ch4_rotor_3_loss50")
    v.set_reference((math.nan, math.nan, 1.0))
    assert v.state(0, (0.5, -0.5, math.nan), (0.0, 0.0, 0.0, 1.0)) is None
    _, markers = v.state(0, (0.5, -0.5, 0.8), (0.0, 0.0, 0.0, 1.0))
    assert markers["markers"][-1]["pose"]["position"] == {"x": 0.5, "y": -0.5, "z": 1.0}


def test_views_are_kept_by_sim_time_and_the_path_is_bounded():
    _, v = _views(rate=30.0, path_points=10)
    kept = [k for k in range(3001) if v.state(k * 1_000_000, (k * 1e-3, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0))]
    assert len(kept) == 3 * 30 + 1  # 3 s at 1 kHz: one per 1/30 s, the first at 0
    assert kept[:3] == [0, 34, 67] and all(b - a in (33, 34) for a, b in zip(kept, kept[1:]))
    path = v.markers(3_000_000_000)["markers"][5]["points"]
    assert len(path) == 10 and path[-1]["x"] == pytest.approx(3.0)


@pytest.mark.ros
def test_the_bag_s_bytes_and_the_rclpy_messages_of_one_view_are_the_same_message():
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    from quadftc_ros.viewer.encode import marker_array, tf_message
    from quadftc_ros.viewer.standard import to_rclpy

    _, v = _views()
    v.set_thrust([1.5, 2.5, 3.5, 4.5])
    v.set_reference((0.0, 0.0, 2.0))
    tf, markers = v.state(1_000_000, (0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 1.0))
    # compared as messages, both through the wire (colours are float32 there; Fast CDR leaves the
    # alignment padding unset, so not as bytes)
    back = deserialize_message(marker_array(markers), MarkerArray)
    assert back == deserialize_message(serialize_message(to_rclpy(MarkerArray, markers)), MarkerArray)
    assert [m.id for m in back.markers] == [0, 1, 2, 3, 4, 5, 6] and back.markers[6].pose.position.z == 2.0
    try:  # (the PyPI wheels have no tf2_msgs; test_encode.py holds /tf's bytes to rosbags')
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return
    t = deserialize_message(tf_message(tf), TFMessage)
    assert t == deserialize_message(serialize_message(to_rclpy(TFMessage, tf)), TFMessage)
    assert t.transforms[0].child_frame_id == "base_link" and t.transforms[0].transform.translation.z == 0.3
