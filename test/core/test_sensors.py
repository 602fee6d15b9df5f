"""The sensor model: seeded noise with the stated spread, sensor faults that do what they say, and
a noise-free sensor that changes nothing."""

import math
import statistics

import pytest

from quadftc_ros.core.errors import FaultError, ScenarioError
from quadftc_ros.core.faults.events import parse_fault_command
from quadftc_ros.core.faults.sensors import Sensor, SensorSettings
from quadftc_ros.core.faults.state import SENSOR_CHANNELS
from quadftc_ros.core.faults.timeline import FaultSchedule
from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.sim.engine import run_offline
from quadftc_ros.core.vehicle.frames import quaternion_to_euler
from quadftc_ros.core.vehicle.model import TrueState

S = 1_000_000_000
DT = 0.001
STATE = TrueState.initial((1.0, -2.0, 3.0), (0.1, 0.2, -0.3), (0.05, -0.04, 0.3), (0.01, 0.02, 0.03), "rigid_body")


def channels(values):
    """The 12 channels of an Odometry's numbers (angles back from the quaternion)."""
    pos, quat, vel, rates = values
    return (*pos, *vel, *quaternion_to_euler(*quat), *rates)


def series(settings, events=(), steps=2000):
    sensor = Sensor(settings, DT)
    sched = FaultSchedule.from_dicts(list(events))
    return [channels(sensor.measure(k, k * 1_000_000, STATE, sched.state_at(k * 1_000_000))) for k in range(steps)]


TRUE = channels(Sensor(SensorSettings(), DT).measure(0, 0, STATE, FaultSchedule().state_at(0)))


def test_white_noise_has_the_stated_standard_deviation_and_no_mean():
    s = SensorSettings(seed=2, position_noise=0.01, velocity_noise=0.05, attitude_noise_deg=0.5, rates_noise_dps=2.0)
    out = series(s, steps=4000)
    sigma = [0.01] * 3 + [0.05] * 3 + [math.radians(0.5)] * 3 + [math.radians(2.0)] * 3
    for c in range(12):
        err = [o[c] - TRUE[c] for o in out]
        assert statistics.fmean(err) == pytest.approx(0.0, abs=5 * sigma[c] / math.sqrt(len(err))), c
        assert statistics.pstdev(err) == pytest.approx(sigma[c], rel=0.05), c
    # independent channels: the x and y errors are uncorrelated (|r| < 5 / sqrt(n))
    ex, ey = ([o[c] - TRUE[c] for o in out] for c in (0, 1))
    assert abs(statistics.correlation(ex, ey)) < 5 / math.sqrt(len(ex))


def test_the_bias_walk_spreads_as_sqrt_time():
    """Across 300 seeds, the walk's bias after T s has standard deviation sigma * sqrt(T)."""
    ends = []
    healthy = FaultSchedule().state_at(0)
    for seed in range(300):
        sensor = Sensor(SensorSettings(seed=seed, position_walk=0.02), DT)
        for k in range(401):
            out = sensor.measure(k, k * 1_000_000, STATE, healthy)
        ends.append(out[0][0] - TRUE[0])
    # 300 samples: the sample deviation is within 15% of the true one with > 99% probability
    assert statistics.pstdev(ends) == pytest.approx(0.02 * math.sqrt(0.4), rel=0.15)


def test_same_seed_same_measurements_and_a_repeated_step_draws_nothing_new():
    s = SensorSettings(seed=7, position_noise=0.01, rates_walk_dps=1.0)
    assert series(s, steps=300) == series(s, steps=300)
    assert series(s, steps=300) != series(SensorSettings(seed=8, position_noise=0.01, rates_walk_dps=1.0), steps=300)
    sensor = Sensor(s, DT)
    healthy = FaultSchedule().state_at(0)
    first = [sensor.measure(k, k * 1_000_000, STATE, healthy) for k in range(10)]
    again = sensor.measure(9, 9_000_000, STATE, healthy)  # the plant re-offering step 9
    assert again == first[9]
    fresh = Sensor(s, DT)  # never asked twice: the repeat did not move the walk
    for k in range(11):
        last = fresh.measure(k, k * 1_000_000, STATE, healthy)
    assert sensor.measure(10, 10_000_000, STATE, healthy) == last


