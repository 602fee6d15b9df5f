"""The offline engine: runs a scenario deterministically in one Python loop.

Per control step k (t_k = k * dt): measure, compute the reference, record, run the controller,
mix, and advance the plant one period (the fault state in force at t_k applies over the
period). The ROS graph runs the same objects in the same order, one node each.
"""

import math
import time

from .controllers import make_controller
from .metrics import compute_metrics
from .mixing import mix
from .model import initial_state
from .plant import Plant, SteppedPlant
from .state import VehicleState
from .trace import Trace
from ..qball.motor import equivalent_effectiveness, thrust_to_pwm


def build_plant(scenario):
    s = initial_state(scenario.initial_position, scenario.initial_velocity,
                      scenario.initial_attitude, scenario.initial_rates, scenario.model)
    powertrain = None
    if scenario.qball is not None:
        from ..qball.powertrain import Powertrain
        powertrain = Powertrain(scenario.qball.battery, scenario.qball.motor)
    plant = Plant(scenario.vehicle, scenario.model, scenario.physics_substeps,
                  scenario.uncertainty_reading, scenario.thrust_min, scenario.thrust_max, state=s,
                  ground=scenario.ground, powertrain=powertrain)
    return SteppedPlant(plant, scenario.dt_ns, scenario.schedule.timeline)


def build_controller(scenario):
    return make_controller(scenario.controller_type, scenario.vehicle, scenario.gains)


def settings_of(scenario, engine):
    """The settings a trial ran with, for its JSON."""
    g = scenario.gains
    gains = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(g).items()}
    return {
        "engine": engine,
        "controller": scenario.controller_type,
        "gains": gains,
        "model": scenario.model,
        "uncertainty_reading": scenario.uncertainty_reading,
        "duration": scenario.duration,
        "control_rate": scenario.control_rate,
        "physics_substeps": scenario.physics_substeps,
        "thrust_limits": [scenario.thrust_min, scenario.thrust_max],
        "events": [e.to_dict() for e in scenario.schedule.events],
        "criterion": {"altitude": scenario.criterion_altitude,
                      "angle_deg": scenario.criterion_angle_deg,
                      "fraction": scenario.criterion_fraction},
    }


def trial_result(scenario, trace, engine, diverged, reason, wall_time, fault_ns=None):
    """The trial JSON. ``fault_ns``: first fault actually applied (default: the scenario's)."""
    fault = scenario.schedule.first_fault_ns if fault_ns is None else fault_ns
    m = compute_metrics(trace, criterion_altitude=scenario.criterion_altitude,
                        criterion_angle_deg=scenario.criterion_angle_deg,
                        fraction=scenario.criterion_fraction,
                        fault_time=None if fault is None else fault * 1e-9,
                        diverged=diverged, divergence_reason=reason)
    result = {"scenario": scenario.name}
    result.update(m)
    result["steps"] = max(0, len(trace) - 1)
    result["final_time"] = trace["t"][-1] if len(trace) else 0.0
    result["final_estimates"] = (None if scenario.controller_type != "adaptive" or not len(trace)
                                 else [trace[f"alpha{i}"][-1] for i in range(1, 5)])
    result["wall_time"] = wall_time
    result["settings"] = settings_of(scenario, engine)
    return result


def run_offline(scenario, trace=None):
    """Run ``scenario``; return (result dict, Trace)."""
    t0 = time.perf_counter()
    trace = trace if trace is not None else Trace()
    sp = build_plant(scenario)
    plant = sp.plant
    controller = build_controller(scenario)
    reference = scenario.reference
    model = scenario.model
    n = scenario.steps
    diverged, reason = False, None
    out = None
    qb = scenario.qball
    for k in range(n + 1):
        t = sp.t_ns * 1e-9
        s = plant.state
        meas = VehicleState.from_vector(t, s, model)
        ref = reference(t)
        out = controller.update(t, meas, ref)  # also at the last step, as the ROS controller does
        command = mix(out.u)
        extra = {}
        if qb is not None:  # the qball_mapper's job: thrust -> PWM with the measured voltage
            v_meas = plant.powertrain.measured_voltage
            command, _ = thrust_to_pwm(qb.motor, command, v_meas if qb.compensation else None)
            extra = {"voltage": v_meas, "pwm": command,
                     "beq": equivalent_effectiveness(qb.motor, mix(out.u), command, v_meas)}
        sp.cursor.advance(sp.t_ns)
        trace.append(t, (*s[:6], *meas.euler), meas.euler_rates, ref.value, out.u, plant.last_thrust,
                     sp.cursor.state.rotor_effectiveness, out.lyapunov, out.estimates, **extra)
        reason = plant.divergence() or (None if all(math.isfinite(x) for x in out.u) else "non-finite control")
        if reason:
            diverged = True
            break
        if k < n:
            sp.advance(command)
    return trial_result(scenario, trace, "offline", diverged, reason, time.perf_counter() - t0), trace
