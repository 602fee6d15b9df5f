"""The controller-side failsafe: when it engages, the descent profile it commands, and a hexarotor
flown down through it after a rotor failure."""

import math

import pytest

from quadftc_ros.core.control.failsafe import Failsafe, FailsafeSettings, tilt
from quadftc_ros.core.errors import ParameterError
from quadftc_ros.core.scenario import ScenarioError, load_scenario, parse_scenario
from quadftc_ros.core.sim.engine import run_offline
from quadftc_ros.core.vehicle.state import VehicleState


def state(z=2.0, euler=(0.0, 0.0, 0.3)):
    return VehicleState(0.0, (0.0, 0.0, z), (0.0, 0.0, 0.0), euler, (0.0, 0.0, 0.0))


def engaged(z0, **kw):
    fs = Failsafe(FailsafeSettings(mode="descend", **kw))
    assert fs.engage(1.0, state(z0), "test") == "test"
    return fs


def test_the_descent_is_a_trapezoid_with_the_stated_rate_and_acceleration():
    fs = engaged(2.0, descent_rate=0.5, descent_accel=1.0, land_altitude=0.5)
    # d = 1.5 m: 0.5 s accelerating (0.125 m), 2.5 s at 0.5 m/s (1.25 m), 0.5 s braking (0.125 m)
    for tau, z, rate in [
        (0.0, 2.0, 0.0),
        (0.25, 2.0 - 0.03125, 0.25),
        (0.5, 1.875, 0.5),
        (2.0, 1.125, 0.5),
        (3.0, 0.625, 0.5),
        (3.25, 0.5 + 0.03125, 0.25),
        (3.5, 0.5, 0.0),
        (10.0, 0.5, 0.0),
    ]:
        r = fs.reference(1.0 + tau)
        assert r.value[0] == pytest.approx(z, abs=1e-12), tau
        assert -r.rate[0] == pytest.approx(rate, abs=1e-12), tau
        assert r.value[1:3] == (0.0, 0.0) and r.value[3] == 0.3  # level, yaw held


def test_a_short_descent_never_reaches_the_full_rate():
    fs = engaged(0.6, descent_rate=2.0, descent_accel=1.0, land_altitude=0.5)
    peak = max(-fs.reference(1.0 + k * 1e-3).rate[0] for k in range(2000))
    assert peak == pytest.approx(math.sqrt(1.0 * 0.1), abs=2e-3)  # triangular: sqrt(a d)
    assert fs.reference(1.0 + 2 * math.sqrt(0.1)).value[0] == pytest.approx(0.5, abs=1e-12)


def test_below_the_land_altitude_it_holds():
    fs = engaged(0.2, land_altitude=0.5)
    assert fs.reference(5.0).value[0] == 0.2 and fs.reference(5.0).rate[0] == 0.0


def test_it_engages_on_a_fault_beyond_tolerance_or_a_tilt_and_stays_engaged():
    fs = Failsafe(FailsafeSettings(mode="descend", min_effectiveness=0.5))
    assert fs.check(0.0, state(), (1.0, 0.6, 1.0, 1.0)) is None
    why = fs.check(0.1, state(), (1.0, 0.4, 1.0, 1.0))
    assert why == "rotor 2 effectiveness 0.4 below min_effectiveness 0.5" and fs.engaged_at == 0.1
    assert fs.check(0.2, state(), (1.0, 1.0, 1.0, 1.0)) is None and fs.engaged  # latched
    fs = Failsafe(FailsafeSettings(mode="descend", max_tilt_deg=30.0))
    assert fs.check(0.0, state(euler=(math.radians(20), math.radians(20), 0.0))) is None  # tilt 28.0 deg
    assert "tilt 30.7 deg" in fs.check(0.0, state(euler=(math.radians(22), math.radians(22), 0.0)))
    assert math.degrees(tilt(math.radians(22), math.radians(22))) == pytest.approx(30.72, abs=0.01)
    off = Failsafe(FailsafeSettings(mode="none", min_effectiveness=1.0))
    assert off.check(0.0, state(), (0.0,) * 4) is None and not off.engaged


def test_bad_settings_are_refused_with_the_key():
    with pytest.raises(ParameterError, match="failsafe.descent_rate"):
        FailsafeSettings(mode="descend", descent_rate=0.0)
    with pytest.raises(ParameterError, match="failsafe.mode"):
        FailsafeSettings(mode="hover")
    base = {"name": "t", "controller": {"type": "lyapunov", "failsafe": {"mode": "descend", "rate": 1.0}}}
    with pytest.raises(ScenarioError, match="controller.failsafe"):
        parse_scenario(base)
    base["controller"]["failsafe"] = {"mode": "descend", "min_effectiveness": 1.5}
    with pytest.raises(ScenarioError, match="min_effectiveness"):
        parse_scenario(base)


