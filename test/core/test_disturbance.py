"""Wind, gusts and a centre of mass offset (core/vehicle/disturbance.py) against what they must do:
the drag balance of a vehicle holding position in wind, the drift of one that does not, the
moment c x F a displaced centre of mass asks for, and the gusts' Dryden statistics."""

import copy
import math
import random

import pytest

from quadftc_ros.core.errors import ScenarioError
from quadftc_ros.core.scenario import load_scenario, parse_scenario
from quadftc_ros.core.sim.engine import run_offline
from quadftc_ros.core.sim.plant import Plant
from quadftc_ros.core.vehicle.disturbance import Air, DisturbanceSettings, about_mass_centre, gust_coefficients
from quadftc_ros.core.vehicle.model import TrueState

BASE = "flight_quad_x_rotor1_failure"  # quad x with drag kd1..kd3 = 0.1 N s/m, position hold at 2 m


def _hover(disturbance, duration=20.0):
    raw = copy.deepcopy(load_scenario(BASE).raw)
    raw.update(name="disturbed", events=[], duration=duration, disturbance=disturbance)
    raw["controller"].pop("recovery")
    sc = parse_scenario(raw)
    res, trace = run_offline(sc)
    assert not res["diverged"]
    return sc, trace


def _last(trace, column, n=1000):
    values = trace[column][-n:]
    return sum(values) / len(values)


@pytest.mark.parametrize(
    "wind",
    [
        (5.0, 0.0, 0.0),
        pytest.param((0.0, -3.0, 0.0), marks=pytest.mark.slow),
        pytest.param((2.0, 2.0, 0.0), marks=pytest.mark.slow),
    ],
)
def test_a_vehicle_holding_position_in_wind_leans_until_its_thrust_balances_the_drag(wind):
    """At rest in wind w the airframe's drag is kd w; the thrust must carry it and the weight, so
    it tilts by atan(kd |w| / (m g)) into the wind and grows to sqrt((m g)^2 + (kd |w|)^2)."""
    sc, trace = _hover({"wind": list(wind)})
    m, g, kd = sc.vehicle.mass, sc.vehicle.gravity, sc.vehicle.drag[0]
    fx, fy = kd * wind[0], kd * wind[1]
    assert _last(trace, "thrust") == pytest.approx(math.sqrt((m * g) ** 2 + fx * fx + fy * fy), rel=1e-6)
    # the thrust direction (ZYX, yaw held at 0): -F_drag / |F|
    roll, pitch = _last(trace, "roll"), _last(trace, "pitch")
    assert math.tan(pitch) == pytest.approx(-fx / (m * g), rel=1e-5, abs=1e-9)
    assert math.sin(roll) == pytest.approx(fy / math.sqrt((m * g) ** 2 + fx * fx + fy * fy), rel=1e-5, abs=1e-9)
    assert abs(trace["x"][-1] - trace["x_ref"][-1]) < 1e-4 and abs(trace["y"][-1] - trace["y_ref"][-1]) < 1e-4


def test_a_level_vehicle_not_holding_position_drifts_until_it_moves_with_the_air():
    """Equal rotor commands, no controller: the body stays level, so horizontally m dv/dt = -kd (v - w)
    and v(t) = w (1 - exp(-kd t / m)) whatever the thrust (the motors' lag only moves z)."""
    sc = load_scenario(BASE)
    v = sc.vehicle
    w = (4.0, -2.0, 0.0)
    plant = Plant(
        v,
        "rigid_body",
        2,
        state=TrueState.initial((0.0, 0.0, 5.0), attitude=(0.0, 0.0, 0.0), model="rigid_body"),
        dt_ns=1_000_000,
        disturbance=DisturbanceSettings(wind=w),
    )
    hover = (v.mass * v.gravity / 4.0,) * 4
    for _ in range(3000):
        plant.advance(hover)
    t, tau = 3.0, v.mass / v.drag[0]
    s = plant.vector
    for k in range(2):
        assert s[3 + k] == pytest.approx(w[k] * (1.0 - math.exp(-t / tau)), rel=1e-9)
        assert s[k] == pytest.approx(w[k] * (t - tau * (1.0 - math.exp(-t / tau))), rel=1e-9)
    assert max(abs(a) for a in s[6:9]) < 1e-12  # level (to the rounding of the arms' unit vectors)


@pytest.mark.slow
def test_a_centre_of_mass_offset_needs_the_moment_c_cross_f_to_hover():
    """Moments about the centre of mass are M - c x F; at rest they vanish, so the rotors must make
    mx = c_y T and my = -c_x T."""
    c = (0.02, -0.01, 0.0)
    _, trace = _hover({"cog_offset": list(c)})
    thrust = _last(trace, "thrust")
    assert _last(trace, "mx") == pytest.approx(c[1] * thrust, rel=1e-6)
    assert _last(trace, "my") == pytest.approx(-c[0] * thrust, rel=1e-6)


