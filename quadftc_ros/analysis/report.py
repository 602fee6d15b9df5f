"""quadftc report: metrics and overlay figures from bags or run folders, without re-running.

A run folder's scenario.yaml supplies the criterion and labels; a bare bag (e.g. from
`ros2 bag record`) is judged against its own final reference. An offline run folder keeps no
trace (no bag): its scenario.yaml is run again on the offline engine, which is deterministic, so
the trace is the one that made the folder.
"""

import json
import math
from pathlib import Path

from ..core.scenario import load_scenario
from ..core.sim.metrics import compute_metrics
from .bagio import find_bag, read_trace
from .figures import altitude_figure, attitude_figure, series


def analyse(path):
    """(label, metrics dict, series) for one bag or run folder."""
    p = Path(path)
    if p.is_dir() and not (p / "bag").exists() and (p / "scenario.yaml").is_file() and not list(p.glob("*.mcap")):
        return _offline_run(p)
    bag = find_bag(p)
    scenario_file = bag.parent / "scenario.yaml"
    scenario = load_scenario(str(scenario_file)) if scenario_file.is_file() else None
    trace, asm = read_trace(bag)
    if scenario:
        crit_alt, crit_ang, frac = (
            scenario.criterion_altitude,
            scenario.criterion_angle_deg,
            scenario.criterion_fraction,
        )
        label = scenario.name
    else:
        crit_alt = abs(trace["z_ref"][-1]) or 1.0
        crit_ang = max(abs(math.degrees(trace[c][-1])) for c in ("roll_ref", "pitch_ref", "yaw_ref")) or 1.0
        frac = 0.05
        label = bag.name if bag.name != "bag" else bag.parent.name
    status = asm.status or {}
    fault = asm.first_fault_ns
    info = {
        "source": str(p),
        "label": label,
        "steps": max(0, len(trace) - 1),
        "final_time": trace["t"][-1],
        "topics": dict(sorted(asm.counts.items())),
        "fault_time": None if fault is None else fault * 1e-9,
    }
    reason = _interruption(bag, status)
    if reason:  # a partial trace is not reported as if it were the trial
        return label, {"interrupted": True, "reason": reason, **info}, series(trace)
    m = compute_metrics(
        trace,
        criterion_altitude=crit_alt,
        criterion_angle_deg=crit_ang,
        fraction=frac,
        fault_time=None if fault is None else fault * 1e-9,
        diverged=status.get("state") == "diverged",
        divergence_reason=status.get("reason"),
    )
    m.update(info)
    return label, m, series(trace)


def _offline_run(folder):
    from ..core.sim.engine import run_offline
    from .rundir import load_run_scenario

    scenario = load_run_scenario(folder / "scenario.yaml")
    result, trace = run_offline(scenario)
    m = dict(result)
    events = scenario.schedule.events
    m.update(source=str(folder), label=scenario.name, topics={}, engine="offline (run again from scenario.yaml)")
    m["fault_time"] = min(e.time for e in events) if events else None
    return scenario.name, m, series(trace)


def _interruption(bag, status):
    """Why the trial in the bag did not end, or None: the run folder's metrics.json says so
    (interrupted: true), or the plant's last status is not a final one. A bag with no status at
    all (a plain `ros2 bag record` of some other source) is judged as it is."""
    try:
        m = json.loads((bag.parent / "metrics.json").read_text())
        if m.get("interrupted"):
            return m.get("reason", "interrupted")
    except (OSError, ValueError, AttributeError):
        pass
    if status and status.get("state") == "failed":
        return f"the trial failed: {status.get('reason', 'no reason given')}"
    if status and status.get("state") not in ("finished", "diverged"):
        return f"the bag ends with the trial {status.get('state')!r} (no final status)"
    return None


def report(paths, out="report"):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs, metrics, faults = [], [], set()
    for p in paths:
        label, m, s = analyse(p)
        runs.append((label, s))
        metrics.append(m)
        if m["fault_time"] is not None:
            faults.add(m["fault_time"])
    title = " vs ".join(label for label, _ in runs)
    figs = {
        "altitude": altitude_figure(runs, out / "altitude.png", sorted(faults), title),
        "attitude_errors": attitude_figure(runs, out / "attitude_errors.png", sorted(faults), title),
    }
    return metrics, figs
