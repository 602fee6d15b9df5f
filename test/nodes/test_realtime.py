"""Realtime mode as a user runs it: three processes, the loop's timing on /diagnostics, and Ctrl-C
ending every node cleanly."""

import signal

import pytest

from quadftc_ros.nodes.graph import write_params_file

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_a_realtime_trial_reports_its_loop_timing_and_stops_cleanly_on_ctrl_c(tmp_path, launch_node, probe):
    from diagnostic_msgs.msg import DiagnosticArray

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.qos import RELIABLE

    windows, messages = [], []

    def on_diag(m):
        for s in m.status:
            values = {kv.key: kv.value for kv in s.values}
            if s.name == "quadftc: plant" and "ticks" in values:
                windows.append(values)
                messages.append(s.message)

    probe.node.create_subscription(DiagnosticArray, T.DIAGNOSTICS, on_diag, RELIABLE)
    params = write_params_file(
        {"plant": {"mode": "realtime", "duration": 0.0}, "fault_injector": {"scenario": "ch4_rotor_1_loss50"}},
        tmp_path / "p.yaml",
    )
    procs = {n: launch_node(n, params) for n in ("fault_injector", "controller", "plant")}
    assert probe.spin_until(lambda: len(windows) >= 4, 40), (tmp_path / "plant.log").read_text()
    for w in windows[1:]:  # whole windows: every period of the window is a tick or a missed deadline
        # (the window is the wall time between two 1 Hz status ticks, which a loaded machine stretches:
        # its length is ticks x period / real-time factor; late ticks' rounding makes it 5%)
        periods = int(w["ticks"]) / float(w["real_time_factor"])
        assert int(w["ticks"]) + int(w["missed_deadlines"]) == pytest.approx(periods, rel=0.05, abs=3), w
        assert float(w["jitter_max_ms"]) >= float(w["jitter_p99_ms"]) >= 0.0
    # what the status says of the failsafe and the commands' age agrees with itself (whether a
    # controller keeps up with 1 kHz of wall time is the machine's load: the benchmark's business)
    engaged = int(windows[-1]["failsafe_engagements"])
    assert (engaged > 0) == any("ESC failsafe" in m for m in messages), messages
    assert 0.0 <= float(windows[-1]["command_age_max_ms"]) < 1e6
    for p in procs.values():
        p.send_signal(signal.SIGINT)
    for name, p in procs.items():
        assert p.wait(20) == 0, name
        log = (tmp_path / f"{name}.log").read_text()
        for bad in ("Traceback", "FATAL", "Exception"):
            assert bad not in log, f"{name}: {log}"
