"""The fault kinds beyond a constant loss (the thesis' future work, Sec. 7.3): each checked
against what it must do physically, in the offline engine (the ROS graph runs the same Plant;
test_graph checks that the two agree)."""

import math
import statistics

import pytest

from quadftc_ros.core.errors import FaultError
from quadftc_ros.core.faults.events import MAX_SWITCHES, parse_fault_command
from quadftc_ros.core.faults.state import HELD, unit_random
from quadftc_ros.core.faults.timeline import FaultSchedule, entry_at, merge_late, timeline_from_rows, timeline_to_rows
from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.sim.engine import run_offline

S = 1_000_000_000
RATE = 1000  # ch4 scenarios step at 1 kHz


def run(events, duration=4.0, name="ch4_fault_free", **over):
    sc = load_scenario(name, {"duration": duration, "events": events, **over})
    result, trace = run_offline(sc)
    return sc, result, trace


def commanded(sc, trace, k):
    """Rotor forces the controller asked for at step k (the thesis vehicle has no limits: the
    allocation of the recorded wrench)."""
    geo = sc.vehicle.geometry
    w = [trace[c][k] for c in ("thrust", "mx", "my", "mz")]
    return geo.allocate((w[0], w[1] / geo.scales[0], w[2] / geo.scales[1], w[3] / geo.scales[2]))


def delivered(trace, rotor, k):
    """Thrust rotor ``rotor`` produced over step k (recorded with the state after it)."""
    return trace[f"f{rotor}"][k + 1]


def test_a_stuck_rotor_delivers_its_thrust_whatever_it_is_commanded():
    sc, _, tr = run([{"time": 1.0, "type": "rotor_stuck", "rotors": [2], "thrust": 3.0}])
    k0 = 1 * RATE
    after = range(k0, len(tr) - 1)
    assert all(delivered(tr, 2, k) == 3.0 for k in after)
    cmd = [commanded(sc, tr, k)[1] for k in after]
    assert statistics.pstdev(cmd) > 0.01  # the controller did ask for other thrusts
    assert delivered(tr, 2, k0 - 1) != 3.0


def test_a_rotor_stuck_without_a_thrust_keeps_the_one_it_had_when_it_stuck():
    _, _, tr = run([{"time": 1.0, "type": "rotor_stuck", "rotors": [3]}, {"time": 2.0, "type": "clear"}])
    k0, k1 = 1 * RATE, 2 * RATE
    held = delivered(tr, 3, k0 - 1)
    assert all(delivered(tr, 3, k) == held for k in range(k0, k1))
    assert delivered(tr, 3, k1) != held  # cleared: it follows its command again


def test_a_floating_rotor_draws_a_seeded_thrust_in_its_range_that_no_command_changes():
    ev = [{"time": 0.5, "type": "rotor_float", "rotors": [1], "low": 1.0, "high": 3.0, "seed": 9}]
    _, _, a = run(ev)
    _, _, b = run(ev, name="ch4_rotor_3_loss50")  # other faults, other commands: the same draws
    k0 = RATE // 2
    fa = [delivered(a, 1, k) for k in range(k0, len(a) - 1)]
    assert fa == [delivered(b, 1, k) for k in range(k0, len(b) - 1)]
    assert all(1.0 <= f < 3.0 for f in fa)
    # uniform on [1, 3): mean 2, standard deviation 2 / sqrt(12); 3,500 draws: 5 sigma of the mean
    assert statistics.fmean(fa) == pytest.approx(2.0, abs=5 * (2 / math.sqrt(12)) / math.sqrt(len(fa)))
    assert statistics.pstdev(fa) == pytest.approx(2 / math.sqrt(12), rel=0.05)
    _, _, c = run([{**ev[0], "seed": 10}])
    assert [delivered(c, 1, k) for k in range(k0, len(c) - 1)] != fa


