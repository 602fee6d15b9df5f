"""Reference trajectories for the four controlled channels (z, roll, pitch, yaw)."""

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..paramspec import check, spec

ZERO4 = (0.0, 0.0, 0.0, 0.0)


class Reference(NamedTuple):
    """Desired value, first and second derivative of (z [m], roll, pitch, yaw [rad])."""

    value: tuple
    rate: tuple = (0.0, 0.0, 0.0, 0.0)
    accel: tuple = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ThesisReference:
    """z_r = z0 + rate * t with constant Euler angles (Ch. 3-5: z_r = 1 + 0.1 t, 10 deg each;
    Ch. 6: z_r = 0.4 m, rate 0)."""

    altitude_initial: float = spec(1.0, "z_r at t = 0", "m", -1e4, 1e4, live=True)
    altitude_rate: float = spec(0.1, "dz_r/dt", "m/s", -100.0, 100.0, live=True)
    attitude_deg: tuple = spec(
        (10.0, 10.0, 10.0), "reference roll, pitch, yaw", "deg", -89.0, 89.0, length=3, live=True
    )

    def __post_init__(self):
        check(ThesisReference, vars(self), "reference.")
        object.__setattr__(self, "altitude_initial", float(self.altitude_initial))
        object.__setattr__(self, "altitude_rate", float(self.altitude_rate))
        object.__setattr__(self, "attitude_deg", tuple(float(a) for a in self.attitude_deg))
        object.__setattr__(self, "attitude", tuple(math.radians(a) for a in self.attitude_deg))
        object.__setattr__(self, "_rate", (self.altitude_rate, 0.0, 0.0, 0.0))

    def __call__(self, t):
        value = (self.altitude_initial + self.altitude_rate * t, *self.attitude)
        return tuple.__new__(Reference, (value, self._rate, ZERO4))  # a Reference, made as a tuple is: every step
