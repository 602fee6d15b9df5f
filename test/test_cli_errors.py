"""The quadftc command answers careless input with a message and an exit code, not a traceback."""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow


def cli(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "quadftc_ros.cli", *args], capture_output=True, text=True, timeout=120, **kw
    )


@pytest.mark.parametrize(
    "text, says",
    [
        ("- a\n- b\n", "must be a mapping of scenario keys, got a list"),
        ("", "file: is empty"),
        ("duration: 3\n", "controller: is required"),
        ("controller: {type: lyapunov}\nduration: 0\n", "duration: must be >= 0.001 s"),
    ],
)
def test_bad_scenario_files_are_refused_with_a_message(tmp_path, text, says):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    r = cli("trial", str(f))
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_out_on_a_file_or_an_unwritable_folder_is_refused_before_the_trial(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    r = cli("trial", "ch4_fault_free", "--duration", "0.01", "--out", str(f))
    assert r.returncode == 2 and f"--out {f}: cannot write there" in r.stderr and "Traceback" not in r.stderr
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        r = cli("trial", "ch4_fault_free", "--duration", "0.01", "--out", str(ro / "runs"))
        assert r.returncode == 2 and "cannot write there" in r.stderr


@pytest.mark.parametrize("args", [["--timeout", "0"], ["--timeout", "nan"], ["--domain-id", "300"]])
def test_bad_option_values_are_refused_by_the_parser(args):
    r = cli("trial", "ch4_fault_free", "--engine", "ros", *args)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "error: argument" in r.stderr


def test_params_files_carry_a_fault_detector_that_models_the_scenarios_vehicle():
    """`quadftc params` for a scenario without a detector still gives the fault_detector node
    the scenario's vehicle (a detector started by hand on the thesis defaults would model the
    wrong frame); the detect command refuses a bad run count."""
    import yaml

    r = cli("params", "flight_quad_x_rotor1_loss50")
    assert r.returncode == 0, r.stderr
    doc = yaml.safe_load(r.stdout)
    det = doc["/fault_detector"]["ros__parameters"]
    assert det["vehicle"]["geometry"] == "quad_x" and det["detector"]["threshold"] == 0.8
    r = cli("detect", "--runs", "0")
    assert r.returncode == 2 and "runs must be in 1..100000" in r.stderr


def test_detect_roc_on_a_folder_that_is_no_threshold_study_exits_2(tmp_path):
    r = cli("detect", "--roc", str(tmp_path / "missing"))
    assert r.returncode == 2 and "not a finished study of the quad_x_detector_roc kind" in r.stderr
    assert "Traceback" not in r.stderr
