"""The offline engine: runs a scenario deterministically in one Python loop.

Per control step k (t_k = k * dt): measure, compute the reference, run the controller, allocate,
map to the actuators' input (PWM with a Qball-X4 powertrain), record, and advance the plant one
period (the fault state in force at t_k applies over the period). The ROS graph runs the same
objects in the same order, one node each: plant (actuate, measure), controller (control,
allocate), qball_mapper (the command map).

The core knows no powertrain: a scenario's optional section object (the Qball-X4's) hands it a
``powertrain()`` for the plant and a ``command_map()`` for the mapper step.
"""

import math
import time

from ..control import build_controller
from ..control.allocation import Allocator
from ..control.failsafe import FailsafeStep
from ..control.position import PositionController
from ..errors import DivergenceError
from ..faults.detection import FaultDetector
from ..faults.sensors import Sensor
from ..vehicle.model import PlantState
from ..vehicle.state import VehicleState
from .plant import POSITION_BOX, Plant, SteppedPlant
from .results import trial_result
from .trace import NAN, Trace


def build_plant(scenario):
    s = PlantState.initial(
        scenario.initial_position,
        scenario.initial_velocity,
        scenario.initial_attitude,
        scenario.initial_rates,
        scenario.model,
    )
    powertrain = scenario.qball.powertrain() if scenario.qball is not None else None
    plant = Plant(
        scenario.vehicle,
        scenario.model,
        scenario.physics_substeps,
        scenario.uncertainty_reading,
        state=s,
        ground=scenario.ground,
        powertrain=powertrain,
    )
    setpoints = scenario.reference if scenario.reference_mode == "position" else None
    return SteppedPlant(plant, scenario.dt_ns, scenario.schedule.timeline, setpoints, POSITION_BOX)


def scenario_controller(scenario):
    law = build_controller(scenario.controller_type, scenario.vehicle, scenario.gains)
    if scenario.reference_mode == "position":
        return PositionController(scenario.vehicle, scenario.position_gains, law)
    return law


class ControlStep:
    """control -> allocate, with the allocator's saturation fed back to the controller (the
    position loop's anti-windup) for the next step: the one composition the offline engine and
    the controller node both run."""

    def __init__(self, controller, geometry):
        self.controller = controller
        self.allocator = Allocator(geometry)
        self._known = None
        # the laws that take the allocator's saturation back (the position loop, the adaptive law)
        self._feedback = [law for law in (controller, getattr(controller, "inner", None)) if hasattr(law, "saturated")]

    def __call__(self, t, state, reference, known=None, controller=None):
        """``known``: the rotor effectiveness annunciated so far (None or all 1: healthy);
        ``controller``: another law to run this step (the failsafe's attitude law)."""
        if known is not None and known is not self._known and known != self.allocator.effectiveness:
            self.allocator.set_effectiveness(known)
        self._known = known
        out = (controller or self.controller).update(t, state, reference)
        alloc = self.allocator.allocate(out.u)
        if self._feedback:
            sat = alloc.any_saturated
            for law in self._feedback:
                law.saturated = sat
        return out, alloc


def allocator_belief(fault_source, fault, detector):
    """The rotor effectiveness the allocator is told of: the annunciated faults (of ``fault``, None
    before a schedule is known), the detector's beliefs, or nothing (None: healthy). The offline
    engine and the controller node both decide here."""
    if fault_source == "annunciated":
        return None if fault is None else fault.known_effectiveness
    if fault_source == "detector":
        return detector.believed_effectiveness()
    return None


def detection_result(detector):
    """The detector's findings for the trial JSON."""
    return {
        "detections": [d.to_dict() for d in detector.detections],
        "final_estimate": list(detector.estimate),
    }


def tracked(out, ref):
    """(x_ref, y_ref, z_ref, roll_ref, pitch_ref, yaw_ref) of a step, for the trace."""
    if out.reference is not None:
        return out.reference
    return (NAN, NAN, *ref.value)


def control_divergence(out):
    """A DivergenceError when the controller's output is not finite, else None."""
    return None if math.isfinite(sum(out.u)) else DivergenceError("non-finite control")


def run_offline(scenario, trace=None):
    """Run ``scenario``; return (result dict, Trace)."""
    t0 = time.perf_counter()
    geo = scenario.vehicle.geometry
    trace = trace if trace is not None else Trace(geo.count)
    sp = build_plant(scenario)
    plant = sp.plant
    step = ControlStep(scenario_controller(scenario), geo)
    if scenario.failsafe is not None and scenario.failsafe.enabled:
        step = FailsafeStep(step, scenario.failsafe)
    reference = scenario.reference
    command_map = scenario.qball.command_map() if scenario.qball is not None else None
    measure = VehicleState.measure_odometry if scenario.settings.measurement == "odometry" else VehicleState.measure
    sensor = Sensor(scenario.sensor, scenario.dt_ns * 1e-9) if scenario.sensor is not None else None
    detector = None
    if scenario.detector is not None:
        detector = FaultDetector(scenario.vehicle, scenario.detector)
    command = None
    n = scenario.steps
    divergence = None
    for k in range(n + 1):
        t = sp.t_ns * 1e-9
        fault = sp.fault_now()
        truth = meas = measure(t, plant.state)  # the trace keeps the true state
        if sensor is not None:  # what the controller sees: the sensor's Odometry numbers
            meas = VehicleState.from_odometry_values(t, *sensor.measure(k, sp.t_ns, plant.state, fault))
        ref = reference(t)
        if detector is not None:  # from what the controller has: the measurement and its last command
            detector.update(t, meas, command)
        out, alloc = step(t, meas, ref, allocator_belief(scenario.fault_source, fault, detector))
        command = alloc.thrust  # also at the last step, as the ROS controller
        extra = {}
        if command_map is not None:
            command, extra = command_map(command, plant.powertrain.measured_voltage)
        trace.append(
            t,
            truth,
            tracked(out, ref),
            geo.wrench(out.u),
            plant.last_thrust,
            fault.rotor_effectiveness,
            out.lyapunov,
            out.estimates,
            n_saturated=sum(alloc.saturated),
            **extra,
        )
        divergence = sp.divergence() or control_divergence(out)
        if divergence:
            break
        if k < n:
            sp.advance(command)
    result = trial_result(scenario, trace, "offline", divergence, time.perf_counter() - t0)
    if detector is not None:
        result["detection"] = detection_result(detector)
    return result, trace
