"""Vehicle parameters with units, and their validation.

Defaults are Table 3-1 of the thesis (m, l, Jx, Jy, Jz, g). Frames follow the thesis and
REP-103: world x forward (east), y left (north), z up; body x forward, y left, z up.
Rotor positions and spin directions are in the geometry (core/geometry.py).
"""

import math
from dataclasses import dataclass

from .errors import ParameterError
from .geometry import THESIS_GEOMETRY, Geometry


def check_finite(name, value, low=None, high=None, low_open=False):
    """Return ``float(value)`` or raise ParameterError naming ``name`` and the rule broken."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name}: must be finite, got {v}")
    if low is not None and (v <= low if low_open else v < low):
        op = ">" if low_open else ">="
        raise ParameterError(f"{name}: must be {op} {low}, got {v}")
    if high is not None and v > high:
        raise ParameterError(f"{name}: must be <= {high}, got {v}")
    return v


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body parameters of the multirotor and its rotor geometry.

    mass      kg        m (Table 3-1: 0.612)
    inertia   kg m^2    (Jx, Jy, Jz) about the body axes (0.0154, 0.0154, 0.0309)
    gravity   m/s^2     g (9.81)
    drag      (kd1..kd6): N s/m for kd1..kd3, N m s/rad for kd4..kd6 (Eq. 2-7, 2-15)
    geometry  Geometry  rotor positions, spin directions (k_m/k_f), limits (core/geometry.py);
                        default: the thesis' '+' frame with l = 0.305 m and yaw moment arm l
    """

    mass: float = 0.612
    inertia: tuple = (0.0154, 0.0154, 0.0309)
    gravity: float = 9.81
    drag: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    geometry: Geometry = THESIS_GEOMETRY

    def __post_init__(self):
        object.__setattr__(self, "mass", check_finite("mass", self.mass, 0.0, 1e4, low_open=True))
        inertia = tuple(self.inertia)
        if len(inertia) != 3:
            raise ParameterError(f"inertia: expected 3 values (Jx, Jy, Jz), got {len(inertia)}")
        object.__setattr__(
            self,
            "inertia",
            tuple(check_finite(f"inertia[{i}]", j, 0.0, 1e4, low_open=True) for i, j in enumerate(inertia)),
        )
        object.__setattr__(self, "gravity", check_finite("gravity", self.gravity, 0.0, 100.0))
        drag = tuple(self.drag)
        if len(drag) != 6:
            raise ParameterError(f"drag: expected 6 values (kd1..kd6), got {len(drag)}")
        object.__setattr__(self, "drag", tuple(check_finite(f"drag[{i}]", d, 0.0, 1e4) for i, d in enumerate(drag)))
        if not isinstance(self.geometry, Geometry):
            raise ParameterError(f"geometry: expected a Geometry, got {type(self.geometry).__name__}")

    @property
    def hover_thrust(self):
        """Total thrust that balances gravity, N."""
        return self.mass * self.gravity


THESIS_VEHICLE = VehicleParams()
