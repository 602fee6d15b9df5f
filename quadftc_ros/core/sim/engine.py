"""The offline engine: runs a scenario deterministically in one Python loop.

Per control step k (t_k = k * dt): measure, compute the reference, run the controller, allocate,
map to the actuators' input (PWM with a Qball-X4 powertrain), record, and advance the plant one
period (the fault state in force at t_k applies over the period). The ROS graph runs the same
objects in the same order, one node each: plant (actuate, measure), controller (control,
allocate), qball_mapper (the command map).

The core knows no powertrain: a scenario's optional section object (the Qball-X4's) hands it a
``powertrain()`` for the plant and a ``command_map()`` for the mapper step.
"""

import time

from ..control import build_controller
from ..control.failsafe import FailsafeStep
from ..control.position import PositionController
from ..control.recovery import RecoveryStep, engagements
from ..control.step import ControlStep, allocator_belief, control_finite, tracked
from ..errors import DivergenceError
from ..faults.detection import FaultDetector
from ..faults.sensors import Sensor
from ..vehicle.model import TrueState
from ..vehicle.state import VehicleState, measure_odometry
from ..vehicle.state import measure as measure_exact
from .plant import NON_FINITE_CONTROL, REASONS, Plant
from .results import trial_result
from .trace import Trace


def build_plant(scenario):
    s = TrueState.initial(
        scenario.initial_position,
        scenario.initial_velocity,
        scenario.initial_attitude,
        scenario.initial_rates,
        scenario.model,
    )
    return Plant(
        scenario.vehicle,
        scenario.model,
        scenario.physics_substeps,
        scenario.uncertainty_reading,
        state=s,
        ground=scenario.ground,
        ground_friction=scenario.ground_friction,
        powertrain=scenario.qball.powertrain() if scenario.qball is not None else None,
        dt_ns=scenario.dt_ns,
        timeline=scenario.schedule.timeline,
        setpoints=scenario.reference if scenario.reference_mode == "position" else None,
        disturbance=scenario.disturbance,
    )


def scenario_controller(scenario):
    law = build_controller(scenario.controller_type, scenario.vehicle, scenario.gains)
    if scenario.reference_mode == "position":
        return PositionController(scenario.vehicle, scenario.position_gains, law)
    return law


def detection_result(detector):
    """The detector's findings for the trial JSON."""
    return {
        "detections": [d.to_dict() for d in detector.detections],
        "final_estimate": list(detector.estimate),
    }


def run_offline(scenario, trace=None):
    """Run ``scenario``; return (result dict, Trace)."""
    t0 = time.perf_counter()
    geo = scenario.vehicle.geometry
    trace = trace if trace is not None else Trace(geo.count)
    plant = build_plant(scenario)
    step = ControlStep(scenario_controller(scenario), geo)
    if scenario.failsafe is not None and scenario.failsafe.enabled:
        step = FailsafeStep(step, scenario.failsafe)
    if scenario.recovery is not None and scenario.recovery.enabled:
        step = RecoveryStep(step, scenario.recovery, scenario.vehicle, scenario.dt_ns * 1e-9)
    reference = scenario.reference
    command_map = scenario.qball.command_map() if scenario.qball is not None else None
    measure = measure_odometry if scenario.settings.measurement == "odometry" else measure_exact
    rigid = scenario.model == "rigid_body"
    sensor = (
        Sensor(scenario.sensor, scenario.dt_ns * 1e-9, scenario.vehicle.gravity)
        if scenario.sensor is not None
        else None
    )
    detector = None
    if scenario.detector is not None:
        detector = FaultDetector(scenario.vehicle, scenario.detector)
    command = None
    n = scenario.steps
    divergence = None
    fault_source, wrench, append = scenario.fault_source, geo.wrench, trace.append
    for k in range(n + 1):
        t = plant.t_ns * 1e-9
        fault = plant.fault_now()
        truth = meas = VehicleState.of(t, measure(plant.vector, rigid))  # the trace keeps the true state
        if sensor is not None:  # what the controller sees: the sensor's Odometry numbers
            meas = VehicleState.from_odometry_values(t, *sensor.measure(k, plant.t_ns, plant.state, fault))
        ref = reference(t)
        if detector is not None:  # from what the controller has: the measurement and its last command
            detector.update(t, meas, command)
        out, alloc = step(t, meas, ref, allocator_belief(fault_source, fault, detector))
        command = alloc.thrust  # also at the last step, as the ROS controller
        row = (t, truth, tracked(out, ref), wrench(out.u), plant.last_thrust, fault.rotor_effectiveness, out.lyapunov)
        if command_map is None:
            append(*row, out.estimates, n_saturated=sum(alloc.saturated))
        else:
            command, extra = command_map(command, plant.powertrain.measured_voltage)
            append(*row, out.estimates, n_saturated=sum(alloc.saturated), **extra)
        divergence = plant.divergence()
        if divergence is None and not control_finite(out.u):
            divergence = DivergenceError(REASONS[NON_FINITE_CONTROL])
        if divergence:
            break
        if k < n:
            plant.advance(command, fault)
    result = trial_result(scenario, trace, "offline", divergence, time.perf_counter() - t0)
    result.update(engagements(step))
    if detector is not None:
        result["detection"] = detection_result(detector)
    return result, trace