def test_bias_drift_freeze_and_dropout_do_what_they_say():
    events = [
        {"time": 0.2, "type": "sensor_bias", "channels": ["x", "roll"], "value": [0.5, 0.1]},
        {"time": 0.4, "type": "sensor_drift", "channels": ["vz"], "rate": 2.0},
        {"time": 0.6, "type": "sensor_freeze", "channels": ["p"]},
        {"time": 0.8, "type": "sensor_dropout", "channels": ["y"], "duration": 0.3},
    ]
    moving = [
        TrueState.initial((0.0, 0.001 * k, 0.0), (0, 0, 0), (0, 0, 0), (0.001 * k, 0, 0), "rigid_body")
        for k in range(1500)
    ]
    sensor = Sensor(SensorSettings(), DT)
    sched = FaultSchedule.from_dicts(events)
    out, truth = [], []
    for k, ps in enumerate(moving):
        out.append(channels(sensor.measure(k, k * 1_000_000, ps, sched.state_at(k * 1_000_000))))
        truth.append(channels(Sensor(SensorSettings(), DT).measure(0, 0, ps, FaultSchedule().state_at(0))))
    for k in range(1500):
        t = k * DT
        assert out[k][0] - truth[k][0] == pytest.approx(0.5 if t >= 0.2 else 0.0, abs=1e-12)
        assert out[k][6] - truth[k][6] == pytest.approx(0.1 if t >= 0.2 else 0.0, abs=1e-9)
        assert out[k][5] - truth[k][5] == pytest.approx(2.0 * max(0.0, t - 0.4), abs=1e-9)
    frozen_p = [o[9] for o in out[600:]]  # frozen from 0.6 s at what it reported at 0.599 s
    assert set(frozen_p) == {out[599][9]} and truth[1400][9] > out[599][9]
    assert {o[1] for o in out[800:1100]} == {out[799][1]}  # dropout: the last value repeats for 0.3 s
    assert out[1100][1] == pytest.approx(truth[1100][1], abs=1e-12)  # then fresh again


@pytest.mark.slow
def test_a_noise_free_sensor_changes_nothing_and_the_trace_keeps_the_true_state():
    base = load_scenario("flight_quad_x_rotor1_loss50", {"duration": 6.0})
    plain, _ = run_offline(base)
    quiet, _ = run_offline(load_scenario("flight_quad_x_rotor1_loss50", {"duration": 6.0, "sensor": {"seed": 4}}))
    assert quiet["final_error"] == plain["final_error"] and quiet["position"] == plain["position"]
    ev = [{"time": 1.0, "type": "sensor_bias", "channels": ["x"], "value": 0.2}]
    _, tr = run_offline(load_scenario("flight_quad_x_rotor1_loss50", {"duration": 15.0, "sensor": {}, "events": ev}))
    # the controller holds the measured x at the setpoint, so the true x (the trace's) settles at -0.2 m
    assert tr["x"][999] == pytest.approx(0.0, abs=1e-9) and tr["x"][-1] == pytest.approx(-0.2, abs=0.005)


def test_sensor_faults_need_a_sensor_section_and_bad_ones_are_refused():
    with pytest.raises(ScenarioError, match="needs a 'sensor' section"):
        load_scenario("ch4_fault_free", {"events": [{"time": 1, "type": "sensor_freeze", "channels": ["z"]}]})
    for text, names in [
        ('{"type": "sensor_bias", "channels": ["w"], "value": 1}', "'channels' entries must be one of x, y, z"),
        ('{"type": "sensor_bias", "channels": ["x", "x"], "value": 1}', "lists x twice"),
        ('{"type": "sensor_bias", "channels": ["x"]}', "'value' is required"),
        ('{"type": "sensor_drift", "channels": ["x"], "rate": 1e9}', "'rate' must be in [-1000, 1000]"),
        ('{"type": "sensor_dropout", "channels": ["x"]}', "'duration' is required"),
        ('{"type": "sensor_freeze", "channels": []}', "'channels' must be a non-empty list"),
        # a sensor fault's own end, and a clear of what it names
        (
            '{"type": "sensor_bias", "channels": ["x"], "value": 1, "time": 2, "until": 2}',
            "'until' (2 s) must be after",
        ),
        ('{"type": "sensor_freeze", "channels": ["x"], "until": -1}', "'until' must be in [0,"),
        (
            '{"type": "sensor_dropout", "channels": ["x"], "duration": 1, "until": 5}',
            "unknown key(s) for sensor_dropout",
        ),
        ('{"type": "clear", "sensors": ["w"]}', "'sensors' entries must be one of x, y, z"),
        ('{"type": "clear", "sensors": []}', "'sensors' must be a non-empty list"),
        ('{"type": "clear", "rotors": [5]}', "'rotors'"),
    ]:
        with pytest.raises(FaultError) as exc:
            parse_fault_command(text, 0)
        assert names in str(exc.value), str(exc.value)
    with pytest.raises(ScenarioError, match="sensor.position_noise"):
        load_scenario("ch4_fault_free", {"sensor": {"position_noise": -1}})


