"""The spin recovery after a complete rotor loss on a quadrotor: its set-up (the discrete LQR, the
flying pair), and what it does in flight against numbers the issue sets and the physics gives."""

import math

import pytest

from quadftc_ros.core.control import lqr as Q
from quadftc_ros.core.control import recovery as R
from quadftc_ros.core.errors import ScenarioError
from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.vehicle.frames import body_rates_from_euler_rates
from quadftc_ros.core.vehicle.geometry import preset


def _mat_close(a, b, tol):
    return max(abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb)) <= tol


def test_the_discrete_lqr_solves_its_riccati_equation_and_stabilises():
    # a double integrator at 10 ms: X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q, and |eig(A - BK)| < 1
    a, b = Q.discretise([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], 0.01)
    assert _mat_close(a, [[1.0, 0.01], [0.0, 1.0]], 1e-15) and _mat_close(b, [[0.5e-4], [0.01]], 1e-15)
    q, r = [[1.0, 0.0], [0.0, 1.0]], [[1.0]]
    k, x = Q.dlqr(a, b, q, r)
    at = Q._t(a)
    s = Q._add(r, Q._mul(Q._mul(Q._t(b), x), b))
    rhs = Q._add(
        Q._add(
            Q._mul(Q._mul(at, x), a),
            Q._mul(Q._mul(Q._mul(Q._mul(at, x), b), Q._inv(s)), Q._mul(Q._t(b), Q._mul(x, a))),
            -1.0,
        ),
        q,
    )
    assert _mat_close(rhs, x, 1e-9 * max(abs(v) for row in x for v in row))
    # closed loop: trace and determinant of the 2x2 A - B K put both eigenvalues inside the unit circle
    c = Q._add(a, Q._mul(b, k), -1.0)
    tr, det = c[0][0] + c[1][1], c[0][0] * c[1][1] - c[0][1] * c[1][0]
    assert abs(det) < 1.0 and abs(tr) < 1.0 + det


def test_the_flying_pair_is_the_whole_diagonal():
    geo = preset("quad_x", arm_length=0.305, km=0.02)
    # rotors 1, 2 and 3, 4 are the diagonals (PX4's quad x numbering)
    assert R.flying_pair(geo, (0.0, 1.0, 1.0, 1.0), 0.1) == (2, 3)
    assert R.flying_pair(geo, (1.0, 1.0, 1.0, 0.05), 0.1) == (0, 1)
    assert R.flying_pair(geo, (0.0, 0.0, 1.0, 1.0), 0.1) == (2, 3)  # two opposing rotors lost
    assert R.flying_pair(geo, (0.0, 1.0, 0.0, 1.0), 0.1) is None  # one of each diagonal: no pair left
    assert R.flying_pair(geo, (0.5, 1.0, 1.0, 1.0), 0.1) is None  # a partial loss is the allocator's
    assert R.flying_pair(preset("hexa_x"), (0.0,) + (1.0,) * 5, 0.1) is None


def _controller(name, **recovery):
    return {"controller": {**load_scenario(name).raw["controller"], "recovery": {"mode": "spin", **recovery}}}


def test_recovery_is_for_quadrotors_in_position_mode_and_its_settings_are_checked():
    with pytest.raises(ScenarioError, match="for quadrotors"):
        load_scenario("flight_hexa_x_rotor1_failure", _controller("flight_hexa_x_rotor1_failure"))
    with pytest.raises(ScenarioError, match="only with reference.mode: position"):
        load_scenario("ch4_rotor_1_loss50", _controller("ch4_rotor_1_loss50"))
    with pytest.raises(ScenarioError, match="spin_min"):
        load_scenario("flight_quad_x_rotor1_failure", _controller("flight_quad_x_rotor1_failure", spin_min=90.0))
    with pytest.raises(ScenarioError, match="controller.recovery.q_tilt"):
        load_scenario("flight_quad_x_rotor1_failure", _controller("flight_quad_x_rotor1_failure", q_tilt=-1.0))


def _spin(tr, rows):
    return [
        body_rates_from_euler_rates(tr["roll"][i], tr["pitch"][i], tr["droll"][i], tr["dpitch"][i], tr["dyaw"][i])[2]
        for i in rows
    ]


def _flown(name, overrides=None):
    from quadftc_ros.core.sim.engine import run_offline

    sc = load_scenario(name, overrides)
    r, tr = run_offline(sc)
    last = [i for i, t in enumerate(tr["t"]) if t > sc.duration - 10.0]
    return sc, r, tr, last


