"""The complementary filter against the closed forms of its linearised error, and the IMU sensor
against the truth it measures."""

import math

import pytest

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.sim.engine import run_offline
from quadftc_ros.core.vehicle.estimator import ComplementaryFilter

G, DT = 9.81, 0.001


def still(f, steps, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, G)):
    """A level vehicle at rest, the pose source exact: the filter's estimates, step by step."""
    m = [0.0] * 9 + list(gyro)
    out = [f.update(m, None)]
    out += [f.update(m, accel) for _ in range(steps)]
    return out


def test_a_gyro_bias_is_learned_and_its_attitude_error_is_the_critically_damped_one():
    """ka = 2/s, kb = 1/s^2: after a step bias b the roll error is b t exp(-t), peak b/e at 1 s."""
    b = 0.05
    f = ComplementaryFilter(2.0, 1.0, 5.0, G, DT)
    out = still(f, 20000, gyro=(b, 0.0, 0.0))
    roll = [o[6] for o in out]
    k = max(range(len(roll)), key=lambda i: roll[i])
    assert roll[k] == pytest.approx(b / math.e, rel=2e-3) and k * DT == pytest.approx(1.0, abs=0.01)
    assert abs(roll[-1]) < 1e-7 and f.bias[0] == pytest.approx(b, abs=1e-6)
    assert out[-1][9] == pytest.approx(0.0, abs=1e-6)  # the rate reported is the gyro less the bias learned
    assert max(abs(o[7]) for o in out) < 1e-12  # nothing leaks into pitch


def test_without_the_bias_estimate_the_attitude_keeps_b_over_ka():
    """At rest the gyro's b is balanced by ka sin(error) (the skew part of a rotation is its sine)."""
    b = 0.05
    out = still(ComplementaryFilter(2.0, 0.0, 5.0, G, DT), 20000, gyro=(0.0, b, 0.0))
    assert out[-1][7] == pytest.approx(math.asin(b / 2.0), rel=1e-9)


def test_an_accelerometer_offset_leaves_the_velocity_off_by_it_over_kv():
    """The velocity estimate's error obeys v' = d - kv v: it settles at d / kv (world x)."""
    d = 0.2
    out = still(ComplementaryFilter(2.0, 1.0, 5.0, G, DT), 20000, accel=(d, 0.0, G))
    assert out[-1][3] == pytest.approx(d / 5.0, rel=1e-9)
    assert out[-1][6] == 0.0  # the attitude is the pose source's: the accelerometer does not tilt it


def test_with_exact_sources_the_filter_flies_as_the_exact_measurement_does():
    """No noise, no faults: the accelerometer reads the true mean acceleration, and the vehicle
    through a silent 50% loss flies as it does on the sources' own channels."""
    a, ta = run_offline(load_scenario("flight_quad_x_rotor1_loss50", {"duration": 10.0, "sensor": {}}))
    b, tb = run_offline(
        load_scenario("flight_quad_x_rotor1_loss50", {"duration": 10.0, "sensor": {"estimator": "complementary"}})
    )
    for ch in ("x", "y", "z", "roll", "pitch"):
        assert max(abs(u - v) for u, v in zip(ta[ch], tb[ch])) < 1e-3, ch
    assert b["position"]["final_error_m"] == pytest.approx(a["position"]["final_error_m"], abs=1e-4)


def test_a_gyro_bias_tilts_a_vehicle_that_integrates_its_gyro_and_not_one_that_measures_attitude():
    """flight_quad_x_gyro_bias (p and q read 3 deg/s high from 5 s to 12 s): on the pose source's
    attitude the vehicle hardly moves; through the IMU's filter it flies its estimate's error,
    which peaks near b/e = 1.1 deg (the position loop takes some of it back)."""
    sc = load_scenario("flight_quad_x_gyro_bias")
    direct, td = run_offline(sc)
    sensor = dict(sc.raw["sensor"], estimator="complementary")
    imu, ti = run_offline(load_scenario("flight_quad_x_gyro_bias", {"sensor": sensor}))
    peak = [max(abs(math.degrees(x)) for x in t["roll"][5000:12000]) for t in (td, ti)]
    assert peak[0] < 0.4 and 0.5 < peak[1] < 1.1
    assert imu["position"]["peak_error_after_fault_m"] > 2 * direct["position"]["peak_error_after_fault_m"]
    # and it comes back once the bias ends (the filter unlearning it is a second, smaller transient)
    assert imu["position"]["final_error_m"] < imu["position"]["peak_error_after_fault_m"] / 3
