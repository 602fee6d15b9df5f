"""Vehicle parameters with units, and their validation.

Defaults are Table 3-1 of the thesis (m, l, Jx, Jy, Jz, g). Frames follow the thesis and
REP-103: world x forward (east), y left (north), z up; body x forward, y left, z up.
Rotor positions and spin directions are in the geometry (core/vehicle/geometry.py).
"""

from dataclasses import dataclass

from ..errors import ParameterError
from ..paramspec import check, spec
from .geometry import THESIS_GEOMETRY, Geometry


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body parameters of the multirotor and its rotor geometry (core/vehicle/geometry.py; default:
    the thesis' '+' frame with l = 0.305 m and yaw moment arm l)."""

    mass: float = spec(0.612, "vehicle mass (Table 3-1: 0.612)", "kg", 1e-6, 1e4)
    inertia: tuple = spec(
        (0.0154, 0.0154, 0.0309), "inertias Jx, Jy, Jz about the body axes", "kg m^2", 1e-9, 1e4, length=3
    )
    gravity: float = spec(9.81, "gravitational acceleration g", "m/s^2", 0.0, 100.0)
    drag: tuple = spec(
        (0.0,) * 6,
        "drag kd1..kd3 (N s/m) and kd4..kd6 (N m s/rad), Eq. 2-7/2-15; 'full' and 'rigid_body' models only",
        "",
        0.0,
        1e4,
        length=6,
    )
    geometry: Geometry = THESIS_GEOMETRY

    def __post_init__(self):
        check(VehicleParams, vars(self))
        for name in ("inertia", "drag"):
            object.__setattr__(self, name, tuple(float(x) for x in getattr(self, name)))
        for name in ("mass", "gravity"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not isinstance(self.geometry, Geometry):
            raise ParameterError(f"geometry: expected a Geometry, got {type(self.geometry).__name__}")

    @property
    def control_constants(self):
        """(mass, g, Jx, Jy, Jz, s_x, s_y, s_z): what the control laws take of the (nominal) vehicle,
        s the moment scales of the geometry's virtual control."""
        return (self.mass, self.gravity, *self.inertia, *self.geometry.scales)

    @property
    def hover_thrust(self):
        """Total thrust that balances gravity, N."""
        return self.mass * self.gravity


THESIS_VEHICLE = VehicleParams()
