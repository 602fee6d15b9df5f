import math

import pytest

from quadftc_ros.core.sim.plant import Plant
from quadftc_ros.core.vehicle.geometry import preset
from quadftc_ros.core.vehicle.model import STILL_AIR, Dynamics, TrueState, rk4
from quadftc_ros.core.vehicle.params import VehicleParams

P = VehicleParams()
L = P.geometry.scales[0]


def initial_state(
    position=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0),
    attitude=(0.0, 0.0, 0.0),
    rates=(0.0, 0.0, 0.0),
    model="simplified",
):
    """The integrator's vector of a TrueState (what Dynamics takes)."""
    return TrueState.initial(position, velocity, attitude, rates, model).to_vector()


def integrate(model, h, t_end, f):
    dyn = Dynamics(P, model)
    s = initial_state(attitude=(0.3, -0.2, 0.4), rates=(0.5, -0.3, 0.8))
    for _ in range(int(round(t_end / h))):
        s = rk4(s, h, dyn.wrench(f), dyn.model, STILL_AIR)
    return s


@pytest.mark.parametrize("model", ["simplified", "rigid_body"])
def test_rk4_is_fourth_order(model):
    f = (1.6, 1.5, 1.45, 1.55)
    ref = integrate(model, 1e-4, 1.0, f)
    errs = []
    for h in (0.02, 0.01, 0.005):
        s = integrate(model, h, 1.0, f)
        errs.append(max(abs(a - b) for a, b in zip(s, ref)))
    for coarse, fine in zip(errs, errs[1:]):
        assert 2**3.7 < coarse / fine < 2**4.3


def test_hover_is_an_equilibrium():
    plant = Plant(P)
    hover = P.mass * P.gravity / 4
    for _ in range(1000):
        plant.step((hover,) * 4, 1e-3)
    assert max(abs(v) for v in plant.state.to_vector()) < 1e-12


def test_free_fall_matches_gravity():
    plant = Plant(P, state=TrueState.initial(position=(0, 0, 10)))
    for _ in range(1000):
        plant.step((0.0,) * 4, 1e-3)
    assert plant.state.position[2] == pytest.approx(10 - 0.5 * P.gravity * 1.0, abs=1e-9)
    assert plant.state.velocity[2] == pytest.approx(-P.gravity, abs=1e-9)


def test_pure_roll_moment_gives_analytic_rotation():
    # F2 - F4 = d gives a roll acceleration d*l/Jx when the other rates are zero.
    d = 0.01
    plant = Plant(P)
    hover = P.mass * P.gravity / 4
    for _ in range(100):
        plant.step((hover, hover + d / 2, hover, hover - d / 2), 1e-3)
    acc = d * L / P.inertia[0]
    assert plant.state.rates[0] == pytest.approx(acc * 0.1, rel=1e-9)
    assert plant.state.euler[0] == pytest.approx(0.5 * acc * 0.01, rel=1e-9)


@pytest.mark.parametrize("name", ["quad_x", "hexa_x", "octa_x"])
def test_hover_is_an_equilibrium_on_every_preset(name):
    v = VehicleParams(geometry=preset(name))
    plant = Plant(v)
    for _ in range(500):
        plant.step(v.geometry.allocate((v.hover_thrust, 0.0, 0.0, 0.0)), 1e-3)
    assert max(abs(x) for x in plant.state.to_vector()) < 1e-12


def test_yaw_moment_is_the_torque_ratio_times_thrust():
    # quad_x: rotors 3 and 4 spin clockwise (k > 0); 0.1 N more on each, 0.1 N less on 1 and 2
    # gives Mz = 4 * 0.1 * k and a yaw acceleration Mz / Jz, nothing else.
    v = VehicleParams(geometry=preset("quad_x", km=0.02))
    h = v.hover_thrust / 4
    plant = Plant(v)
    plant.step((h - 0.1, h - 0.1, h + 0.1, h + 0.1), 1e-3)
    yaw_rate = 4 * 0.1 * 0.02 / v.inertia[2] * 1e-3
    assert plant.state.rates[2] == pytest.approx(yaw_rate, rel=1e-9)
    # no roll or pitch moment, but for the rounding of the rotors' x, y = 0.305 cos(45 deg)
    assert abs(plant.state.rates[0]) < 1e-12 * yaw_rate and abs(plant.state.rates[1]) < 1e-12 * yaw_rate


