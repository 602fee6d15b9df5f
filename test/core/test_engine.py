"""The offline engine against numbers derived by hand.

Altitude loop in steady state on the ramp z_r = 1 + 0.1 t: with thrust factor beta (the
plant delivers beta times the commanded total thrust) the error e = z_r - z settles at
    e_ss = g (1/beta - 1) / (1 + ka kb).
With rotor faults the attitude loops rebalance the moments; the total thrust factor is then
the harmonic mean of the b_i (rotor i delivers b_i F_i while F_i = u1/4 / b_i per rotor
after rebalancing), so every single rotor at 50% gives the same altitude error.
"""

import pytest

from quadftc_ros.core.sim.engine import run_offline

G = 9.81


def e_ss(beta, ka, kb):
    return G * (1 / beta - 1) / (1 + ka * kb)


def rotor_loss(rotors, eff, t=10.0):
    return [{"time": t, "type": "rotor_loss", "rotors": rotors, "effectiveness": eff}]


@pytest.mark.slow
@pytest.mark.parametrize("ka, kb", [(1.0, 3.0), (5.0, 30.0)])
def test_fault_free_tracking_error_is_near_zero(thesis_scenario, ka, kb):
    r, _ = run_offline(thesis_scenario(controller={"type": "lyapunov", "ka": ka, "kb": kb}))
    assert not r["diverged"]
    assert abs(r["final_error"]["z"]) < 1e-9
    for ch in ("roll", "pitch", "yaw"):
        assert abs(r["final_error"][ch]) < 1e-9
    assert all(r["meets_5pct"].values())


@pytest.mark.slow
@pytest.mark.parametrize("b", [0.5, 0.2])
@pytest.mark.parametrize("ka, kb", [(5.0, 30.0), (1.0, 3.0)])
def test_all_four_rotors_give_analytic_altitude_error(thesis_scenario, b, ka, kb):
    sc = thesis_scenario(controller={"type": "lyapunov", "ka": ka, "kb": kb}, events=rotor_loss([1, 2, 3, 4], b))
    r, _ = run_offline(sc)
    assert r["final_error"]["z"] == pytest.approx(e_ss(b, ka, kb), rel=0.01)
    # Equal loss on all rotors leaves the moments balanced: angles unaffected.
    for ch in ("roll", "pitch", "yaw"):
        assert abs(r["final_error"][ch]) < 1e-9


@pytest.mark.slow
def test_single_rotor_loss_altitude_error_is_the_same_for_every_rotor(thesis_scenario):
    errors = []
    for rotor in (1, 2, 3, 4):
        r, _ = run_offline(thesis_scenario(events=rotor_loss([rotor], 0.5)))
        assert not r["diverged"]
        errors.append(r["final_error"]["z"])
    beta = 4 / (3 + 1 / 0.5)  # harmonic mean of (0.5, 1, 1, 1)
    for e in errors:
        assert e == pytest.approx(errors[0], rel=1e-6)
        assert e == pytest.approx(e_ss(beta, 5, 30), rel=0.01)


@pytest.mark.slow
def test_mirror_rotors_give_mirrored_attitude_errors(thesis_scenario):
    # Rotors 1 (rear) and 3 (front) act on pitch with opposite signs and on yaw alike:
    # at 50% loss the final pitch errors have opposite sign (Table 4-3 vs 4-5 pattern).
    r1, _ = run_offline(thesis_scenario(events=rotor_loss([1], 0.5)))
    r3, _ = run_offline(thesis_scenario(events=rotor_loss([3], 0.5)))
    assert r1["final_error"]["pitch"] * r3["final_error"]["pitch"] < 0
    assert abs(r1["final_error"]["roll"]) < 1e-6 and abs(r3["final_error"]["roll"]) < 1e-6


@pytest.mark.slow
def test_adaptive_holds_altitude_after_80pct_loss_at_fine_step(thesis_scenario):
    sc = thesis_scenario(
        control_rate=5000.0,
        controller={"type": "adaptive"},
        events=[{"time": 5.0, "type": "channel_loss", "channels": [1, 2, 3, 4], "effectiveness": 0.2}],
    )
    r, trace = run_offline(sc)
    assert not r["diverged"]
    assert abs(r["final_error"]["z"]) < 5e-3
    # alpha_hat_1 ends above 1/b* = 5: it cannot drop below what the fault demands.
    assert r["final_estimates"][0] > 1.0


def test_adaptive_at_coarse_step_is_flagged_as_diverged(thesis_scenario):
    sc = thesis_scenario(control_rate=1000.0, controller={"type": "adaptive"}, duration=5.0)
    r, _ = run_offline(sc)
    assert r["diverged"] is True
    assert r["divergence_reason"] in ("attitude beyond 90 deg", "non-finite state", "non-finite control")
    assert r["meets_5pct"] == {"z": False, "roll": False, "pitch": False, "yaw": False}


@pytest.mark.slow
def test_fixed_gain_mass_uncertainty_error(thesis_scenario):
    # Plant mass halved (physical reading): beta = m / m' = 2, so e_ss = g (1/2 - 1)/(1 + ka kb).
    sc = thesis_scenario(events=[{"time": 5.0, "type": "uncertainty", "mass_scale": 0.5, "inertia_scale": 0.5}])
    r, _ = run_offline(sc)
    assert r["final_error"]["z"] == pytest.approx(e_ss(2.0, 5, 30), rel=0.01)


def test_lyapunov_function_does_not_increase_fault_free(thesis_scenario):
    _, trace = run_offline(thesis_scenario(duration=5.0))
    v = list(trace["lyapunov"])
    assert v[0] > 1.0
    # dV2/dt = -ka z1^2 - kb z2^2 <= 0 on the nominal loop; allow integration rounding.
    assert all(b <= a * (1 + 1e-9) + 1e-15 for a, b in zip(v, v[1:]))


@pytest.mark.slow
def test_metrics_overshoot_settling_and_fault_peak(thesis_scenario):
    r, trace = run_offline(thesis_scenario(events=rotor_loss([1, 2, 3, 4], 0.5)))
    assert r["settling_time"]["z"] is not None and 0 < r["settling_time"]["z"] < 10
    assert r["peak_error_after_fault"]["z"] >= abs(r["final_error"]["z"]) - 1e-12
    assert r["rms_error"]["z"] > 0
    assert r["steps"] == 30000 and r["final_time"] == pytest.approx(30.0)
    assert len(trace) == 30001


def test_physics_substeps_converge(thesis_scenario):
    a, _ = run_offline(thesis_scenario(duration=2.0, physics_substeps=1))
    b, _ = run_offline(thesis_scenario(duration=2.0, physics_substeps=4))
    for ch in ("z", "roll"):
        assert a["final_error"][ch] == pytest.approx(b["final_error"][ch], abs=1e-6)
