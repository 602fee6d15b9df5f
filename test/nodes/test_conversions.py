"""Message conversions, without rclpy.init."""

import math

import pytest

from quadftc_ros.core.control.references import Reference
from quadftc_ros.core.faults.timeline import FaultSchedule
from quadftc_ros.core.vehicle.geometry import THESIS_GEOMETRY, preset
from quadftc_ros.core.vehicle.model import TrueState
from quadftc_ros.core.vehicle.state import VehicleState
from quadftc_ros.nodes.conversions import (
    odometry_from_state,
    pose_from_reference,
    reference_from_pose,
    rotor_message,
    rotor_values,
    schedule_message,
    timeline_from_message,
)


@pytest.mark.parametrize("model", ["simplified", "rigid_body"])
def test_odometry_round_trip(model):
    ps = TrueState.initial((1.0, -2.0, 3.0), (0.3, -0.1, 0.2), (0.4, -0.3, 1.1), (0.2, -0.5, 0.7), model)
    s = ps.to_vector()
    msg = odometry_from_state(12_345_000_000, ps)
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 345_000_000
    assert msg.header.frame_id == "world" and msg.child_frame_id == "base_link"
    st = VehicleState.from_odometry(msg)
    assert st.t == pytest.approx(12.345)
    assert st.position == pytest.approx(s[0:3], abs=1e-12)
    assert st.velocity == pytest.approx(s[3:6], abs=1e-12)
    assert st.euler == pytest.approx(s[6:9], abs=1e-12)
    # body rates on the wire, Euler rates back, whichever the model keeps
    assert st.euler_rates == pytest.approx(ps.euler_rates(), abs=1e-12)
    assert st.euler_rates == pytest.approx((0.2, -0.5, 0.7), abs=1e-12)


def test_level_body_twist_equals_world_velocity():
    msg = odometry_from_state(0, TrueState.initial(velocity=(1.0, 2.0, 3.0)))
    t = msg.twist.twist.linear
    assert (t.x, t.y, t.z) == pytest.approx((1.0, 2.0, 3.0))
    q = msg.pose.pose.orientation
    assert (q.x, q.y, q.z, q.w) == pytest.approx((0, 0, 0, 1))


def test_non_finite_odometry_is_refused():
    msg = odometry_from_state(0, TrueState.initial())
    msg.pose.pose.position.z = math.nan
    with pytest.raises(ValueError, match="non-finite"):
        VehicleState.from_odometry(msg)


def test_rotor_message_validation():
    names = THESIS_GEOMETRY.names
    msg = rotor_message(0, (1.0, 2.0, 3.0, 4.0), names)
    assert list(msg.name) == ["rotor_1", "rotor_2", "rotor_3", "rotor_4"]
    assert rotor_values(msg, names) == (1.0, 2.0, 3.0, 4.0)
    msg.effort = [1.0, 2.0]
    with pytest.raises(ValueError, match="4 effort values"):
        rotor_values(msg, names)
    msg.effort = [1.0, 2.0, math.inf, 4.0]
    with pytest.raises(ValueError, match="non-finite"):
        rotor_values(msg, names)
    hexa = preset("hexa_x").names
    msg = rotor_message(0, (1.0,) * 6, hexa)
    assert rotor_values(msg, hexa) == (1.0,) * 6
    with pytest.raises(ValueError, match="6 effort values"):
        rotor_values(rotor_message(0, (1.0,) * 4, names), hexa)


def test_schedule_message_round_trip():
    sched = FaultSchedule.from_dicts(
        [
            {"time": 10.0, "type": "rotor_loss", "rotors": [2, 3], "effectiveness": 0.2},
            {"time": 12.5, "type": "uncertainty", "mass_scale": 0.5},
        ]
    )
    tl = timeline_from_message(schedule_message(sched.timeline), 4)
    assert tl == list(sched.timeline)
    hexa = FaultSchedule.from_dicts(
        [{"time": 1e-9 * 123_456_789_013, "type": "rotor_loss", "rotors": [6], "effectiveness": 0.5}], n_rotors=6
    )
    tl = timeline_from_message(schedule_message(hexa.timeline), 6)
    assert tl == list(hexa.timeline) and tl[1][0] == 123_456_789_013  # integer ns, exactly


def test_reference_pose_round_trip():
    ref = Reference((2.0, 0.1, -0.2, 0.3))
    back = reference_from_pose(pose_from_reference(0, ref))
    assert back.value == pytest.approx(ref.value, abs=1e-12)


def test_recorder_stamp_peek_matches_deserialization():
    from rclpy.serialization import serialize_message

    from quadftc_ros.nodes.recorder import _peek_stamp

    for t_ns in (0, 1_000_000, 12_345_678_901, 2**31 * 1_000_000_000 - 1):
        msg = odometry_from_state(t_ns, TrueState.initial())
        assert _peek_stamp(serialize_message(msg)) == t_ns
