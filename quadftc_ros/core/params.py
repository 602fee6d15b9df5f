"""Vehicle parameters with units, and their validation.

Defaults are Table 3-1 of the thesis (m, l, Jx, Jy, Jz, g). Frames follow the thesis and
REP-103: world x forward (east), y left (north), z up; body x forward, y left, z up.
Rotors: 1 rear, 2 left, 3 front, 4 right; 1 and 3 spin counter-clockwise.
"""

import math
from dataclasses import dataclass, replace

from .errors import ParameterError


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
    """Rigid-body and geometry parameters of the quadrotor.

    mass            kg        m (Table 3-1: 0.612)
    arm_length      m         l, rotor to centre of gravity (0.305)
    inertia         kg m^2    (Jx, Jy, Jz) (0.0154, 0.0154, 0.0309)
    gravity         m/s^2     g (9.81)
    drag            (kd1..kd6): N s/m for kd1..kd3, N m s/rad for kd4..kd6 (Eq. 2-7, 2-15)
    yaw_moment_arm  m         yaw moment = yaw_moment_arm * (F1 + F3 - F2 - F4). The thesis
                              uses l (Eq. 2-15); a real rotor's drag-to-thrust ratio is
                              nearer 0.01-0.05 m, so this is kept separate.
    """

    mass: float = 0.612
    arm_length: float = 0.305
    inertia: tuple = (0.0154, 0.0154, 0.0309)
    gravity: float = 9.81
    drag: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    yaw_moment_arm: float = 0.305

    def __post_init__(self):
        object.__setattr__(self, "mass", check_finite("mass", self.mass, 0.0, 1e4, low_open=True))
        object.__setattr__(
            self, "arm_length", check_finite("arm_length", self.arm_length, 0.0, 100.0, low_open=True))
        inertia = tuple(self.inertia)
        if len(inertia) != 3:
            raise ParameterError(f"inertia: expected 3 values (Jx, Jy, Jz), got {len(inertia)}")
        object.__setattr__(self, "inertia", tuple(
            check_finite(f"inertia[{i}]", j, 0.0, 1e4, low_open=True) for i, j in enumerate(inertia)))
        object.__setattr__(self, "gravity", check_finite("gravity", self.gravity, 0.0, 100.0))
        drag = tuple(self.drag)
        if len(drag) != 6:
            raise ParameterError(f"drag: expected 6 values (kd1..kd6), got {len(drag)}")
        object.__setattr__(self, "drag", tuple(
            check_finite(f"drag[{i}]", d, 0.0, 1e4) for i, d in enumerate(drag)))
        object.__setattr__(self, "yaw_moment_arm", check_finite(
            "yaw_moment_arm", self.yaw_moment_arm, 0.0, 100.0, low_open=True))

    def scaled(self, mass_scale=1.0, inertia_scale=1.0):
        """The same vehicle with mass and inertias multiplied (parameter uncertainty)."""
        return replace(self, mass=self.mass * mass_scale,
                       inertia=tuple(j * inertia_scale for j in self.inertia))

    @property
    def hover_thrust(self):
        """Total thrust that balances gravity, N."""
        return self.mass * self.gravity


THESIS_VEHICLE = VehicleParams()
