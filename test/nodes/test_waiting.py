"""Nodes started alone say what they wait for, and the plant refuses what it cannot do."""

import subprocess
import sys

import pytest

from quadftc_ros.nodes.graph import write_params_file

pytestmark = pytest.mark.ros


def run_node(node, *ros_args, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", f"quadftc_ros.nodes.{node}", "--ros-args", *ros_args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_the_plant_refuses_sim_time_it_is_the_clock():
    r = run_node("plant", "-p", "use_sim_time:=true")
    assert r.returncode == 2 and "the plant is the clock" in r.stderr and "Traceback" not in r.stderr


def test_a_plant_alone_says_what_it_waits_for_then_ends_with_an_error():
    r = run_node("plant", "-p", "start_timeout:=1.5")
    out = r.stdout + r.stderr
    assert r.returncode == 1, out
    assert "waiting for a controller on /quadftc/odom, the fault schedule on /quadftc/fault_schedule" in out
    assert "[ERROR]" in out and "start timeout: still waiting for" in out


def test_a_controller_alone_says_it_waits_for_the_state_on_diagnostics(tmp_path, launch_node, probe):
    from diagnostic_msgs.msg import DiagnosticArray

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.qos import RELIABLE

    said = []
    probe.node.create_subscription(
        DiagnosticArray, T.DIAGNOSTICS, lambda m: said.extend((s.name, s.message) for s in m.status), RELIABLE
    )
    launch_node("controller", write_params_file({"controller": {}}, tmp_path / "p.yaml"))
    want = ("quadftc: controller", "waiting for a state on /quadftc/odom (the plant)")
    assert probe.spin_until(lambda: said.count(want) >= 2, 30), said  # at 1 Hz, not once
    assert "waiting for a state on /quadftc/odom" in (tmp_path / "controller.log").read_text()