def test_rotor_limits_clip_each_command():
    v = VehicleParams(geometry=preset("quad_x", thrust_min=[0.0, 0.0, 0.5, 0.0], thrust_max=2.0))
    plant = Plant(v)
    plant.step((-1.0, 3.0, 0.2, 1.0), 1e-3)
    assert plant.last_thrust == (0.0, 2.0, 0.5, 1.0)
    assert plant.saturated


def test_motor_lag_follows_the_first_order_step_response():
    tau = 0.03
    v = VehicleParams(geometry=preset("quad_x", time_constant=tau))
    plant = Plant(v, substeps=4)
    for _ in range(30):  # 30 ms = one time constant
        plant.step((1.0,) * 4, 1e-3)
    assert plant.last_thrust == pytest.approx((1.0 - math.exp(-1.0),) * 4, rel=1e-12)


def test_drag_only_in_full_model():
    params = VehicleParams(drag=(0.5, 0.5, 0.5, 0.01, 0.01, 0.01))
    s = initial_state(velocity=(1.0, 0.0, 0.0), rates=(0.2, 0, 0))
    f = (params.mass * params.gravity / 4,) * 4
    d_simple = Dynamics(params, "simplified")(s, f)
    d_full = Dynamics(params, "full")(s, f)
    assert d_simple[3] == 0.0
    assert d_full[3] == pytest.approx(-0.5 / params.mass)
    assert d_full[9] == pytest.approx(-0.01 * 0.2 / params.inertia[0])


def test_uncertainty_readings_differ_in_altitude():
    s = initial_state()
    f = (2.0,) * 4
    phys = Dynamics(P, "simplified", mass_scale=0.5, inertia_scale=0.5, uncertainty_reading="physical")(s, f)
    printed = Dynamics(P, "simplified", mass_scale=0.5, inertia_scale=0.5, uncertainty_reading="printed")(s, f)
    assert phys[5] == pytest.approx(8.0 / (0.5 * P.mass) - P.gravity)
    assert printed[5] == pytest.approx(8.0 / P.mass - P.gravity)


def test_rigid_body_agrees_with_simplified_at_small_angles():
    f = (1.5,) * 4
    s0 = initial_state(attitude=(1e-4, 1e-4, 0.0))
    a = Dynamics(P, "simplified")(s0, f)
    b = Dynamics(P, "rigid_body")(s0, f)
    assert a == pytest.approx(b, abs=1e-7)


def test_bad_vehicle_parameters_are_refused():
    from quadftc_ros.core.errors import ParameterError

    with pytest.raises(ParameterError, match="mass: must be >= 1e-06 kg, got 0.0"):
        VehicleParams(mass=0.0)
    with pytest.raises(ParameterError, match=r"inertia\[1\]: must be finite"):
        VehicleParams(inertia=(0.01, math.nan, 0.02))
    with pytest.raises(ParameterError, match="drag: expected 6 values"):
        VehicleParams(drag=(0.0,))


def test_angles_wrap_and_canonical_euler_is_the_same_attitude():
    from quadftc_ros.core.vehicle.frames import canonical_euler, rotation_body_to_world, wrap_angle

    assert wrap_angle(0.1) == 0.1 and wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    a = (0.3, math.radians(100.0), 2.0)
    c = canonical_euler(*a)
    assert abs(c[1]) <= math.pi / 2
    r1, r2 = rotation_body_to_world(*a), rotation_body_to_world(*c)
    assert all(x == pytest.approx(y, abs=1e-12) for row1, row2 in zip(r1, r2) for x, y in zip(row1, row2))
    assert canonical_euler(0.1, 0.2, 0.3) == (0.1, 0.2, 0.3)


def test_yaw_error_takes_the_short_way_round():
    from quadftc_ros.core.control import LyapunovController, LyapunovGains
    from quadftc_ros.core.control.references import Reference
    from quadftc_ros.core.vehicle.state import VehicleState

    ctl = LyapunovController(P, LyapunovGains())
    ref = Reference((0.0, 0.0, 0.0, math.radians(175.0)))
    near = ctl.update(0.0, VehicleState(0.0, (0, 0, 0), (0, 0, 0), (0, 0, math.radians(-179.0)), (0, 0, 0)), ref)
    same = ctl.update(0.0, VehicleState(0.0, (0, 0, 0), (0, 0, 0), (0, 0, math.radians(181.0)), (0, 0, 0)), ref)
    assert near.u[3] == pytest.approx(same.u[3], rel=1e-9)
    assert near.u[3] < 0  # 6 deg the negative way, not 354 deg the positive way
