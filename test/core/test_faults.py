import json
import math

import pytest

from quadftc_ros.core.errors import FaultError
from quadftc_ros.core.faults.events import FaultEvent, parse_fault_command
from quadftc_ros.core.faults.state import FaultState
from quadftc_ros.core.faults.timeline import FaultSchedule, TimelineCursor

S = 1_000_000_000


def test_schedule_timeline_sets_values_in_order():
    sched = FaultSchedule.from_dicts(
        [
            {"time": 5.0, "type": "uncertainty", "mass_scale": 0.5},
            {"time": 10.0, "type": "rotor_loss", "rotors": [1, 3], "effectiveness": [0.5, 0.2]},
            {"time": 10.0, "type": "channel_loss", "channels": [4], "effectiveness": 0.8},
            {"time": 20.0, "type": "clear"},
        ]
    )
    assert sched.state_at(0) == FaultState()
    assert sched.state_at(5 * S).mass_scale == 0.5
    s10 = sched.state_at(10 * S)
    assert s10.rotor_effectiveness == (0.5, 1.0, 0.2, 1.0)
    assert s10.channel_effectiveness == (1.0, 1.0, 1.0, 0.8)
    assert s10.mass_scale == 0.5 and s10.inertia_scale == 1.0
    assert sched.state_at(10 * S - 1).rotor_effectiveness == (1.0,) * 4
    assert sched.state_at(25 * S) == FaultState()
    assert sched.first_fault_ns == 5 * S


def test_cursor_walks_the_timeline():
    sched = FaultSchedule.from_dicts([{"time": 0.002, "type": "rotor_loss", "rotors": [2], "effectiveness": 0.5}])
    cur = TimelineCursor(sched.timeline)
    states = [cur.advance(k * 1_000_000).rotor_effectiveness[1] for k in range(4)]
    assert states == [1.0, 1.0, 0.5, 0.5]


@pytest.mark.parametrize(
    "event, message",
    [
        ({"time": 1, "type": "rotor_loss", "rotors": [5], "effectiveness": 0.5}, "integers 1..4"),
        ({"time": 1, "type": "rotor_loss", "rotors": [0], "effectiveness": 0.5}, "integers 1..4"),
        ({"time": 1, "type": "rotor_loss", "rotors": [], "effectiveness": 0.5}, "non-empty list"),
        ({"time": 1, "type": "rotor_loss", "rotors": [1, 1], "effectiveness": 0.5}, "lists 1 twice"),
        ({"time": 1, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.0}, r"in \(0, 1\]"),
        ({"time": 1, "type": "rotor_loss", "rotors": [1], "effectiveness": 1.5}, r"in \(0, 1\]"),
        ({"time": 1, "type": "rotor_loss", "rotors": [1], "effectiveness": -0.2}, r"in \(0, 1\]"),
        ({"time": 1, "type": "rotor_loss", "rotors": [1], "effectiveness": math.nan}, r"in \(0, 1\]"),
        ({"time": 1, "type": "rotor_loss", "rotors": [1], "effectiveness": "half"}, "must be a number"),
        ({"time": 1, "type": "rotor_loss", "rotors": [1, 2], "effectiveness": [0.5]}, "1 values for 2 rotors"),
        ({"time": -1, "type": "clear"}, "'time' must be a number of seconds"),
        ({"time": math.inf, "type": "clear"}, "'time' must be a number of seconds"),
        ({"time": 1, "type": "explode"}, "'type' must be one of"),
        ({"time": 1, "type": "clear", "rotor": [1]}, "unknown key"),
        ({"time": 1, "type": "clear", "rotors": [0]}, "'rotors'"),
        ({"time": 1, "type": "uncertainty"}, "needs 'mass_scale'"),
        ({"time": 1, "type": "uncertainty", "mass_scale": -0.5}, "'mass_scale' must be in"),
        ({"time": 1, "type": "uncertainty", "inertia_scale": math.nan}, "'inertia_scale' must be in"),
        ({"type": "clear"}, "'time' \\(s\\) is required"),
        ([1, 2], "expected a mapping"),
    ],
)
def test_bad_events_are_refused_with_reason(event, message):
    with pytest.raises(FaultError, match=message):
        FaultEvent.from_dict(event)