@pytest.mark.slow
@pytest.mark.parametrize("rotor", [1, 3])  # one of each diagonal (2 and 4 mirror them: the test below)
def test_a_quadrotor_that_lost_a_rotor_spins_steadily_and_holds_its_position(rotor):
    """Annunciated at 5 s during a 2 m hold: 20 s later not diverged, over the last 10 s horizontal
    error <= 0.5 m, altitude error <= 0.3 m, spin rate within 10% of its mean. The steady spin is
    where the pair's reaction torque meets the yaw damping: |r| = s_z (f_i + f_j) / kd6 = 0.02 m
    x m g / 0.01 N m s = 12.0 rad/s (the pair carries the weight)."""
    sc, r, tr, last = _flown(f"flight_quad_x_rotor{rotor}_failure")
    assert not r["diverged"] and r["recovery"]["engaged_at"] == 5.0 and r["recovery"]["mode"] == "spin"
    assert max(math.hypot(tr["x"][i], tr["y"][i]) for i in last) <= 0.5
    assert max(abs(tr["z"][i] - 2.0) for i in last) <= 0.3
    spin = _spin(tr, last)
    mean = sum(spin) / len(spin)
    assert (max(spin) - min(spin)) / abs(mean) < 0.1
    expected = 0.02 * sc.vehicle.mass * sc.vehicle.gravity / sc.vehicle.drag[5]
    assert abs(mean) == pytest.approx(expected, rel=0.02)
    # the pair spins the body the way its reaction torque turns it: rotors 3, 4 (cw) one way, 1, 2 the other
    assert (mean > 0) == (rotor in (1, 2))
    lost, partner = rotor - 1, {0: 1, 1: 0, 2: 3, 3: 2}[rotor - 1]
    # the partner brakes (at most) until the spin passes spin_min, then it is idled for good; the
    # pair's reaction torque, s_z m g = 0.12 N m on Jz = 0.0309 kg m^2, takes at least 0.39 s to 1.5 rad/s
    rows = range(int(5.0 * sc.control_rate), len(tr["t"]))
    spun = next(i for i, w in zip(rows, _spin(tr, rows)) if abs(w) >= sc.recovery.spin_min)
    assert 5.39 < tr["t"][spun] < 6.0
    assert max(tr[f"f{lost + 1}"][spun:]) == 0.0 and max(tr[f"f{partner + 1}"][spun + 500 :]) < 1e-6


@pytest.mark.slow
def test_two_opposing_rotors_lost_and_the_same_vehicle_without_the_recovery():
    sc, r, tr, last = _flown("flight_quad_x_rotors12_failure")
    assert not r["diverged"] and max(math.hypot(tr["x"][i], tr["y"][i]) for i in last) <= 1.0
    assert max(abs(tr["z"][i] - 2.0) for i in last) <= 0.3
    # without it the allocator flies the same pair with nothing to steer a spinning body: it drifts
    # away (13 m by 25 s, tilting up to 58 deg; without the drag it would leave the 50 m box)
    _, r, _, _ = _flown("flight_quad_x_rotor1_failure", _controller("flight_quad_x_rotor1_failure", mode="none"))
    assert r["position"]["final_error_m"] > 5.0 and r.get("recovery") is None


def test_rotor_failure_scenarios_mirror_each_other():
    """Rotors 1 and 2 (and 3 and 4) are mirror images through the body z axis: the same position
    error to rounding, 6 s into the flight."""
    a = _flown("flight_quad_x_rotor1_failure", {"duration": 6.0})[1]
    b = _flown("flight_quad_x_rotor2_failure", {"duration": 6.0})[1]
    assert a["position"]["final_error_m"] == pytest.approx(b["position"]["final_error_m"], rel=1e-9, abs=1e-12)
    assert a["position"]["peak_tilt_deg"] == pytest.approx(b["position"]["peak_tilt_deg"], rel=1e-9)


@pytest.mark.slow
def test_a_rotor_failure_on_the_way_to_a_corner_and_the_rest_of_the_square_flown_spinning():
    """flight_quad_x_rotor2_failure_waypoints: rotor 2 fails at 6 s while the vehicle flies to the
    second corner; spinning, it reaches every corner within 0.25 m by the end of its hold."""
    sc, r, tr, _ = _flown("flight_quad_x_rotor2_failure_waypoints")
    assert not r["diverged"] and r["recovery"]["engaged_at"] == 6.0
    wps = sc.reference.waypoints
    for k, w in enumerate(wps):
        t_end = wps[k + 1].time if k + 1 < len(wps) else sc.duration
        i = round((t_end - 0.001) * sc.control_rate)
        assert math.dist((tr["x"][i], tr["y"][i], tr["z"][i]), w.position) < 0.25, k


