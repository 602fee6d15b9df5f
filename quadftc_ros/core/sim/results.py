"""The trial JSON: metrics, counts and the settings a trial ran with; the same for every engine
(the recorder node builds it from the bag's trace, the offline engine from its own)."""

import math

from ..faults.state import FLOAT, HELD, STUCK
from .metrics import compute_metrics


def settings_of(scenario, engine):
    """The scenario's settings (as written; what changed while running is under ``ran``)."""
    g = scenario.gains
    gains = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(g).items()}
    geo = scenario.vehicle.geometry
    lo, hi = geo.thrust_limits()
    return {
        "engine": engine,
        "controller": scenario.controller_type,
        "gains": gains,
        "model": scenario.model,
        "uncertainty_reading": scenario.uncertainty_reading,
        "duration": scenario.duration,
        "control_rate": scenario.control_rate,
        "physics_substeps": scenario.physics_substeps,
        "geometry": geo.name,
        "rotors": geo.count,
        "thrust_limits": [[x if math.isfinite(x) else None for x in side] for side in (lo, hi)],
        "events": [e.to_dict() for e in scenario.schedule.events],
        "criterion": {
            "altitude": scenario.criterion_altitude,
            "angle_deg": scenario.criterion_angle_deg,
            "fraction": scenario.criterion_fraction,
        },
    }


def _modes_and_ramps(state):
    """A timeline entry's stuck/floating rotors and ramps, in words and units (only when there are any)."""
    out = {}
    if state.modes:
        names = {STUCK: "stuck", FLOAT: "float"}
        out["rotor_modes"] = {
            str(i + 1): (
                {"mode": "stuck", "thrust": "held" if p1 == HELD else p1}
                if mode == STUCK
                else {"mode": names[mode], "low": p1, "high": p2, "seed": int(p3)}
            )
            for i, (mode, p1, p2, p3) in enumerate(state.modes)
            if mode in names
        }
    if state.ramps:
        out["ramps"] = {
            str(i + 1): {"start": r[0] / 1e9, "end": r[1] / 1e9, "from": r[2], "to": state.rotor_effectiveness[i]}
            for i, r in enumerate(state.ramps)
            if r is not None
        }
    return out


def ran_of(trace, timeline, parameter_changes=(), partial=None, gaps=()):
    """What actually ran, beside the scenario's settings: the sim time and steps run (the steps the
    metrics are over: a recording with gaps has fewer), the fault timeline as applied (run-time
    commands included, at the step each took effect), parameter changes made while running, for a
    recording that missed the start or the end what it missed, and the gaps inside it (per
    per-step topic: the first step missing and how many)."""
    return {
        "duration": trace["t"][-1] if len(trace) else 0.0,
        "steps": max(0, len(trace) - 1),
        "fault_timeline": [
            {
                "t": t_ns / 1e9,
                "rotor_effectiveness": list(s.rotor_effectiveness),
                "channel_effectiveness": list(s.channel_effectiveness),
                "mass_scale": s.mass_scale,
                "inertia_scale": s.inertia_scale,
                "annunciated_effectiveness": list(s.known_effectiveness),
                **_modes_and_ramps(s),
            }
            for t_ns, s in timeline
        ],
        "parameter_changes": list(parameter_changes),
        "partial": partial,
        "gaps": list(gaps),
    }


def touchdown(trace):
    """The first landing after being airborne (z from above 0 to the floor at exactly 0): its
    time, the vertical (down) and horizontal speed one step before contact (m/s), and how far the
    vehicle slid on the floor from there to the end (m); None when it never touched down."""
    z = trace["z"]
    for i in range(1, len(trace)):
        if z[i] <= 0.0 < z[i - 1]:
            x, y = trace["x"], trace["y"]
            return {
                "t": trace["t"][i],
                "vertical_speed": -trace["vz"][i - 1],
                "horizontal_speed": math.hypot(trace["vx"][i - 1], trace["vy"][i - 1]),
                "slide_m": math.hypot(x[-1] - x[i], y[-1] - y[i]),
            }
    return None


def trial_result(
    scenario,
    trace,
    engine,
    divergence,
    wall_time,
    fault_ns=None,
    timeline=None,
    parameter_changes=(),
    partial=None,
    gaps=(),
):
    """The trial JSON. ``divergence``: a DivergenceError or None; ``fault_ns``: first fault actually
    applied (default: the scenario's); ``timeline``: the fault timeline as applied (default: the
    scenario's)."""
    fault = scenario.schedule.first_fault_ns if fault_ns is None else fault_ns
    m = compute_metrics(
        trace,
        criterion_altitude=scenario.criterion_altitude,
        criterion_angle_deg=scenario.criterion_angle_deg,
        fraction=scenario.criterion_fraction,
        fault_time=None if fault is None else fault * 1e-9,
        diverged=divergence is not None,
        divergence_reason=None if divergence is None else divergence.reason,
    )
    result = {"scenario": scenario.name}
    result.update(m)
    result["steps"] = max(0, len(trace) - 1)
    result["final_time"] = trace["t"][-1] if len(trace) else 0.0
    result["final_estimates"] = (
        None
        if scenario.controller_type != "adaptive" or not len(trace)
        else [trace[f"alpha{i}"][-1] for i in range(1, 5)]
    )
    result["touchdown"] = touchdown(trace) if scenario.ground and len(trace) else None
    result["wall_time"] = wall_time
    result["settings"] = settings_of(scenario, engine)
    result["ran"] = ran_of(
        trace, scenario.schedule.timeline if timeline is None else timeline, parameter_changes, partial, gaps
    )
    return result
