"""Loop timing from known tick times."""

import pytest

from quadftc_ros.nodes.looptiming import LoopTiming


def test_a_regular_loop_has_no_jitter_and_a_real_time_factor_of_one():
    lt = LoopTiming(0.001)
    for k in range(1001):
        lt.tick(k * 0.001, command_age=0.002)
    w = lt.window(1.0)
    assert w["ticks"] == 1001 and w["missed_deadlines"] == 0
    assert w["jitter_max_ms"] == pytest.approx(0.0, abs=1e-9)
    assert w["real_time_factor"] == pytest.approx(1.001)
    assert w["command_age_p50_ms"] == pytest.approx(2.0) and w["command_age_max_ms"] == pytest.approx(2.0)


def test_skipped_periods_count_as_missed_deadlines():
    lt = LoopTiming(0.001)
    times = [0.000, 0.001, 0.002, 0.0055, 0.0065, 0.0105]  # gaps of 3.5 and 4 periods
    for t in times:
        lt.tick(t)
    w = lt.window(0.011)
    assert w["missed_deadlines"] == 2 + 3  # round(3.5) - 1, round(4) - 1
    assert w["jitter_max_ms"] == pytest.approx(3.0)
    assert w["ticks"] + w["missed_deadlines"] == pytest.approx(0.011 / 0.001, abs=1)
    assert w["real_time_factor"] == pytest.approx(6 * 0.001 / 0.011)
    lt.tick(0.0115)
    w2 = lt.window(0.012)
    assert w2["ticks"] == 1 and w2["missed_deadlines"] == 0 and w2["missed_deadlines_total"] == 5


def test_a_bad_period_is_refused():
    with pytest.raises(ValueError, match="period"):
        LoopTiming(0.0)


def test_a_stall_across_two_windows_is_split_so_each_window_fills_its_time():
    """Ticks at 0 and 1 ms, a window reported at 4.2 ms inside the stall, the next tick at 6 ms:
    the first window takes the 2 deadlines surely missed by then (2 and 3 ms; 4 ms was only 0.2 ms
    ago), the second the 2 left; each fills its wall time to within a period and a half, and the
    total is the stall's 4 (before, the second window took all 4 and the first none)."""
    lt = LoopTiming(0.001)
    lt.tick(0.0)
    lt.tick(0.001)
    w1 = lt.window(0.0042)
    lt.tick(0.006)
    w2 = lt.window(0.0065)
    assert (w1["ticks"], w1["missed_deadlines"]) == (2, 2) and (w2["ticks"], w2["missed_deadlines"]) == (1, 2)
    assert w2["missed_deadlines_total"] == 4
    for w, wall in ((w1, 0.0042), (w2, 0.0065 - 0.0042)):
        assert abs(w["ticks"] + w["missed_deadlines"] - wall / 0.001) <= 1.5


def test_a_late_tick_that_the_timer_catches_up_on_misses_no_deadline():
    """An rcl timer less than a period late fires late and then early, on its schedule: ticks at 0,
    1.6, 2, 3.9, 4 and 5 ms miss nothing (read from the intervals alone, 1.6 and 1.9 periods, they
    were two skipped periods). A tick 1.4 ms after a period was due is the next period's: the one
    it was due in was skipped."""
    lt = LoopTiming(0.001)
    for t in (0.0, 0.0016, 0.002, 0.0039, 0.004, 0.005):
        lt.tick(t)
    w = lt.window(0.0055)
    assert (w["ticks"], w["missed_deadlines"]) == (6, 0)
    lt.tick(0.0074)  # due at 6 ms, 1.4 ms late: the 6 ms period was skipped, this is the 7 ms one
    lt.tick(0.008)
    w = lt.window(0.0085)
    assert (w["ticks"], w["missed_deadlines"], w["missed_deadlines_total"]) == (2, 1, 1)
    for w_, wall in ((w, 0.0085 - 0.0055),):
        assert abs(w_["ticks"] + w_["missed_deadlines"] - wall / 0.001) <= 1.5
