"""The controller contract over every controller and every geometry preset: update(t, state,
reference) -> ControlOutput, and the allocation of its output on that geometry."""

import math

import pytest

from quadftc_ros.core.control import CONTROLLERS, build_controller
from quadftc_ros.core.control.references import Reference
from quadftc_ros.core.control.step import ControlStep
from quadftc_ros.core.vehicle.geometry import PRESETS, preset
from quadftc_ros.core.vehicle.params import VehicleParams
from quadftc_ros.core.vehicle.state import VehicleState

LEVEL = VehicleState(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


@pytest.mark.parametrize("geometry", sorted(PRESETS))
@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_at_the_reference_every_controller_asks_for_hover_on_every_geometry(kind, geometry):
    v = VehicleParams(geometry=preset(geometry))
    step = ControlStep(build_controller(kind, v, CONTROLLERS[kind][1]()), v.geometry)
    out, alloc = step(0.0, LEVEL, Reference((1.0, 0.0, 0.0, 0.0)))
    assert out.u == pytest.approx((v.hover_thrust, 0.0, 0.0, 0.0), abs=1e-12)
    assert out.lyapunov == 0.0
    assert (out.estimates is None) == (kind == "lyapunov")
    assert alloc.thrust == pytest.approx((v.hover_thrust / v.geometry.count,) * v.geometry.count, abs=1e-12)


@pytest.mark.parametrize("geometry", sorted(PRESETS))
@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_a_roll_error_gives_a_restoring_roll_moment_and_nothing_else(kind, geometry):
    # Rolled right (positive roll) with the reference level: the moment asked for is negative
    # about x, whatever the frame; the allocation realises exactly that wrench.
    v = VehicleParams(geometry=preset(geometry))
    step = ControlStep(build_controller(kind, v, CONTROLLERS[kind][1]()), v.geometry)
    tilted = VehicleState(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (math.radians(5.0), 0.0, 0.0), (0.0, 0.0, 0.0))
    out, alloc = step(0.0, tilted, Reference((1.0, 0.0, 0.0, 0.0)))
    wrench = v.geometry.wrench(out.u)
    assert wrench[1] < 0.0 and wrench[2] == 0.0 and wrench[3] == 0.0
    assert v.geometry.virtual(alloc.thrust) == pytest.approx(out.u, abs=1e-9)
