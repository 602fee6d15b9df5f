"""The fault detector: estimates that converge to the true effectiveness, the right rotor
isolated, quiet when nothing is wrong (payload, centre of gravity, wind and manoeuvres included),
and an allocator that flies better for it."""

import pytest

from quadftc_ros.core.errors import ScenarioError
from quadftc_ros.core.faults.detection import DetectorSettings, solve
from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.sim.engine import run_offline

NOISY = "flight_quad_x_noisy_rotor1_loss50"


def run(name, events, duration, **over):
    result, _ = run_offline(load_scenario(name, {"duration": duration, "events": events, **over}))
    return result


def test_solve_is_gaussian_elimination():
    A = [[4.0, 1.0, 0.5], [1.0, 3.0, -1.0], [0.5, -1.0, 2.0]]
    x = [1.0, -2.0, 0.25]
    c = [sum(a * b for a, b in zip(row, x)) for row in A]
    assert solve(A, c) == pytest.approx(x, abs=1e-12)


@pytest.mark.slow
def test_noise_free_hover_estimates_every_rotor_healthy_and_declares_nothing():
    r = run("flight_quad_x_rotor1_loss50", [], 4.0, detector={})
    assert r["detection"]["detections"] == []
    assert r["detection"]["final_estimate"] == pytest.approx([1.0] * 4, abs=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
def test_a_noisy_quad_x_isolates_the_rotor_that_lost_half_and_estimates_its_half(rotor):
    ev = [{"time": 5.0, "type": "rotor_loss", "rotors": [rotor], "effectiveness": 0.5}]
    r = run(NOISY, ev, 6.0, detector={})
    first = r["detection"]["detections"][0]
    assert first["rotor"] == rotor and first["kind"] == "loss" and 5.0 < first["time"] < 5.3
    est = r["detection"]["final_estimate"]
    assert est[rotor - 1] == pytest.approx(0.5, abs=0.03)  # single fault: the others held at 1
    assert [b for i, b in enumerate(est) if i != rotor - 1] == [1.0, 1.0, 1.0]


@pytest.mark.slow
@pytest.mark.parametrize("rotor", [1, 3])
def test_a_hexarotor_failure_is_isolated_and_reported_as_a_failure(rotor):
    """Six unknowns, four equations: the full estimate smears over the neighbours until the
    single-fault assumption reduces the regression; then the failed rotor reads 0."""
    ev = [{"time": 5.0, "type": "rotor_failure", "rotors": [rotor]}]
    r = run("flight_hexa_ppnnpn_rotor1_failure", ev, 6.0, detector={})
    dets = r["detection"]["detections"]
    assert {d["rotor"] for d in dets} == {rotor} and dets[-1]["kind"] == "failure"
    assert r["detection"]["final_estimate"][rotor - 1] == pytest.approx(0.0, abs=0.03)


@pytest.mark.slow
def test_the_active_scheme_recovers_better_than_the_passive_one_on_the_same_silent_loss():
    """A silent 50% loss on the noisy quad_x: passive (told nothing) against active (the
    detector's belief handed to the allocator), the same noise."""
    ev = [{"time": 5.0, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5}]
    base = load_scenario(NOISY).raw["controller"]
    passive = run(NOISY, ev, 8.0)
    active = run(NOISY, ev, 8.0, controller=dict(base, fault_source="detector"))
    assert active["detection"]["detections"][0]["rotor"] == 1
    assert active["position"]["peak_error_after_fault_m"] < 0.5 * passive["position"]["peak_error_after_fault_m"]


def test_bad_detector_settings_and_fault_sources_are_refused():
    with pytest.raises(ScenarioError, match="detector.threshold"):
        load_scenario(NOISY, {"detector": {"threshold": 2}})
    with pytest.raises(ScenarioError, match="controller.fault_source"):
        load_scenario(NOISY, {"controller": {"type": "lyapunov", "fault_source": "oracle"}})
    assert DetectorSettings().max_faults == 1


WAYPOINTS = {
    "mode": "position",
    "waypoints": [
        {"time": 0.0, "position": [0.0, 0.0, 2.0]},
        {"time": 3.0, "position": [3.0, 0.0, 2.0]},
        {"time": 6.0, "position": [3.0, 3.0, 3.0]},
        {"time": 9.0, "position": [0.0, 0.0, 2.0]},
    ],
}
DRAG = {"geometry": "quad_x", "arm_length": 0.305, "torque_ratio": 0.02, "drag": [0.1, 0.1, 0.1, 0.01, 0.01, 0.01]}
GUSTS = {"wind": [5.0, 0.0, 0.0], "gust_intensity": [0.95, 0.95, 0.5], "gust_length": [67.0, 67.0, 10.0], "seed": 1}


@pytest.mark.slow
@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
@pytest.mark.parametrize("effectiveness", [0.9, 0.8])
def test_the_residual_test_isolates_a_10_or_20_percent_loss_within_a_tenth_of_a_second(rotor, effectiveness):
    """What the estimate threshold missed every time (its estimate biased towards healthy: 0.93
    for a 10% loss against the 0.8 threshold): the residual test declares it, names the rotor and,
    the regression reduced to that rotor, reads its effectiveness."""
    ev = [{"time": 5.0, "type": "rotor_loss", "rotors": [rotor], "effectiveness": effectiveness}]
    r = run(NOISY, ev, 6.0, detector={})
    (first,) = r["detection"]["detections"]
    assert first["rotor"] == rotor and first["kind"] == "loss" and 5.0 < first["time"] < 5.1
    est = r["detection"]["final_estimate"]
    assert est[rotor - 1] == pytest.approx(effectiveness, abs=0.02)
    assert [b for i, b in enumerate(est) if i != rotor - 1] == [1.0, 1.0, 1.0]
    old = run(NOISY, ev, 6.0, detector={"test": "estimate"})  # the earlier scheme, for the record
    assert old["detection"]["detections"] == []


@pytest.mark.slow
@pytest.mark.parametrize(
    "case",
    ["payload +30%", "payload -30%", "centre of gravity 2 cm", "wind 5 m/s with gusts"],
)
def test_no_false_alarm_in_waypoint_flight_with_a_payload_a_centre_of_gravity_offset_or_wind(case):
    """12 s of noisy waypoint flight (three 3-4 m moves) with what the plant has and the
    detector's model does not: a payload of +-30% mass and inertia at 5 s, in the middle of a
    move; the centre of mass 2 cm off; wind with gusts on the airframe's drag."""
    over = {"reference": WAYPOINTS, "detector": {}}
    if case.startswith("payload"):
        scale = 1.3 if "+" in case else 0.7
        over["events"] = [{"time": 5.0, "type": "uncertainty", "mass_scale": scale, "inertia_scale": scale}]
    else:
        over["events"] = []
        over["vehicle"] = DRAG
        over["disturbance"] = {"cog_offset": [0.02, 0.0, 0.0]} if "gravity" in case else GUSTS
    r = run(NOISY, over.pop("events"), 12.0, **over)
    assert r["detection"]["detections"] == []
    if case == "payload +30%":  # the earlier scheme took this payload for a rotor fault
        over["detector"] = {"test": "estimate"}
        old = run(NOISY, [{"time": 5.0, "type": "uncertainty", "mass_scale": 1.3, "inertia_scale": 1.3}], 12.0, **over)
        assert old["detection"]["detections"]


@pytest.mark.slow
def test_no_false_alarm_from_a_payload_at_the_bound_taken_on_after_a_move_in_wind_with_the_centre_of_gravity_off():
    """All of them at once, as in a false alarm of the air study with the manoeuvre spread a fixed
    10% of the predicted moment (rotor 3 named 70 ms after the payload): mass up 27%, inertia down
    30% (the bound) 0.8 s after a waypoint step, in 2.7 m/s of wind with gusts, the centre of mass
    1.8 cm off. The spread half of model_error explains the inertia changing within the window."""
    waypoints = {"mode": "position", "waypoints": [
        {"time": 0.0, "position": [0.0, 0.0, 2.0]}, {"time": 4.0, "position": [3.0, 0.0, 2.0]},
    ]}  # fmt: skip
    events = [
        {"time": 0.0, "type": "uncertainty", "mass_scale": 1.046},
        {"time": 4.7926, "type": "uncertainty", "mass_scale": 1.2734, "inertia_scale": 0.7033},
    ]
    air = dict(GUSTS, wind=[-0.655, 2.610, 0.0], seed=916730, cog_offset=[-0.0133, 0.0128, 0.0])
    sensor = dict(load_scenario(NOISY).raw["sensor"], seed=819)
    r = run(NOISY, events, 6.0, reference=waypoints, vehicle=DRAG, disturbance=air, sensor=sensor, detector={})
    assert r["detection"]["detections"] == []


@pytest.mark.slow
def test_a_loss_during_waypoint_flight_in_gusts_is_isolated():
    """The manoeuvre's predicted angular accelerations are what the inertia term may explain; the
    loss's residual in steady flight is not: rotor 1, not its neighbour (unbounded, it was rotor 4)."""
    ev = [{"time": 5.0, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.9}]
    r = run(NOISY, ev, 6.0, reference=WAYPOINTS, vehicle=DRAG, disturbance=GUSTS, detector={})
    (first,) = r["detection"]["detections"]
    assert first["rotor"] == 1 and 5.0 < first["time"] < 5.1


def test_bad_residual_test_settings_are_refused():
    with pytest.raises(ScenarioError, match="detector.test"):
        load_scenario(NOISY, {"detector": {"test": "cusum"}})
    with pytest.raises(ScenarioError, match="detector.glr_threshold"):
        load_scenario(NOISY, {"detector": {"glr_threshold": 0.0}})
    with pytest.raises(ScenarioError, match="detector.model_error"):
        load_scenario(NOISY, {"detector": {"model_error": 1.0}})


@pytest.mark.slow
def test_a_stuck_rotor_named_as_the_rotor_opposite_is_re_isolated_and_reported_stuck():
    """Rotor 1 stuck at its thrust of the moment: while it delivers more than it is commanded the
    fast test reads a loss of rotor 2 (the rotor opposite, in roll and pitch); the slower test
    (its thrust not following its command) moves the verdict to rotor 1 once its window has filled
    and, once the reduced estimate has settled, reports it stuck. (Seed 7 is one in which the fast
    test names rotor 2.)"""
    sensor = {**load_scenario(NOISY).raw["sensor"], "seed": 7}
    ev = [{"time": 3.7, "type": "rotor_stuck", "rotors": [1]}]
    r = run(NOISY, ev, 6.0, detector={}, sensor=sensor)
    dets = r["detection"]["detections"]
    assert dets[0]["rotor"] == 2 and dets[0]["kind"] == "loss"
    assert [d["rotor"] for d in dets[1:]] == [1, 1] and dets[-1]["kind"] == "stuck"
    # (the verdict moves once the slower window, verify_time, has filled after the declaration)
    assert dets[0]["time"] + 1.0 <= dets[1]["time"] < dets[2]["time"] < dets[0]["time"] + 2.0
    off = run(NOISY, ev, 6.0, detector={"verify_time": 0.0}, sensor=sensor)  # without the slower test
    assert [d["rotor"] for d in off["detection"]["detections"]] == [2]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["rotor_loss", "rotor_failure"])
def test_a_deep_loss_and_a_failure_are_not_reported_stuck(kind):
    """A 70% loss still delivers a share of its command (its thrust follows the command's changes,
    30% of them), a failure delivers nothing: neither is stuck, and the verdict stays on the rotor."""
    ev = [{"time": 3.3, "type": kind, "rotors": [3], **({"effectiveness": 0.3} if kind == "rotor_loss" else {})}]
    r = run(NOISY, ev, 6.0, detector={})
    dets = r["detection"]["detections"]
    assert {d["rotor"] for d in dets} == {3}
    assert dets[-1]["kind"] == ("loss" if kind == "rotor_loss" else "failure")
