"""The live gain rule (core/control/live_gains.py): at most a factor live_gain_step per change,
and a gain changes again only live_gain_interval s of sim time after its last change."""

from quadftc_ros.core.control.live_gains import change_problem, is_gain


def test_a_change_within_the_step_passes_and_a_larger_jump_is_refused_with_the_rule():
    assert change_problem("lyapunov.ka_z", 5.0, 10.0, 1.0, None, 2.0, 0.5) is None  # exactly 2x
    assert change_problem("lyapunov.ka_z", 5.0, 2.5, 1.0, None, 2.0, 0.5) is None  # exactly 1/2
    why = change_problem("lyapunov.ka_z", 5.0, 1e6, 1.0, None, 2.0, 0.5)
    assert "2e+05x" in why and "live_gain_step" in why
    assert "0.5..2x" in change_problem("position.kp", 6.0, 2.9, 1.0, None, 2.0, 0.5)


def test_a_gain_changes_again_only_after_the_interval_of_sim_time():
    assert change_problem("adaptive.gamma_z", 0.5, 0.6, 1.2, 1.0, 2.0, 0.5).startswith(
        "adaptive.gamma_z: changed 0.200 s"
    )
    assert change_problem("adaptive.gamma_z", 0.5, 0.6, 1.5, 1.0, 2.0, 0.5) is None
    assert change_problem("adaptive.gamma_z", 0.5, 0.6, None, 1.0, 2.0, 0.5) is None  # no state yet: no sim time


def test_only_feedback_gains_are_bound():
    assert is_gain("lyapunov.kb_yaw") and is_gain("position.ki") and is_gain("adaptive.c2_roll")
    assert not is_gain("position.tilt_max_deg") and not is_gain("adaptive.alpha_max") and not is_gain("state_timeout")
    assert change_problem("position.tilt_max_deg", 30.0, 80.0, 1.0, 0.9, 2.0, 0.5) is None