def test_the_hexarotor_levels_and_descends_after_its_rotor_failure():
    """PPNNPN, rotor 1 fails (annunciated) at 5 s: the failsafe engages on that step, the vehicle
    follows the trapezoid down at 0.5 m/s, level, and holds at z = 0.5 m."""
    sc = load_scenario("flight_hexa_ppnnpn_rotor1_failure_descend")
    result, tr = run_offline(sc)
    assert result["diverged"] is False
    t, z, zr, vz = tr["t"], tr["z"], tr["z_ref"], tr["vz"]
    k5 = round(5.0 * sc.control_rate)
    assert zr[k5 - 1] == 2.0 and zr[k5] == pytest.approx(z[k5], abs=1e-12)  # engaged at the fault step
    z0 = z[k5]
    fs = engaged(z0, descent_rate=0.5, descent_accel=1.0, land_altitude=0.5)
    for k in range(k5, len(t), 97):
        assert zr[k] == pytest.approx(fs.reference(1.0 + t[k] - 5.0).value[0], abs=1e-12)
    mid = [k for k in range(len(t)) if 6.0 <= t[k] <= 7.5]
    assert max(abs(vz[k] + 0.5) for k in mid) < 2e-3
    assert abs(z[-1] - 0.5) < 1e-3 and abs(vz[-1]) < 1e-3
    tilts = [math.degrees(tilt(tr["roll"][k], tr["pitch"][k])) for k in range(len(t)) if t[k] >= 6.0]
    assert max(tilts) < 0.5
    assert math.isnan(tr["x_ref"][-1])  # no position control while descending: level, not holding x, y


def test_the_floor_s_friction_stops_a_slide_where_coulomb_says():
    """A vehicle on the floor with its motors off, sliding at 1 m/s, mu = 0.5: the speed falls by
    mu g per second, so it stops after v / (mu g) = 0.204 s, v^2 / (2 mu g) = 0.102 m on (to a
    step of the 1 ms integration); with mu = 0 it slides on."""
    from quadftc_ros.core.sim.plant import Plant
    from quadftc_ros.core.vehicle.model import TrueState
    from quadftc_ros.core.vehicle.params import VehicleParams

    for mu, stop in ((0.5, 1.0 / (0.5 * 9.81)), (0.0, None)):
        state = TrueState.initial(velocity=(1.0, 0.0, 0.0), model="rigid_body")
        plant = Plant(VehicleParams(), "rigid_body", state=state, ground=True, ground_friction=mu)
        stopped = None
        for _ in range(400):
            plant.advance((0.0,) * 4)
            if stopped is None and plant.vector[3] == 0.0:
                stopped = plant.t_ns * 1e-9
        x = plant.vector[0]
        if stop is None:
            assert stopped is None and x == pytest.approx(0.4, abs=1e-9)
        else:
            assert stopped == pytest.approx(stop, abs=1.5e-3) and x == pytest.approx(0.5 * stop, abs=2e-3)
        assert plant.vector[2] == 0.0 and plant.vector[5] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "vertical"),
    [
        ("flight_quad_x_rotor1_loss70_land", 0.5),  # can still hover: <= 0.5 m/s down, <= 0.3 across
        ("flight_hexa_ppnnpn_rotor1_failure_land", 0.5),
        ("flight_quad_x_rotor1_failure_land", 1.0),  # spinning: <= 1.0 m/s
    ],
)
def test_the_failsafe_lands_on_the_floor_and_stops_the_motors(name, vertical):
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    sc = load_scenario(name)
    r, tr = run_offline(sc)
    td, fs = r["touchdown"], r["failsafe"]
    assert not r["diverged"] and fs["mode"] == "land" and fs["engaged_at"] == 5.0
    assert td["vertical_speed"] <= vertical and td["horizontal_speed"] <= 0.3 and td["slide_m"] < 0.05
    # down and still for land_time (0.5 s) after touching down, then disarmed for good
    assert fs["landed_at"] == pytest.approx(td["t"] + sc.failsafe.land_time, abs=2e-3)
    after = int(round((fs["landed_at"] + 0.5) * sc.control_rate))
    # (the motors spin down through their 30 ms lag: 1.5 N e^(-0.5/0.03) = 9e-8 N half a second on)
    assert all(max(tr[f"f{i}"][after:]) < 1e-6 for i in range(1, sc.vehicle.geometry.count + 1))
    assert max(tr["z"][after:]) == 0.0