def test_events_out_of_order_are_refused():
    with pytest.raises(FaultError, match="earlier than the event before it"):
        FaultSchedule.from_dicts([{"time": 10, "type": "clear"}, {"time": 5, "type": "clear"}])


def test_fault_commands_json_and_yaml():
    now = 3 * S
    e = parse_fault_command('{"type": "rotor_loss", "rotors": [2], "effectiveness": 0.4}', now)
    assert e.time_ns == now and e.targets == (2,) and e.values == (0.4,)
    e = parse_fault_command("{type: channel_loss, channels: [1, 2], effectiveness: 0.5, time: 4.5}", now)
    assert e.time_ns == 4_500_000_000
    e = parse_fault_command("type: clear", now)
    assert e.kind == "clear"
    assert FaultEvent.from_dict(json.loads(json.dumps(e.to_dict()))) == e


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty"),
        ("{not json: [", "neither JSON nor YAML"),
        ("42", "expected a mapping"),
        ('{"type": "rotor_loss", "rotors": [1], "effectiveness": 0.5, "time": 1.0}', "before the current sim time"),
        ("x" * 5000, "longer than 4096"),
    ],
)
def test_bad_fault_commands(text, message):
    with pytest.raises(FaultError, match=message):
        parse_fault_command(text, 2 * S)


def test_fault_state_row_round_trip():
    fs = FaultState((0.5, 1, 1, 0.2), (1, 0.5, 1, 1), 0.5, 0.8)
    assert FaultState.from_row(fs.to_row(), 4) == fs


def test_a_change_requested_for_a_step_already_taken_applies_at_the_next_one_and_says_so():
    from quadftc_ros.core.faults.timeline import merge_late

    ms = 1_000_000
    healthy = FaultSchedule().timeline
    late = FaultSchedule.from_dicts([{"time": 0.003, "type": "rotor_loss", "rotors": [2], "effectiveness": 0.5}])
    merged, slipped = merge_late(healthy, late.timeline, 7 * ms)
    assert slipped == [(3 * ms, 7 * ms)]
    assert [t for t, _ in merged] == [0, 7 * ms]
    assert merged[1][1] == late.state_at(3 * ms)
    # on time (or in the future): the request as it is, nothing late
    assert merge_late(healthy, late.timeline, 3 * ms) == (list(late.timeline), [])
    assert merge_late(healthy, late.timeline, 0) == (list(late.timeline), [])
    # a past that is already what the request says is not late
    assert merge_late(late.timeline, late.timeline, 9 * ms) == (list(late.timeline), [])
    # a late change is said once: the next update (a second fault, asked for late too) names only
    # the new one, not the first again (it was applied at 7 ms; the plant warned about it then)
    both = FaultSchedule.from_dicts(
        [
            {"time": 0.003, "type": "rotor_loss", "rotors": [2], "effectiveness": 0.5},
            {"time": 0.008, "type": "rotor_loss", "rotors": [3], "effectiveness": 0.5},
        ]
    )
    merged2, slipped2 = merge_late(merged, both.timeline, 12 * ms)
    assert slipped2 == [(8 * ms, 12 * ms)]
    assert [t for t, _ in merged2] == [0, 7 * ms, 12 * ms]
    assert merge_late(merged2, both.timeline, 20 * ms)[1] == []  # and nothing at all once both are in


@pytest.mark.parametrize(
    "index, value, names",
    [
        (0, -1.0, "rotor effectiveness 1"),
        (8, 0.0, "mass_scale"),
        (4, 0.0, "channel effectiveness 1"),
        (9, 20.0, "inertia_scale"),
        (10, 2.0, "annunciated effectiveness 1"),
    ],
)
def test_a_forged_schedule_row_out_of_range_is_refused(index, value, names):
    from quadftc_ros.core.faults.timeline import timeline_from_rows, timeline_to_rows

    rows = timeline_to_rows(FaultSchedule().timeline)
    rows[1 + index] = value
    with pytest.raises(FaultError, match=names):
        timeline_from_rows(rows, 4)