def test_unit_random_depends_on_seed_rotor_and_step_only():
    draws = [unit_random(5, r, k) for r in range(3) for k in range(2000)]
    assert draws == [unit_random(5, r, k) for r in range(3) for k in range(2000)]
    assert len(set(draws)) == len(draws) and all(0.0 <= d < 1.0 for d in draws)


def test_a_degradation_ramp_is_linear_and_hits_its_target_at_the_stated_time():
    ev = [{"time": 1.0, "type": "rotor_degradation", "rotors": [4], "effectiveness": 0.25, "duration": 1.5}]
    sc, _, tr = run(ev)
    for k in range(len(tr)):
        t = k / RATE
        want = 1.0 if t < 1.0 else 0.25 if t >= 2.5 else 1.0 - 0.75 * (t - 1.0) / 1.5
        assert tr["b4"][k] == pytest.approx(want, abs=1e-12), t
    assert tr["b4"][int(2.5 * RATE)] == 0.25 and tr["b4"][int(2.5 * RATE) - 1] > 0.25
    for k in (int(1.2 * RATE), int(2.0 * RATE), int(3.0 * RATE)):  # F = b(t_k) F_cmd over the step
        assert delivered(tr, 4, k) == pytest.approx(tr["b4"][k] * commanded(sc, tr, k)[3], rel=1e-12)


def test_a_ramp_starts_from_where_an_earlier_ramp_has_got_to():
    sched = FaultSchedule.from_dicts(
        [
            {"time": 1.0, "type": "rotor_degradation", "rotors": [1], "effectiveness": 0.0, "duration": 2.0},
            {"time": 2.0, "type": "rotor_degradation", "rotors": [1], "effectiveness": 1.0, "duration": 1.0},
        ]
    )
    assert sched.state_at(2 * S).rotor_effectiveness[0] == pytest.approx(0.5)
    assert sched.state_at(int(2.5 * S)).rotor_effectiveness[0] == pytest.approx(0.75)
    assert sched.state_at(3 * S).rotor_effectiveness[0] == 1.0


