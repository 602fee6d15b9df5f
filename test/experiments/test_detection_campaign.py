"""The detector campaign's bookkeeping: delays, isolation, misses and false alarms counted as
defined, on rows whose answers are known; and one real run of each kind."""

import math

import pytest

from quadftc_ros.experiments import detection as D


def row(kind, rotor, eff, fault_time, det_rotor=None, det_time=None):
    first = None if det_rotor is None else {"rotor": det_rotor, "time": det_time, "kind": "loss", "estimate": 0.7}
    return {"kind": kind, "rotor": rotor, "effectiveness": eff, "seed": 0, "fault_time": fault_time, "first": first}


def test_summary_counts_delays_isolation_misses_and_false_alarms_as_defined():
    rows = [
        row("fault", 1, 0.5, 1.0, 1, 1.1),  # 100 ms, right rotor
        row("fault", 1, 0.5, 1.0, 1, 1.3),  # 300 ms
        row("fault", 1, 0.5, 1.0, 2, 1.2),  # 200 ms, wrong rotor
        row("fault", 1, 0.5, 1.0),  # missed
        row("fault", 1, 0.5, 1.5, 1, 1.2),  # an alarm before the fault
        row("fault", 1, 0.5, 1.0, 1, 1.0 + D.WINDOW + 0.01),  # after the window: missed
        row("free", 0, 1.0, None),
        row("free", 0, 1.0, None, 3, 0.9),
    ]
    s = {x["case"]: x for x in D.summarise(rows)}
    r1 = s["rotor 1 at 50%"]
    assert r1["runs"] == 6
    assert r1["delay_median_ms"] == pytest.approx(200.0)
    assert r1["delay_p95_ms"] == pytest.approx(290.0)  # linear between 200 and 300 at 0.95 of 2 gaps
    assert r1["isolated"] == pytest.approx(2 / 6) and r1["missed"] == pytest.approx(2 / 6)
    assert r1["alarm_before_fault"] == pytest.approx(1 / 6)
    assert s["fault free"]["false_alarms"] == 0.5
    table = D.summary_table(D.summarise(rows))
    assert "| rotor 1 at 50% | 6 | 200 ms | 290 ms | 33.3% | 33.3% | 16.7% before the fault |" in table