def test_about_mass_centre_is_the_cross_product():
    w = (6.0, 0.1, -0.2, 0.03, 0.4, -0.5)
    c = (0.01, 0.02, -0.03)
    f = (w[4], w[5], w[0])
    cross = (c[1] * f[2] - c[2] * f[1], c[2] * f[0] - c[0] * f[2], c[0] * f[1] - c[1] * f[0])
    out = about_mass_centre(w, c)
    assert out[0] == w[0] and out[4:] == w[4:]
    assert out[1:4] == pytest.approx(tuple(w[1 + k] - cross[k] for k in range(3)), abs=1e-15)
    assert about_mass_centre(w, (0.0, 0.0, 0.0)) == w


def test_gusts_have_the_dryden_variance_and_correlation_over_an_ensemble():
    """Exact discretisation: every step keeps the stationary variance sigma^2, and gusts k steps
    apart correlate by a^k, a = exp(-V dt / L). 4,000 seeds: the sample variance is within
    4 standard errors (sqrt(2/n) relative), the correlation within 4/sqrt(n)."""
    settings = dict(wind=(5.0, 0.0, 0.0), gust_intensity=(1.0, 0.5, 0.2), gust_length=(50.0, 20.0, 5.0))
    dt, k, n = 0.01, 60, 4000
    first, later = [], []
    for seed in range(n):
        air = Air(DisturbanceSettings(seed=seed, **settings), dt)
        first.append(tuple(air.gust))
        for _ in range(k):
            air.advance()
        later.append(tuple(air.gust))
    coef = gust_coefficients(DisturbanceSettings(**settings), dt)
    for axis, sigma in enumerate(settings["gust_intensity"]):
        a0 = [g[axis] for g in first]
        ak = [g[axis] for g in later]
        var = sum(x * x for x in ak) / n
        assert var == pytest.approx(sigma * sigma, rel=4 * math.sqrt(2.0 / n))
        corr = sum(x * y for x, y in zip(a0, ak)) / n / (sigma * sigma)
        a = math.exp(-5.0 * dt / settings["gust_length"][axis])
        assert coef[axis][0] == pytest.approx(a, rel=1e-15)
        assert corr == pytest.approx(a**k, abs=4 / math.sqrt(n))


def test_gusts_are_the_seeds_and_the_mean_wind_without_them():
    def run(seed):
        air = Air(DisturbanceSettings(wind=(3.0, 0.0, 0.0), gust_intensity=(1.0, 1.0, 0.5), seed=seed), 0.001)
        out = []
        for _ in range(100):
            out.append(air.velocity)
            air.advance()
        return out

    assert run(3) == run(3) and run(3) != run(4)
    calm = Air(DisturbanceSettings(wind=(3.0, -1.0, 0.5)), 0.001)
    calm.advance()
    assert calm.velocity == (3.0, -1.0, 0.5)
    # the first draw is random.Random(seed)'s first gauss, scaled by sigma (the documented order)
    assert Air(DisturbanceSettings(gust_intensity=(2.0, 0.0, 0.0), seed=7), 0.001).gust[0] == 2.0 * random.Random(
        7
    ).gauss(0.0, 1.0)


@pytest.mark.parametrize(
    "section, key",
    [
        ({"wind": [5.0, 0.0, float("nan")]}, "disturbance.wind"),
        ({"gust_intensity": [-1.0, 0.0, 0.0]}, "disturbance.gust_intensity"),
        ({"cog_offset": [2.0, 0.0, 0.0]}, "disturbance.cog_offset"),
        ({"wind": [1.0, 2.0]}, "disturbance.wind"),
        ({"gusts": 1.0}, "disturbance"),
    ],
)
def test_bad_disturbance_entries_name_the_key(section, key):
    raw = copy.deepcopy(load_scenario(BASE).raw)
    raw["disturbance"] = section
    with pytest.raises(ScenarioError) as info:
        parse_scenario(raw, "wind.yaml")
    assert key in str(info.value)


def test_wind_without_drag_is_refused_rather_than_ignored():
    raw = copy.deepcopy(load_scenario("ch3_gains_1_3_nominal").raw)
    raw["disturbance"] = {"wind": [5.0, 0.0, 0.0]}
    with pytest.raises(ScenarioError, match="disturbance.wind.*drag"):
        parse_scenario(raw, "wind.yaml")
