"""Position control: the outer loop's equilibrium and its limits, scenario parsing, and the flight
scenarios' bounds (the figures are in the README; these hold them)."""

import math

import pytest

from quadftc_ros.core.control import LyapunovController, LyapunovGains
from quadftc_ros.core.control.position import PositionController, PositionGains, Setpoint
from quadftc_ros.core.errors import ScenarioError
from quadftc_ros.core.scenario import parse_scenario
from quadftc_ros.core.vehicle.geometry import preset
from quadftc_ros.core.vehicle.params import VehicleParams
from quadftc_ros.core.vehicle.state import VehicleState

V = VehicleParams(geometry=preset("quad_x"))

HOVER = 0.612 * 9.81


def controller(**gains):
    return PositionController(V, PositionGains(**gains), LyapunovController(V, LyapunovGains()))


def at(position, velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0)):
    return VehicleState(0.0, position, velocity, euler, (0.0, 0.0, 0.0))


def test_at_the_setpoint_the_controller_asks_for_hover_from_wherever_it_starts():
    c = controller()
    out = c.update(0.0, at((3.0, -2.0, 7.0)), Setpoint((0.0, 0.0, 0.0)))
    assert c.origin == (3.0, -2.0, 7.0)  # setpoints are relative to the start
    assert out.u == pytest.approx((V.hover_thrust, 0.0, 0.0, 0.0), abs=1e-12)
    assert out.reference == pytest.approx((3.0, -2.0, 7.0, 0.0, 0.0, 0.0))


def test_a_position_error_tilts_the_thrust_towards_the_setpoint_within_the_limit():
    c = controller(kp=6.0, kd=0.0, ki=0.0, tilt_max_deg=20.0)
    c.update(0.0, at((0.0, 0.0, 0.0)), Setpoint((0.0, 0.0, 0.0)))
    out = c.update(0.0, at((0.0, 0.0, 0.0)), Setpoint((0.5, 0.0, 0.0)))  # 0.5 m ahead (+x)
    roll_d, pitch_d = out.reference[3], out.reference[4]
    assert roll_d == pytest.approx(0.0, abs=1e-12)
    assert pitch_d == pytest.approx(math.atan(3.0 / 9.81))  # a = kp e = 3 m/s^2: nose down to go forward
    out = c.update(0.0, at((0.0, 0.0, 0.0)), Setpoint((0.0, 5.0, 0.0)))  # far to the left: the tilt limit
    assert out.reference[3] == pytest.approx(-math.radians(20.0), abs=1e-12)


def test_the_integrator_waits_while_the_allocator_saturates_and_outside_its_band():
    c = controller(ki=2.0, i_band=0.5)
    c.update(0.0, at((0.0, 0.0, 0.0)), Setpoint((0.0, 0.0, 0.0)))
    c.update(1.0, at((0.0, 0.0, -0.2)), Setpoint((0.0, 0.0, 0.0)))
    assert c._integral[2] == pytest.approx(0.2)
    c.saturated = True
    c.update(2.0, at((0.0, 0.0, -0.2)), Setpoint((0.0, 0.0, 0.0)))
    assert c._integral[2] == pytest.approx(0.2)  # frozen
    c.saturated = False
    c.update(3.0, at((0.0, 0.0, -2.0)), Setpoint((0.0, 0.0, 0.0)))
    assert c._integral[2] == pytest.approx(0.2)  # 2 m off: outside the band


@pytest.mark.parametrize(
    "data, key",
    [
        ({"reference": {"mode": "position", "altitude_rate": 0.2}}, "reference.altitude_rate"),
        ({"reference": {"mode": "orbit"}}, "reference.mode"),
        (
            {"reference": {"mode": "position", "waypoints": [{"time": 1.0, "position": [0, 0, 1]}]}},
            "reference.waypoints",
        ),
        (
            {"reference": {"mode": "position", "waypoints": [{"time": 0.0, "position": [0, 0]}]}},
            "reference.waypoints[0].position",
        ),
        (
            {"reference": {"mode": "position"}, "controller": {"type": "lyapunov", "position": {"kp": -1}}},
            "controller.position.kp",
        ),
        ({"controller": {"type": "lyapunov", "position": {"kp": 1.0}}}, "controller.position"),
    ],
)
def test_bad_position_scenarios_name_the_key(data, key):
    with pytest.raises(ScenarioError) as info:
        parse_scenario({"name": "t", **data})
    assert info.value.key == key


@pytest.mark.slow
@pytest.mark.parametrize("rate", [500.0, 1000.0])
def test_flight_quad_x_rotor1_loss50_meets_its_bounds(rate):
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    sc = load_scenario("flight_quad_x_rotor1_loss50", {"control_rate": rate})
    r, tr = run_offline(sc)
    assert not r["diverged"]
    assert r["position"]["peak_error_after_fault_m"] < 0.5
    assert r["position"]["final_error_m"] < 0.1
    assert r["position"]["peak_tilt_deg"] < 30.0
    for i in range(1, 5):
        assert 0.0 <= min(tr[f"f{i}"]) and max(tr[f"f{i}"]) <= 3.75  # delivered thrust within the limits


