"""Gains from the vehicle (core/control/tuning.py): the rule's numbers from the vehicle by hand,
and three vehicles flown on them through a silent rotor loss."""

import math

import pytest

from quadftc_ros.core.control.tuning import E_REF, SEPARATION, ZETA, tuned_gains
from quadftc_ros.core.scenario import load_scenario


def test_the_rule_on_the_flight_vehicle_by_hand_and_near_its_hand_tuning():
    # x quad, arm 0.305 m: each rotor 0.305 / sqrt(2) from both axes; hover share 1.5 N, limits 0 .. 3.75
    # N: df = 1.5 N; roll authority 4 x 1.5 x 0.2157 / 0.0154 = 84.0 rad/s^2; the 30 ms lag allows
    # 16.7 rad/s and 1 kHz 157: authority binds, w = sqrt(84.0 / 20 deg)
    sc = load_scenario("flight_quad_x_rotor1_loss50")
    hover = 0.612 * 9.81 / 4
    arm = 0.305 / math.sqrt(2)
    w = math.sqrt(4 * hover * arm / 0.0154 / E_REF)
    g = tuned_gains(sc.vehicle, sc.control_rate)
    k = math.sqrt(w * w - 1.0)
    assert g["ka"] == pytest.approx([5.0, k, k, k], rel=1e-9) and g["kb"] == pytest.approx([30.0, k, k, k], rel=1e-9)
    wo = w / SEPARATION
    assert g["position"] == pytest.approx({"kp": wo * wo, "kd": 2 * ZETA * wo, "ki": wo**3 / 8}, rel=1e-9)
    # the hand tuning the flight scenarios fly (15; 6, 4.5, 2) is within 12% of it
    assert k == pytest.approx(15.0, rel=0.04) and g["position"]["kp"] == pytest.approx(6.0, rel=0.12)
    assert g["position"]["kd"] == pytest.approx(4.5, rel=0.04) and g["position"]["ki"] == pytest.approx(2.0, rel=0.1)
    assert "roll: 15.5 rad/s (authority)" in g["why"]


def test_the_rule_says_which_bound_set_it_and_refuses_an_unlimited_vehicle():
    # a slow motor binds: 0.2 s lag, w = 1 / (2 tau) = 2.5 rad/s
    slow = load_scenario(
        "flight_quad_x_rotor1_loss50", {"actuators": {"thrust_min": 0.0, "thrust_max": 3.75, "time_constant": 0.2}}
    )
    g = tuned_gains(slow.vehicle, slow.control_rate)
    assert g["ka"][1] == pytest.approx(math.sqrt(2.5**2 - 1.0)) and "roll: 2.5 rad/s (motor lag)" in g["why"]
    with pytest.raises(ValueError, match="rotor limits"):
        tuned_gains(load_scenario("ch4_fault_free").vehicle, 1000.0)


def test_quadftc_tune_prints_the_controller_section(capsys):
    from quadftc_ros.cli import main

    assert main(["tune", "flight_hummingbird_rotor1_loss50"]) == 0
    out = capsys.readouterr().out
    assert "ka: [5.0, 21.49, 21.4, 21.4]" in out and "position: {kp: 12.75, kd: 6.43, ki: 5.69}" in out


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["flight_quad_x_rotor1_loss50", "flight_hummingbird_rotor1_loss50", "flight_crazyflie_rotor1_loss30"]
)
def test_three_vehicles_on_the_rule_s_gains_hold_a_silent_loss(name):
    """The flight vehicle on the rule's gains instead of its hand tuning, and rotorpy's Hummingbird
    and Crazyflie on theirs (their shipped scenarios): a silent loss of rotor 1 (50%; the
    Crazyflie 30%, all it can hover with) at 5 s costs under 0.4 m and 6 deg, nothing at the end."""
    from quadftc_ros.core.sim.engine import run_offline

    sc = load_scenario(name)
    g = tuned_gains(sc.vehicle, sc.control_rate)
    ctrl = {"type": "lyapunov", "ka": g["ka"], "kb": g["kb"], "position": g["position"]}
    r, _ = run_offline(load_scenario(name, {"controller": ctrl}))
    p = r["position"]
    assert not r["diverged"] and p["peak_error_after_fault_m"] < 0.4 and p["peak_tilt_deg"] < 6.0
    assert p["final_error_m"] < 1e-3 and abs(r["final_error"]["yaw"]) < 1.0


def test_quadftc_attainable_takes_a_scenario_s_vehicle_and_a_partial_loss(capsys):
    """The Crazyflie at half of rotor 1: a zero-moment hover needs every rotor to deliver W/4, so
    rotor 1 must be commanded W/2 = 0.1472 N of the 0.14375 N it has (margin -0.0034 N); with yaw
    given up only the diagonal pairs must match, and that hover is inside the limits."""
    from quadftc_ros.cli import main

    assert main(["attainable", "flight_crazyflie_rotor1_loss30", "--effectiveness", "0.5"]) == 0
    out = capsys.readouterr().out
    margin = 0.14375 - 0.03 * 9.81 / 2
    row = next(ln for ln in out.splitlines() if ln.strip().startswith("1 "))
    assert f"no  ({margin:+.3f} N)" in row and "yes (+" in row.split("N)")[1]
    assert main(["attainable", "ch4_fault_free"]) == 2  # the thesis' rotors have no limits