@pytest.mark.parametrize("period,duty", [(0.2, 0.25), (0.05, 0.5), (1.0, 0.9)])
def test_an_intermittent_faults_on_time_matches_its_duty_cycle_within_one_step(period, duty):
    ev = {
        "time": 0.5,
        "type": "intermittent",
        "fault": {"type": "rotor_loss", "rotors": [1], "effectiveness": 0.4},
        "period": period,
        "duty": duty,
        "until": 3.5,
    }
    _, _, tr = run([ev])
    on = [tr["b1"][k] == 0.4 for k in range(len(tr))]
    assert not any(on[: RATE // 2]) and not any(on[int(3.5 * RATE) :])
    runs, k = [], 0  # lengths of the on stretches, in steps
    while k < len(on):
        if on[k]:
            j = k
            while j < len(on) and on[j]:
                j += 1
            runs.append(j - k)
            k = j
        k += 1
    assert len(runs) == round(3.0 / period)
    assert all(abs(r - duty * period * RATE) <= 1 for r in runs)


def test_seeded_random_intermittence_is_reproducible_and_switches_where_the_schedule_says():
    ev = {
        "time": 0.2,
        "type": "intermittent",
        "fault": {"type": "rotor_failure", "rotors": [2]},
        "period": 0.1,
        "duty": 0.3,
        "until": 3.0,
        "seed": 4,
    }
    a = FaultSchedule.from_dicts([ev]).timeline
    assert a == FaultSchedule.from_dicts([ev]).timeline
    assert a != FaultSchedule.from_dicts([{**ev, "seed": 5}]).timeline
    times = [t for t, _ in a[1:]]
    spans = [b - t for t, b in zip(times, times[1:])]
    assert len(set(spans)) > 10  # random, not periodic
    _, _, tr = run([ev])
    for t_ns, state in a:  # the plant switches on the first step at or after each switch
        k = -(-t_ns * RATE // S)
        if k < len(tr):
            assert tr["b2"][k] == state.rotor_effectiveness[1]
    assert a[-1][0] == 3 * S and a[-1][1].rotor_effectiveness == (1.0,) * 4


def test_annunciated_kinds_tell_the_controller_side_what_it_can_use():
    sched = FaultSchedule.from_dicts(
        [
            {"time": 1.0, "type": "rotor_stuck", "rotors": [1], "annunciated": True},
            {"time": 1.0, "type": "rotor_float", "rotors": [2], "low": 0, "high": 1, "annunciated": False},
            {
                "time": 1.0,
                "type": "rotor_degradation",
                "rotors": [3],
                "effectiveness": 0.5,
                "duration": 1.0,
                "annunciated": True,
            },
        ]
    )
    s = sched.state_at(int(1.5 * S))
    assert s.known_effectiveness == (0.0, 1.0, 0.75, 1.0)  # stuck: unusable; float: silent; ramp: followed
    assert s.rotor_effectiveness == (0.0, 0.0, 0.75, 1.0)
    assert sched.state_at(3 * S).known_effectiveness == (0.0, 1.0, 0.5, 1.0)


def test_timeline_rows_carry_modes_and_ramps_and_older_rows_still_read():
    sched = FaultSchedule.from_dicts(
        [
            {"time": 1.0, "type": "rotor_stuck", "rotors": [1]},
            {"time": 1.5, "type": "rotor_float", "rotors": [2, 3], "low": [0.5, 1.0], "high": 2.0, "seed": 77},
            {"time": 2.0, "type": "rotor_degradation", "rotors": [4], "effectiveness": 0.3, "duration": 0.7},
        ]
    )
    tl = sched.timeline
    assert timeline_from_rows(timeline_to_rows(tl), 4) == list(tl)
    plain = FaultSchedule.from_dicts([{"time": 1.0, "type": "rotor_loss", "rotors": [2], "effectiveness": 0.5}])
    old = []  # the layout before modes and ramps: t, b1..b4, c1..c4, mass, inertia, k1..k4
    for t, s in plain.timeline:
        old += [float(t), *s.to_row()[:14]]
    assert timeline_from_rows(old, 4, columns=15) == list(plain.timeline)


def test_a_late_ramp_keeps_its_own_clock():
    """A degradation that reaches the plant after it began is applied from the next step on, at
    the value it has reached by then (its times are absolute), and reported late."""
    requested = FaultSchedule.from_dicts(
        [{"time": 1.0, "type": "rotor_degradation", "rotors": [1], "effectiveness": 0.0, "duration": 1.0}]
    ).timeline
    healthy = FaultSchedule().timeline
    merged, late = merge_late(healthy, requested, int(1.5 * S))
    assert late == [(1 * S, int(1.5 * S))]
    assert entry_at(merged, int(1.5 * S)).at(int(1.5 * S)).rotor_effectiveness[0] == pytest.approx(0.5)


FAIL1 = '"fault": {"type": "rotor_failure", "rotors": [1]}'


def intermittent(rest, fault=FAIL1):
    return '{"type": "intermittent", ' + fault + ", " + rest + "}"


@pytest.mark.parametrize(
    "command, names",
    [
        ('{"type": "rotor_stuck", "rotors": [1], "thrust": -1}', "'thrust' must be in [0, 1000]"),
        ('{"type": "rotor_stuck", "rotors": [1], "thrust": [1, 2]}', "'thrust' has 2 values for 1 rotors"),
        ('{"type": "rotor_float", "rotors": [1], "low": 2, "high": 1}', "'high' must be at least 'low'"),
        ('{"type": "rotor_float", "rotors": [1], "high": 1}', "'low' (N) is required"),
        ('{"type": "rotor_float", "rotors": [1], "low": 0, "high": 1, "seed": 1.5}', "'seed' must be an integer"),
        ('{"type": "rotor_degradation", "rotors": [1], "effectiveness": 0.5}', "'duration' is required"),
        ('{"type": "rotor_degradation", "rotors": [1], "effectiveness": 0.5, "duration": 0}', "'duration' must be"),
        ('{"type": "rotor_degradation", "rotors": [1], "effectiveness": 1.5, "duration": 1}', "must be in [0, 1]"),
        (intermittent('"period": 1, "duty": 0.5, "until": 9', '"fault": {"type": "clear"}'), "'fault' must be a"),
        (intermittent('"period": 1, "duty": 1, "until": 9'), "'duty' must be in (0, 1)"),
        (intermittent('"period": 1, "duty": 0.5, "until": 0'), "'until' (0 s) must be after"),
        (
            intermittent('"period": 1, "duty": 0.5, "until": 9', '"fault": {"type": "rotor_failure", "rotors": [9]}'),
            "'rotors' entries must be integers 1..4",
        ),
        (
            intermittent('"period": 1, "duty": 0.5, "until": 9', '"fault": {"type": "rotor_loss", "time": 3}'),
            "no 'time' here",
        ),
        (intermittent('"period": 0.001, "duty": 0.5, "until": 9'), f"at most {MAX_SWITCHES}"),
        (intermittent('"period": 1e-6, "duty": 0.5, "until": 9, "seed": 1'), f"more than {MAX_SWITCHES} switches"),
    ],
)
def test_bad_commands_of_the_new_kinds_are_refused_naming_the_key(command, names):
    with pytest.raises(FaultError) as exc:
        parse_fault_command(command, 0)
    assert names in str(exc.value) and len(str(exc.value)) < 400


def test_every_kind_round_trips_through_its_dict():
    events = [
        {"time": 1.0, "type": "rotor_stuck", "rotors": [1]},
        {"time": 1.0, "type": "rotor_stuck", "rotors": [2], "thrust": 1.5, "annunciated": True},
        {"time": 1.0, "type": "rotor_float", "rotors": [3], "low": 0.5, "high": 2.0, "seed": 3},
        {"time": 1.0, "type": "rotor_degradation", "rotors": [4], "effectiveness": 0.2, "duration": 2.0},
        {
            "time": 2.0,
            "type": "intermittent",
            "fault": {"type": "rotor_stuck", "rotors": [1], "thrust": 0.0},
            "period": 0.5,
            "duty": 0.2,
            "until": 4.0,
            "seed": 8,
        },
    ]
    sched = FaultSchedule.from_dicts(events)
    again = FaultSchedule.from_dicts([e.to_dict() for e in sched.events])
    assert again.timeline == sched.timeline
    assert sched.events[0].values == (HELD,)
    # an intermittent fault counts as its switches (the injector's max_events)
    assert len(sched) == 4 + FaultSchedule.size(sched.events[4])


def test_a_quadrotor_told_its_rotor_is_stuck_holds_position_with_yaw_given_up():
    """Rotor 1 stuck at 2.0 N (hover share 1.5 N): with the stuck thrust known, the other three
    rotors can still give the thrust and both tilt moments exactly (yaw given up), so the position
    error goes to 0; told nothing, the allocator's wrench is off by the stuck rotor's and it does not."""
    annunciated, tr = run_offline(load_scenario("flight_quad_x_rotor1_stuck2n_annunciated"))
    ev = [{"time": 5.0, "type": "rotor_stuck", "rotors": [1], "thrust": 2.0}]
    silent, _ = run_offline(load_scenario("flight_quad_x_rotor1_stuck2n_annunciated", {"events": ev}))
    assert annunciated["position"]["final_error_m"] < 1e-3 and silent["position"]["final_error_m"] > 0.1
    assert not annunciated["diverged"] and abs(tr["yaw"][-1]) > 0.1  # it turns: yaw is what it gives up
    assert all(f == 2.0 for f in tr["f1"][5001:])