FRAMES = [("hexa_x", 6), ("hexa_ppnnpn", 6), ("octa_x", 8)]
# hexa_x and octa_x are symmetric: one rotor of each spin (hexa_x 1, 2; octa_x 1, 3) stands for
# all (every one of the 20 cases was measured: 0.022 m or better); PPNNPN's differ: all six run
CASES = [("hexa_x", 1), ("hexa_x", 2), ("octa_x", 1), ("octa_x", 3)] + [("hexa_ppnnpn", r) for r in range(1, 7)]


@pytest.mark.slow
@pytest.mark.parametrize(("frame", "rotor"), CASES)
def test_every_single_rotor_failure_on_a_hexa_or_octorotor_is_held_to_0_2_m(frame, rotor):
    """Annunciated, at 5 s, rotors 0 .. 2.5 x hover share: where a zero-yaw hover is out of the
    attainable set (hexa_x: on its edge; PPNNPN 5, 6: outside) the allocator gives up the zero yaw
    moment before thrust, roll and pitch, and the vehicle holds position turning."""
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    n = dict(FRAMES)[frame]
    sc = load_scenario(
        "flight_hexa_x_rotor1_failure",
        {
            "vehicle": {"geometry": frame, "arm_length": 0.305, "torque_ratio": 0.02},
            "actuators": {"thrust_min": 0.0, "thrust_max": 2.5 * HOVER / n, "time_constant": 0.03},
            "events": [{"time": 5.0, "type": "rotor_failure", "rotors": [rotor], "annunciated": True}],
            "duration": 12.0,
        },
    )
    r, tr = run_offline(sc)
    assert not r["diverged"] and r["position"]["final_error_m"] <= 0.2
    assert r["position"]["peak_error_after_fault_m"] <= 0.2 and r["position"]["peak_tilt_deg"] < 5.0
    assert max(tr[f"f{rotor}"][int(5.1 * sc.control_rate) :]) == 0.0  # the failed rotor gives nothing


@pytest.mark.slow
def test_waypoint_square_reaches_every_corner_within_0_3_m_despite_the_fault():
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    sc = load_scenario("flight_square_rotor2_loss60")
    r, tr = run_offline(sc)
    assert not r["diverged"]
    wps = sc.reference.waypoints
    for k, w in enumerate(wps):
        t_end = wps[k + 1].time if k + 1 < len(wps) else sc.duration
        i = round((t_end - 0.001) * sc.control_rate)  # the last step of this corner's hold
        assert math.dist((tr["x"][i], tr["y"][i], tr["z"][i]), (w.position[0], w.position[1], 2.0)) < 0.3, k


@pytest.mark.slow
def test_adaptive_flight_tuning_estimates_one_over_b_after_a_channel_loss():
    """With projection and adaptation held under saturation at 1 kHz, alpha_hat_z goes to 1/b* = 2
    after a 50% loss of every channel instead of winding up, and the position holds."""
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    r, tr = run_offline(load_scenario("flight_quad_x_adaptive_channel_loss50"))
    assert not r["diverged"]
    assert r["final_estimates"][0] == pytest.approx(2.0, rel=0.01)
    assert max(tr["alpha1"]) <= 5.0  # the projection bound
    assert r["position"]["peak_error_after_fault_m"] < 0.5 and r["position"]["final_error_m"] < 0.1


@pytest.mark.slow
@pytest.mark.parametrize(("pair", "zero_yaw_margin"), [((1, 2), 0.375), ((1, 4), 0.705), ((1, 7), -0.123)])
def test_octa_x_holds_two_failed_rotors_yaw_given_up_where_its_zero_yaw_hover_is_out_of_reach(pair, zero_yaw_margin):
    """All 28 pairs were flown (annunciated at 5 s, 0 .. 2.5 x hover share): each ends within 0.022 m.
    These three stand for them: margins of a zero-moment hover 0.375 N and 0.705 N (yaw kept), and
    -0.123 N (the 8 pairs like rotors 1 and 7, held with yaw given up)."""
    from quadftc_ros.core.control.allocation import hover_margin
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    over = {
        "vehicle": {"geometry": "octa_x", "arm_length": 0.305, "torque_ratio": 0.02},
        "actuators": {"thrust_min": 0.0, "thrust_max": 2.5 * HOVER / 8, "time_constant": 0.03},
        "events": [{"time": 5.0, "type": "rotor_failure", "rotors": list(pair), "annunciated": True}],
        "duration": 12.0,
    }
    sc = load_scenario("flight_hexa_x_rotor1_failure", over)
    b = [0.0 if i + 1 in pair else 1.0 for i in range(8)]
    assert hover_margin(sc.vehicle.geometry, b, HOVER)[0] == pytest.approx(zero_yaw_margin, abs=1e-3)
    r, _ = run_offline(sc)
    assert (
        not r["diverged"]
        and r["position"]["final_error_m"] <= 0.03
        and r["position"]["peak_error_after_fault_m"] < 0.05
    )
