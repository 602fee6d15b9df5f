"""`quadftc fault`, the PyPI route's `ros2 topic pub` for fault commands: the command reaches a
running fault injector and its verdict comes back, accepted or refused; with no injector there
it says so."""

import json
import subprocess
import sys

import pytest

from quadftc_ros.nodes.graph import write_params_file

pytestmark = pytest.mark.ros


def cli(*args):
    return subprocess.run([sys.executable, "-m", "quadftc_ros.cli", *args], capture_output=True, text=True, timeout=180)


def test_quadftc_fault_returns_the_injectors_verdict(tmp_path, launch_node):
    params = write_params_file({"fault_injector": {"scenario": "ch4_fault_free"}}, tmp_path / "p.yaml")
    launch_node("fault_injector", params, namespace="/uav7")
    ok = cli("fault", "{type: rotor_loss, rotors: [2], effectiveness: 0.5}", "--namespace", "/uav7", "--json",
             "--timeout", "60")  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    answer = json.loads(ok.stdout)
    assert answer["accepted"] is True
    assert answer["command"]["rotors"] == [2] and answer["command"]["effectiveness"] == 0.5
    bad = cli("fault", "{type: rotor_loss, rotors: [9], effectiveness: 0.5}", "--namespace", "/uav7", "--timeout", "60")
    assert bad.returncode == 2 and "quadftc fault: refused:" in bad.stderr and "Traceback" not in bad.stderr
    none = cli("fault", "{type: clear}", "--namespace", "/nobody", "--timeout", "1")
    assert none.returncode == 1 and "no fault injector on /nobody/quadftc/fault_command" in none.stderr