def test_a_sensor_fault_ends_at_its_until_and_a_clear_can_name_what_it_clears():
    from quadftc_ros.core.faults.events import FaultEvent
    from quadftc_ros.core.faults.state import SENSOR_BIAS, SENSOR_OK
    from quadftc_ros.core.faults.timeline import FaultSchedule

    sched = FaultSchedule(n_rotors=4)
    for d in (
        {"time": 1.0, "type": "sensor_bias", "channels": ["p", "z"], "value": [0.01, 0.2], "until": 3.0},
        {"time": 1.0, "type": "rotor_loss", "rotors": [1, 2], "effectiveness": 0.5, "annunciated": True},
        {"time": 4.0, "type": "sensor_drift", "channels": ["x"], "rate": 0.1},
        {"time": 5.0, "type": "clear", "sensors": ["x"]},
        {"time": 6.0, "type": "clear", "rotors": [2]},
    ):
        sched.add(FaultEvent.from_dict(d))
    p, z, x = (SENSOR_CHANNELS.index(c) for c in ("p", "z", "x"))
    at = sched.state_at

    def mode(t_ns, c):  # (no sensors tuple: every channel healthy)
        return (at(t_ns).sensors or ((SENSOR_OK, 0.0, 0),) * len(SENSOR_CHANNELS))[c][0]

    assert at(2 * S).sensors[p] == (SENSOR_BIAS, 0.01, 1 * S) and at(2 * S).sensors[z][:2] == (SENSOR_BIAS, 0.2)
    assert mode(3 * S, p) == mode(3 * S, z) == SENSOR_OK  # ended by itself at 'until'
    assert at(3 * S).rotor_effectiveness == (0.5, 0.5, 1.0, 1.0)  # the rotor faults go on
    assert mode(5 * S - 1, x) != SENSOR_OK and mode(5 * S, x) == SENSOR_OK
    assert at(5 * S).rotor_effectiveness == (0.5, 0.5, 1.0, 1.0)  # a sensor clear leaves the rotors
    assert at(6 * S).rotor_effectiveness == at(6 * S).known_effectiveness == (0.5, 1.0, 1.0, 1.0)
    # what a scenario file or the bag's schedule says of them reads back the same
    for e in sched.events:
        assert FaultEvent.from_dict(e.to_dict()) == e


def test_a_bias_that_ends_lets_the_vehicle_come_back_over_the_setpoint():
    """x reads 0.2 m more from 1 s to 6 s: the true x settles at -0.2 m, then returns to 0."""
    ev = [{"time": 1.0, "type": "sensor_bias", "channels": ["x"], "value": 0.2, "until": 6.0}]
    _, tr = run_offline(load_scenario("flight_quad_x_rotor1_loss50", {"duration": 14.0, "sensor": {}, "events": ev}))
    assert tr["x"][5999] == pytest.approx(-0.2, abs=0.02) and tr["x"][-1] == pytest.approx(0.0, abs=0.005)


def test_an_accelerometer_bias_leaves_the_estimated_velocity_off_by_bias_over_the_velocity_gain():
    """Under the estimator an ax bias d reads as a body-x acceleration the velocity source pulls
    against: the reported body velocity settles d / kv off (0.1 m/s for 0.5 m/s^2 at kv 5/s), and
    goes back once the fault is cleared, alone (a gyro bias cleared by another command goes on)."""
    s = SensorSettings(estimator="complementary", velocity_gain=5.0)
    d = 0.5
    events = [
        {"time": 1.0, "type": "sensor_bias", "channels": ["ax"], "value": d},
        {"time": 1.0, "type": "sensor_bias", "channels": ["p"], "value": 0.01},
        {"time": 4.0, "type": "clear", "sensors": ["ax"]},
    ]
    out = series(s, events, steps=7000)
    healthy = series(s, steps=7000)
    err = [o[3] - h[3] for o, h in zip(out, healthy)]
    assert err[999] == 0.0  # before the fault
    assert err[3999] == pytest.approx(d / 5.0 * (1.0 - math.exp(-5.0 * 3.0)), rel=2e-3)
    assert abs(err[6999]) < 1e-4  # cleared: back within 3 s (exp(-15) of it)
    late = FaultSchedule.from_dicts(events).state_at(6 * S).sensors
    assert late[SENSOR_CHANNELS.index("ax")][0] == 0 and late[SENSOR_CHANNELS.index("p")][:2] == (1, 0.01)


def test_accelerometer_channels_need_the_estimator():
    ev = [{"time": 5.0, "type": "sensor_bias", "channels": ["ax"], "value": 0.5}]
    with pytest.raises(ScenarioError, match=r"events\[0\]\.channels: ax: the IMU's accelerometer"):
        load_scenario("flight_quad_x_gyro_bias", {"events": ev})
    assert SENSOR_CHANNELS[12:] == ("ax", "ay", "az")
