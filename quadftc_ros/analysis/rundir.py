"""Run folders: one per trial, holding the bag, metrics.json, the exact scenario and parameters,
provenance (package version, source revision) and the figures."""

import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import yaml

from .. import __version__
from ..core.jsonutil import dumps


class NoAliasDumper(yaml.SafeDumper):
    """rcl's params-file parser refuses YAML aliases; write every value out in full."""

    def ignore_aliases(self, data):
        return True


def new_run_dir(out, scenario_name):
    from ..core.textio import name_problem

    bad = name_problem(scenario_name)  # (parse_scenario refuses such names; nothing else may pass one)
    if bad:
        raise ValueError(f"run folder name: {bad}")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = Path(out) / f"{scenario_name}-{stamp}"
    path, i = base, 1
    while path.exists():
        i += 1
        path = Path(f"{base}-{i}")
    path.mkdir(parents=True)
    return path


def load_run_scenario(path):
    """The scenario a run folder's scenario.yaml holds, as it ran. Loaded with its own duration as
    the override, so that a folder a cut-short run wrote before events past the end were dropped
    (such a file kept them) still loads."""
    from ..core.scenario import load_scenario

    duration = (yaml.safe_load(Path(path).read_text()) or {}).get("duration")
    return load_scenario(str(path), {"duration": duration})


def write_resolved_scenario(scenario, path):
    """The scenario exactly as run (defaults and command-line overrides filled in)."""
    Path(path).write_text(yaml.dump(scenario.to_dict(), Dumper=NoAliasDumper, sort_keys=False))
    return path


def source_revision():
    here = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return rev.stdout.strip() + ("+modified" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance():
    info = {
        "package": "quadftc_ros",
        "version": __version__,
        "source_revision": source_revision(),
        "python": platform.python_version(),
        "command": sys.argv,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    try:
        from importlib.metadata import version

        info["rclpy"] = version("ros-jazzy-rclpy")
    except Exception:  # noqa: BLE001 - a colcon/apt install has no wheel metadata
        pass
    return info


def _fault_times(scenario):
    return sorted({e.time for e in scenario.schedule.events})


def _limits(scenario):
    lo, hi = scenario.vehicle.geometry.thrust_limits()
    return sorted({x for x in (*lo, *hi) if math.isfinite(x)})


def write_common(run_dir, scenario, result, trace, workers=1):
    """provenance.json, the figures (when there is a trace to draw; ``workers``: trial_figures')
    and metrics.json."""
    run_dir = Path(run_dir)
    (run_dir / "provenance.json").write_text(json.dumps(provenance(), indent=2))
    if trace is not None:
        from .figures import trial_figures

        figs = trial_figures(
            trace,
            run_dir,
            _fault_times(scenario),
            label=scenario.name,
            adaptive=scenario.controller_type == "adaptive",
            qball=scenario.qball is not None,
            flight=_limits(scenario) if scenario.reference_mode == "position" else None,
            workers=workers,
        )
        result["figures"] = {k: str(Path(v).name) for k, v in figs.items()}
    (run_dir / "metrics.json").write_text(dumps(result, indent=2))


def write_offline_run(scenario, result, trace, out):
    run_dir = new_run_dir(out, scenario.name)
    write_resolved_scenario(scenario, run_dir / "scenario.yaml")
    write_common(run_dir, scenario, result, trace)
    return run_dir


def finish_run_dir(run_dir, scenario, result, workers=1, trace=None):
    """After a ROS trial: figures from the bag (what was recorded is what is shown); with
    --no-bag there is nothing recorded to draw from. ``trace``: the bag's trace as its recorder
    assembled it from the bytes it wrote (the recorder's keep_trace), in place of reading the bag
    back. Returns the bag's trace, or None."""
    from .bagio import read_trace

    bag = Path(run_dir) / "bag"
    if trace is None and bag.exists():
        trace = read_trace(bag)[0]
    write_common(run_dir, scenario, result, trace, workers)
    return trace


def record_interruption(metrics_path, bag_path, scenario, reason):
    """metrics.json for a trial that did not end: interrupted, the last step the bag holds, why.
    No metrics are computed from a partial trace (they would read as the trial's)."""
    from .bagio import BagError, read_trace

    info = {"scenario": scenario.name, "interrupted": True, "reason": reason, "last_step": None, "last_time": None}
    try:
        trace, _ = read_trace(Path(bag_path))
        info["last_step"], info["last_time"] = len(trace) - 1, trace["t"][-1]
    except (BagError, OSError) as exc:
        info["bag"] = str(exc)
    Path(metrics_path).write_text(dumps(info, indent=2))
    return info
