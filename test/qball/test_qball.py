"""Qball-X4 pieces against derivable numbers."""

import math

import pytest

from quadftc_ros.core.errors import ParameterError, ScenarioError
from quadftc_ros.core.scenario import load_scenario, parse_scenario
from quadftc_ros.core.sim.engine import run_offline
from quadftc_ros.core.sim.plant import Plant
from quadftc_ros.core.vehicle.model import TrueState
from quadftc_ros.qball.battery import Battery, BatteryParams, cell_ocv, soc_for_voltage
from quadftc_ros.qball.motor import MotorParams, Rotors, equivalent_effectiveness, pwm_to_thrust, thrust_to_pwm
from quadftc_ros.qball.params import QBALL_VEHICLE, battery_from_spec, hover_current
from quadftc_ros.qball.powertrain import Powertrain

M = MotorParams()


def test_thrust_pwm_thrust_is_identity_at_nominal_voltage():
    thrust = (0.5, 3.4, 10.0, 119.0)
    duty, sat = thrust_to_pwm(M, thrust, M.nominal_voltage)
    assert not sat
    assert pwm_to_thrust(M, duty, M.nominal_voltage) == pytest.approx(thrust, rel=1e-12)
    # Without compensation the map uses the nominal voltage: the same duties.
    assert thrust_to_pwm(M, thrust)[0] == pytest.approx(duty)


def test_beyond_the_limits_the_command_saturates():
    duty, sat = thrust_to_pwm(M, (130.0, 1.0, -2.0, 1.0), M.nominal_voltage)
    assert sat
    assert duty[0] == M.pwm_max and duty[2] == M.pwm_min
    assert pwm_to_thrust(M, duty, M.nominal_voltage)[0] == pytest.approx(M.gain)


def test_equivalent_effectiveness_follows_the_voltage_law():
    thrust = (3.0, 3.0, 3.0, 3.0)
    duty, _ = thrust_to_pwm(M, thrust)  # no compensation
    for v in (10.9, 11.3, 12.2):
        beq = equivalent_effectiveness(M, thrust, duty, v)
        assert beq == pytest.approx(((v / M.nominal_voltage) ** M.voltage_exponent,) * 4, rel=1e-12)
        duty_c, _ = thrust_to_pwm(M, thrust, v)  # compensated: no loss
        assert equivalent_effectiveness(M, thrust, duty_c, v) == pytest.approx((1.0,) * 4)


def test_rotor_lag_is_first_order():
    r = Rotors(M)
    duty = (0.05,) * 4
    for _ in range(100):
        r.advance(duty, M.nominal_voltage, 1e-3)
    target = M.gain * 0.05
    assert r.thrust[0] == pytest.approx(target * (1 - math.exp(-M.bandwidth * 0.1)), rel=1e-12)


def test_battery_sags_with_current_and_counts_charge():
    p = BatteryParams(soc=0.6, noise_std=0.0)
    b = Battery(p)
    v0 = b.step(0.0, 0.0, 0.0)
    assert v0 == pytest.approx(3 * cell_ocv(0.6))
    v = b.step(0.0, 20.0, 10.0)
    assert v == pytest.approx(v0 - 20.0 * p.resistance)
    assert b.soc == pytest.approx(0.6 - 200.0 / (2 * 2500 * 3.6))
    assert all(cell_ocv(a) < cell_ocv(b) for a, b in zip([0, 0.1, 0.5, 0.9], [0.1, 0.5, 0.9, 1.0]))