def test_the_confusion_matrix_and_the_delays_count_first_detections_as_defined(tmp_path):
    rows = [
        row("fault", 1, 0.5, 1.0, 1, 1.04),  # right, 40 ms
        row("fault", 1, 0.0, 1.0, 1, 1.03),  # right, 30 ms (a failure)
        row("fault", 1, 0.5, 1.0, 2, 1.05),  # named 2
        row("fault", 1, 0.5, 1.0),  # none
        row("fault", 1, 0.5, 1.0, 1, 1.0 + D.WINDOW + 0.01),  # too late: none within the window
        row("fault", 2, 0.5, 1.5, 2, 1.2),  # before the fault
        row("fault", 2, 0.5, 1.0, 2, 1.06),  # right, 60 ms
        row("free", 0, 1.0, None, 3, 0.9),  # fault free: not in the matrix
    ]
    conf = D.confusion(rows)
    assert conf[1] == {"named": {1: 2, 2: 1}, "none": 2, "before": 0, "runs": 5}
    assert conf[2] == {"named": {2: 1}, "none": 0, "before": 1, "runs": 2}
    table = D.confusion_table(conf)
    assert "| 1 | 5 | 2 | 1 | 2 | 0 |" in table and "| 2 | 2 | 0 | 1 | 0 | 1 |" in table
    delays = D.delays_by_size(rows)
    assert delays[0.5][1] == 6 and delays[0.5][0] == pytest.approx([0.04, 0.06])
    assert delays[0.0] == (pytest.approx([0.03]), 1)
    D.delay_figure(rows, tmp_path / "delays.png")
    assert (tmp_path / "delays.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.compiled
def test_campaign_runs_of_each_kind_detect_the_fault_stay_quiet_without_one_and_match_the_offline_engine():
    from quadftc_ros.core.sim.engine import run_offline

    cases = [("fault", 2, 0.0, 3), ("fault", 3, 0.8, 5), ("free", 0, 1.0, 3)]
    rows = D.run_cases(cases)
    failure, loss, free = rows
    assert failure["first"]["rotor"] == 2 and 0 < failure["first"]["time"] - failure["fault_time"] < D.WINDOW
    assert loss["first"]["rotor"] == 3 and 0 < loss["first"]["time"] - loss["fault_time"] < D.WINDOW
    assert free["first"] is None
    for case, row in zip(cases, rows):  # the compiled loop flies them as the single-trial engine does
        sc, t = D._case_scenario(case)
        assert row == D._row(case, t, run_offline(sc)[0])


def roc_row(h, eff, det_time=None, det_rotor=0, fault_time=10.0, rotor="[2]"):
    return {
        "detector.glr_threshold": h, "events[2].effectiveness": eff, "events[2].rotors": rotor,
        "events[2].time": fault_time, "final_time": 20.0, "detections": 0 if det_time is None else 1,
        "first_detection_time": math.nan if det_time is None else det_time, "first_detection_rotor": det_rotor,
    }  # fmt: skip


def test_the_operating_curve_counts_false_alarms_per_hour_and_losses_caught_as_defined():
    rows = [
        roc_row(50.0, 1.0, det_time=7.0, det_rotor=1),  # a false alarm in a flight without a fault
        roc_row(50.0, 1.0),
        roc_row(50.0, 0.9, det_time=5.0, det_rotor=2),  # before its fault: a false alarm, not a catch
        roc_row(50.0, 0.9, det_time=10.05, det_rotor=2),  # caught, 50 ms
        roc_row(50.0, 0.9, det_time=10.2, det_rotor=3),  # the wrong rotor
        roc_row(50.0, 0.9, det_time=10.6, det_rotor=2),  # too late
        roc_row(200.0, 0.9, det_time=10.1, det_rotor=2),
        roc_row(200.0, 1.0),
    ]
    low, high = D.operating_curve(rows)
    assert low["threshold"] == 50.0 and low["false_alarms"] == 2
    # fault-free exposure: 2 whole flights and the four faulty ones until their faults
    assert low["hours_without_fault"] == pytest.approx((2 * 20.0 + 4 * 10.0) / 3600.0)
    assert low["false_alarms_per_hour"] == pytest.approx(2 / ((2 * 20.0 + 4 * 10.0) / 3600.0))
    loss = low["losses"][0.1]
    assert loss["flights"] == 3 and loss["caught_and_isolated"] == pytest.approx(1 / 3)
    assert loss["delay_median_ms"] == pytest.approx(50.0)
    assert high["false_alarms"] == 0 and high["losses"][0.1]["caught_and_isolated"] == 1.0
    table = D.operating_table([low, high])
    assert "| 50 | 2 in 0.02 h (90.00/h) | 33.3% of 3, 50 ms |" in table


def iso_row(rotor, det=None, fault_time=4.0, diverged=False):
    """det: (first rotor, first time, last rotor, last time, last kind)."""
    first, t1, last, t2, kind = det or (0, math.nan, 0, math.nan, "")
    return {
        "events[0].rotors": f"[{rotor}]", "events[0].time": fault_time, "detections": 0 if det is None else 2,
        "first_detection_rotor": first, "first_detection_time": t1, "last_detection_rotor": last,
        "last_detection_time": t2, "last_detection_kind": kind, "diverged": diverged,
    }  # fmt: skip


def test_the_isolation_table_counts_first_and_last_verdicts_as_defined():
    rows = [
        iso_row(1, (2, 4.1, 1, 4.6, "stuck")),  # named opposite first, moved to the right rotor
        iso_row(2, (2, 4.1, 2, 4.5, "stuck")),  # right throughout
        iso_row(3, (1, 4.1, 1, 4.9, "stuck")),  # wrong throughout
        iso_row(4, (4, 3.5, 4, 3.5, "loss")),  # declared before its fault: a false alarm, not a verdict
        iso_row(4),  # missed
    ]
    s = D.isolation("stuck", rows)
    assert (s["flights"], s["before_the_fault"], s["missed"]) == (5, 1, 1)
    assert (s["first_right"], s["last_right"]) == (1, 2)
    assert s["last_kinds"] == {"stuck": 3} and s["last_median_s"] == pytest.approx(0.55)
    assert "| stuck | 5 | 1 (20.0%) | 2 (40.0%) | stuck 3 | 0.55 s | 1 | 1 |" in D.isolation_table([s])
