"""The fault detector: estimates that converge to the true effectiveness, the right rotor
isolated, quiet when nothing is wrong, and an allocator that flies better for it."""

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
