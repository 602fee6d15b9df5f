"""The README's ROS recipes with the real `ros2` and `ros2 launch` (jazzy ros2cli, launch,
launch_ros built from their sources beside this repository, ../shared/ros2-tools), the package
built into a colcon workspace as a ROS user would. Skipped, with the reason, where those sources
are not there (a user's clone has no ../shared)."""

import hashlib
import json
import os
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
TOOLS = Path(os.environ.get("ROS2_TOOLS_SRC", ROOT.parent / "shared" / "ros2-tools"))
EXTRA = ["colcon-core", "colcon-ros", "colcon-python-setup-py", "colcon-package-information", "colcon-library-path",
         "colcon-bash", "numpy", "matplotlib", "rosbags", "mcap", "PyYAML"]  # fmt: skip

pytestmark = [
    pytest.mark.ros,
    pytest.mark.slow,
    pytest.mark.skipif(
        not (TOOLS / "build.sh").is_file(), reason=f"{TOOLS} not here: the real ros2 CLI cannot be built"
    ),
]


@pytest.fixture(scope="module")
def ros2(tmp_path_factory):
    """run(command, cwd) in a bash with the real ros2 tools and the colcon-built package sourced.
    The tools are built once into a cache keyed by their source commits (about 90 s)."""
    key = hashlib.sha1((TOOLS / "src" / "COMMITS").read_bytes() + " ".join(EXTRA).encode()).hexdigest()[:12]
    venv = Path.home() / ".cache" / "quadftc_ros" / f"ros2-tools-{key}"
    if not (venv / "ros2_tools_setup.bash").is_file():
        r = subprocess.run(["bash", str(TOOLS / "build.sh"), str(venv)], capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        r = subprocess.run([str(venv / "bin" / "pip"), "install", "-q", *EXTRA], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-3000:]
    ws = tmp_path_factory.mktemp("ws")
    (ws / "src").mkdir()
    os.symlink(ROOT, ws / "src" / "quadftc_ros")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHON"))}
    env["COLCON_HOME"] = str(ws / "colcon_home")
    setup = f"source {venv}/ros2_tools_setup.bash"

    def run(command, cwd, timeout=300):
        script = f"set -e; {setup}; source {ws}/install/setup.bash; {command}"
        return subprocess.run(["bash", "-c", script], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)

    r = subprocess.run(
        ["bash", "-c", f"set -e; {setup}; colcon build --base-paths src"],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return run


def test_ros2_launch_runs_a_trial_into_a_run_folder_and_ends_by_itself(ros2, tmp_path):
    from quadftc_ros.core.scenario import find_scenario

    data = yaml.safe_load(find_scenario("ch4_rotor_3_loss50").read_text())
    data.update({"name": "short_loss", "duration": 4.0})
    data["events"][0]["time"] = 2.0
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(data))
    r = ros2(f"ros2 launch quadftc_ros trial.launch.py scenario:={tmp_path / 'short.yaml'} views:=true", tmp_path)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "trial ended; run folder" in r.stdout + r.stderr
    # the views node ran beside it (and, on the PyPI wheels, said why there is no live /tf)
    from quadftc_ros.nodes.views import NO_TF, TFMessage

    assert "[views-" in r.stdout + r.stderr and ((NO_TF in r.stdout + r.stderr) == (TFMessage is None))
    (run,) = (tmp_path / "runs").iterdir()
    for f in ("bag", "metrics.json", "scenario.yaml", "params.yaml", "altitude.png", "attitude_errors.png"):
        assert (run / f).exists(), f
    m = json.loads((run / "metrics.json").read_text())
    assert m["steps"] == 4000 and m["ran"]["partial"] is None and not m["diverged"]
    assert [e["t"] for e in m["ran"]["fault_timeline"]] == [0.0, 2.0]


def test_ctrl_c_during_ros2_launch_leaves_metrics_that_say_the_trial_was_interrupted(ros2, tmp_path):
    """SIGINT to `ros2 launch` mid-trial (a 60 s trial; the signal once its bag is being written):
    the recorder closes the bag, writes metrics.json saying interrupted with the last step the bag
    holds, exits 130, and the launch says so instead of "trial ended" and exits 1."""
    from quadftc_ros.core.scenario import find_scenario

    data = yaml.safe_load(find_scenario("ch4_fault_free").read_text())
    data.update({"name": "long_one", "duration": 60.0})
    (tmp_path / "long.yaml").write_text(yaml.safe_dump(data))
    script = (
        "set -m; "  # job control: the background launch keeps SIGINT (a non-interactive shell would ignore it)
        f"ros2 launch quadftc_ros trial.launch.py scenario:={tmp_path / 'long.yaml'} > launch.log 2>&1 & pid=$!; "
        "for i in $(seq 1 1200); do ls runs/*/bag/*.mcap >/dev/null 2>&1 && break; sleep 0.1; done; sleep 2; "
        "kill -INT $pid; wait $pid && echo EXIT=0 || echo EXIT=$?"  # (the runner has set -e)
    )
    r = ros2(script, tmp_path, 180)
    log = (tmp_path / "launch.log").read_text()
    assert "EXIT=" in r.stdout, r.stdout + r.stderr + log[-3000:]
    assert "EXIT=1" in r.stdout, r.stdout  # not 0: the trial did not end
    (run,) = (tmp_path / "runs").iterdir()
    m = json.loads((run / "metrics.json").read_text())
    assert m["interrupted"] is True and "final_error" not in m, m
    assert m["last_step"] is None or 0 <= m["last_step"] < 60000
    assert "trial interrupted before it ended" in log and "trial ended;" not in log, log[-3000:]


def test_ros2_run_refuses_a_bad_gain_with_its_reason(ros2, tmp_path):
    r = ros2("ros2 run quadftc_ros controller --ros-args -p lyapunov.ka_z:=-1.0 || echo EXIT=$?", tmp_path, 60)
    assert "EXIT=2" in r.stdout and "lyapunov.ka_z" in r.stderr and "Traceback" not in r.stderr


def _readme_lines(first):
    """The logical lines (continuations joined, trailing comments cut) of the README's bash block
    that starts with ``first``."""
    import re

    blocks = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    (block,) = [b for b in blocks if b.startswith(first)]
    return [re.sub(r"\s+#.*$", "", ln).strip() for ln in block.replace("\\\n", " ").splitlines() if ln.strip()]


def test_the_readme_by_hand_recipe_runs_verbatim_and_exits_by_itself(ros2, tmp_path):
    """The four node lines of 'Running nodes', as written, recorder first: every node exits 0 by
    itself after the trial, and run/ holds the whole bag, the metrics and the figures."""
    lines = _readme_lines("CFG=")
    nodes = [ln for ln in lines if ln.startswith("ros2 run quadftc_ros ")][:4]
    names = [ln.split()[3] for ln in nodes]
    assert names == ["recorder", "fault_injector", "controller", "plant"]
    script = [lines[0]]
    for ln, name in zip(nodes, names):
        script += [f"{ln} > {name}.log 2>&1 &", f"pid_{name}=$!"]
    script += [f"wait $pid_{n}; echo {n}=$?" for n in names]
    r = ros2("\n".join(script), tmp_path, timeout=240)
    logs = {n: (tmp_path / f"{n}.log").read_text() for n in names}
    assert r.returncode == 0, r.stderr[-2000:] + str(logs)
    for n in names:
        assert f"{n}=0" in r.stdout, (n, r.stdout, logs[n][-2000:])
    assert "state stale" not in logs["controller"]  # the trial's end is not a dead plant
    run = tmp_path / "run"
    for f in ("bag", "metrics.json", "altitude.png", "attitude_errors.png"):
        assert (run / f).exists(), f
    m = json.loads((run / "metrics.json").read_text())
    assert m["ran"]["partial"] is None and m["steps"] == 30000 and not m["diverged"]


def test_the_readme_rotor_health_line_runs_verbatim_and_reaches_the_controller(ros2, tmp_path):
    """The `ros2 topic pub` line of /quadftc/rotor_health, as written, to a controller started with
    `ros2 run`: the controller takes the report (for its next step)."""
    (line,) = _readme_lines("ros2 topic pub --once --keep-alive 1 /quadftc/rotor_health")
    script = [
        "set -m",
        "ros2 run quadftc_ros controller > controller.log 2>&1 &",
        "ctl=$!",
        "sleep 2",
        line,
        "sleep 1; kill -INT -- -$ctl; wait || true",
    ]
    r = ros2("\n".join(script), tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    log = (tmp_path / "controller.log").read_text()
    assert "rotor health received: rotor_1 = 0, in force from the next step" in log, log[-2000:]


def test_the_readme_fault_lines_run_verbatim_and_are_all_accepted(ros2, tmp_path):
    """The seven `ros2 topic pub` lines of 'Fault commands', as written, to a fault injector started
    with `ros2 run`: each is answered on /quadftc/fault_command_result, accepted."""
    faults = _readme_lines("ros2 topic pub --once --keep-alive 1 /quadftc/fault_command")
    assert len(faults) == 7
    script = [
        "set -m",  # job control: background jobs get their own process group and take SIGINT
        "ros2 run quadftc_ros fault_injector > injector.log 2>&1 &",
        "inj=$!",
        "ros2 topic echo --full-length /quadftc/fault_command_result std_msgs/msg/String > answers.txt &",
        "echo_pid=$!",
        "sleep 2",
        *faults,
        "sleep 2; kill -INT -- -$echo_pid -$inj; wait || true",
    ]
    r = ros2("\n".join(script), tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    answers = [json.loads(d["data"]) for d in yaml.safe_load_all((tmp_path / "answers.txt").read_text()) if d]
    kinds = ["rotor_loss", "rotor_loss", "channel_loss", "uncertainty", "rotor_stuck", "intermittent", "clear"]
    assert [a["command"]["type"] for a in answers] == kinds, answers
    assert all(a["accepted"] for a in answers), answers
    assert answers[1]["command"]["time"] == 12.0