def test_presets_hit_their_voltage_at_hover():
    i = hover_current(QBALL_VEHICLE, M)
    for preset, v in (("stable", 11.3), ("low", 10.9), ("full", 12.2)):
        p = battery_from_spec({"preset": preset, "noise_std": 0.0, "ripple_amplitude": 0.0}, QBALL_VEHICLE, M)
        b = Battery(p)
        assert b.step(0.0, i, 0.0) == pytest.approx(v, abs=1e-6)
    assert soc_for_voltage(BatteryParams(), 10.9, i) < soc_for_voltage(BatteryParams(), 11.3, i)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"capacity_mah": -2500.0}, "battery.capacity_mah: must be >= 0.001 mAh"),
        ({"resistance": -0.1}, "resistance: must be >= 0"),
        ({"soc": 1.5}, "soc: must be <= 1"),
        ({"cells": 0}, "battery.cells: must be >= 1"),
        ({"noise_std": math.nan}, "noise_std: must be finite"),
    ],
)
def test_bad_battery_parameters(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        BatteryParams(**kwargs)


def test_bad_motor_parameters_and_voltages():
    with pytest.raises(ParameterError, match="pwm_min .* must be below motor.pwm_max"):
        MotorParams(pwm_min=0.9, pwm_max=0.1)
    with pytest.raises(ParameterError, match="motor.gain: must be >= 1e-06 N"):
        MotorParams(gain=0.0)
    with pytest.raises(ParameterError, match="outside the pack's range"):
        battery_from_spec({"voltage_at_hover": 14.0}, QBALL_VEHICLE, M)
    with pytest.raises(ParameterError, match="outside the pack's range"):
        battery_from_spec({"voltage_at_hover": 7.0}, QBALL_VEHICLE, M)
    with pytest.raises(ParameterError, match="preset: must be one of"):
        battery_from_spec({"preset": "empty"}, QBALL_VEHICLE, M)
    with pytest.raises(ScenarioError, match="qball.motor"):
        parse_scenario({"qball": {"motor": {"pwm_min": 1.0, "pwm_max": 0.0}}})
    with pytest.raises(ScenarioError, match="qball.battery"):
        parse_scenario({"qball": {"battery": {"capacity_mah": -1}}})


def test_ground_holds_the_vehicle_until_thrust_exceeds_weight():
    p = QBALL_VEHICLE
    plant = Plant(p, ground=True, state=TrueState.initial())
    w = p.mass * p.gravity / 4
    for _ in range(500):
        plant.step((0.9 * w,) * 4, 1e-3)
    assert plant.state.position[2] == 0.0 and plant.state.velocity[2] == 0.0
    for _ in range(500):
        plant.step((1.1 * w,) * 4, 1e-3)
    assert plant.state.position[2] == pytest.approx(0.5 * (0.1 * p.gravity) * 0.5**2, rel=1e-9)


def test_pwm_plant_hovers_at_the_model_duty():
    bp = BatteryParams(noise_std=0.0)
    pt = Powertrain(bp, M)
    plant = Plant(QBALL_VEHICLE, ground=True, powertrain=pt)
    v = pt.battery.voltage
    duty = (QBALL_VEHICLE.mass * QBALL_VEHICLE.gravity / 4 / M.gain_at(v),) * 4
    for _ in range(2000):
        plant.step(duty, 1e-3)
    assert pt.battery.current > 0 and pt.battery.voltage < v  # the motors draw current, the voltage sags
    # The lag has settled on K(V) u at the sagged voltage: below the open-circuit hover thrust.
    assert plant.last_thrust[0] == pytest.approx(M.gain_at(pt.battery.voltage) * duty[0], rel=1e-4)
    assert plant.last_thrust[0] < M.gain_at(v) * duty[0]


@pytest.mark.slow
def test_low_battery_error_larger_than_stable_and_compensation_shrinks_it():
    err = {}
    for name in (
        "ch6_battery_stable",
        "ch6_battery_low",
        "ch6_battery_stable_compensated",
        "ch6_battery_low_compensated",
    ):
        r, trace = run_offline(load_scenario(name, {"duration": 15.0}))
        assert not r["diverged"]
        err[name] = abs(r["final_error"]["z"])
        if name == "ch6_battery_low":  # b_eq equals the voltage law at the measured voltage
            k = len(trace) - 1
            assert trace["beq1"][k] == pytest.approx((trace["voltage"][k] / M.nominal_voltage) ** 2, rel=1e-9)
    assert err["ch6_battery_low"] > 3 * err["ch6_battery_stable"]
    gap_raw = err["ch6_battery_low"] - err["ch6_battery_stable"]
    gap_comp = abs(err["ch6_battery_low_compensated"] - err["ch6_battery_stable_compensated"])
    assert gap_comp < 0.05 * gap_raw
    assert err["ch6_battery_low_compensated"] < 0.01 * 0.4


@pytest.mark.slow
def test_step_metrics_of_the_compensated_qball():
    r, _ = run_offline(load_scenario("ch6_battery_stable_compensated"))
    st = r["altitude_step"]
    assert st["reference"] == 0.4 and 0.5 < st["rise_time"] < 5.0
    assert st["peak"] >= st["lowest_after_peak"]
    assert abs(st["steady_state_error_pct"]) < 1.0