@pytest.mark.slow
def test_the_detector_s_verdict_engages_the_recovery_on_a_silent_failure_with_noise():
    """flight_quad_x_rotor1_failure_detected: the silent failure is declared within 0.1 s, the
    recovery engages on that verdict, and over the last 10 s the vehicle is within 0.5 m across and
    0.3 m in height (the transient before the verdict costs far more: docs/flight.md)."""
    sc, r, tr, last = _flown("flight_quad_x_rotor1_failure_detected")
    (first, *_) = r["detection"]["detections"]
    assert first["rotor"] == 1 and 5.0 < first["time"] < 5.1
    assert not r["diverged"] and 5.0 < r["recovery"]["engaged_at"] < 5.1
    assert max(math.hypot(tr["x"][i], tr["y"][i]) for i in last) <= 0.5
    assert max(abs(tr["z"][i] - 2.0) for i in last) <= 0.3


def _braking(rates, spin=0.0, partner_brake=15.0):
    """The partner's thrust command (N) of a recovery just engaged on rotors 3, 4 (rotor 1 lost,
    rotor 2 its partner), level and still at the setpoint, the body turning at (p, q) = ``rates``
    rad/s and spinning at ``spin``; and the recovery."""
    from types import SimpleNamespace as NS

    sc = load_scenario("flight_quad_x_rotor1_failure")
    settings = R.RecoverySettings(mode="spin", partner_brake=partner_brake)
    rec = R.SpinRecovery(sc.vehicle, sc.vehicle.geometry, sc.dt_ns * 1e-9, settings)
    rec.engage((2, 3), (0.0, 0.0, 2.0), partner=1)
    state = NS(values=(0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *rates, spin))
    _, alloc = rec.update(0.0, state, NS(position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0)))
    return alloc.thrust[1], rec, state


def test_the_partner_only_brakes_a_turn_it_can_push_against_and_only_before_the_spin():
    """Rotor 2 at (-a, a) pushes roll and pitch up together (b = arm s / J = 0.2157 / 0.0154 rad/s^2
    per N about each): against a turn (p, q) = (-1, -1) rad/s it asks partner_brake |p| / b =
    15 / 14.0 = 1.07 N, so that each rate decays at 15 1/s; a turn the other way it cannot slow and
    leaves alone (pushing would only speed it up)."""
    sc = load_scenario("flight_quad_x_rotor1_failure")
    b = sc.vehicle.geometry.scales[0] / sc.vehicle.inertia[0]
    f, rec, _ = _braking((-1.0, -1.0))
    assert f == pytest.approx(15.0 / b, rel=1e-12)
    assert _braking((1.0, 1.0))[0] == 0.0
    assert abs(_braking((-1.0, 1.0))[0]) < 1e-12  # a turn about the axis the pair pushes on: the pair's to stop
    # the spin built up: the pair steers both axes, the partner stays idle even if the spin falls again
    f, rec, state = _braking((-1.0, -1.0), spin=1.6)  # past spin_min (rotors 3, 4 spin the body positive)
    assert f == 0.0 and rec.partner is None
    still = type(state)(values=(*state.values[:11], 0.0))
    assert rec.update(0.001, still, type(state)(position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0)))[1].thrust[1] == 0.0
    assert _braking((-1.0, -1.0), partner_brake=0.0)[0] == 0.0  # 0: idled from the start


@pytest.mark.slow
def test_the_partner_s_brake_saves_an_upset_the_pair_alone_cannot_stop():
    """Upset-study member 42 (config/studies/quad_x_upset_recovery.yaml): 10 m up, tilted 20.9 and
    -37.9 deg, turning at -89 and -213 deg/s, rotor 3 fails 1 ms in. Its turn has 1.4 rad/s along
    rotor 4's push: with the brake the vehicle is back within 0.5 m by 15 s; without it the pair
    fights the turn alone and the vehicle falls more than 12 m."""
    base = {
        "duration": 15.0,
        "initial": {
            "position": [0.0, 0.0, 10.0],
            "attitude_deg": [20.9, -37.9, 0.0],
            "rates_deg": [-89.0, -213.0, 0.0],
        },
        "events": [{"time": 0.001, "type": "rotor_failure", "rotors": [3], "annunciated": True}],
    }
    _, r, _, _ = _flown("flight_quad_x_rotor1_failure", base)
    assert not r["diverged"] and r["position"]["final_error_m"] <= 0.5
    assert r["position"]["peak_error_after_fault_m"] < 12.0
    _, r, _, _ = _flown(
        "flight_quad_x_rotor1_failure", {**base, **_controller("flight_quad_x_rotor1_failure", partner_brake=0.0)}
    )
    assert r["diverged"] or r["position"]["peak_error_after_fault_m"] > 12.0
