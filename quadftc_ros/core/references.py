"""Reference trajectories for the four controlled channels (z, roll, pitch, yaw)."""

import math
from dataclasses import dataclass

from .params import check_finite


@dataclass(frozen=True)
class Reference:
    """Desired value, first and second derivative of (z [m], roll, pitch, yaw [rad])."""

    value: tuple
    rate: tuple = (0.0, 0.0, 0.0, 0.0)
    accel: tuple = (0.0, 0.0, 0.0, 0.0)


class ThesisReference:
    """z_r = z0 + rate * t with constant Euler angles (Ch. 3-5: z_r = 1 + 0.1 t, 10 deg each;
    Ch. 6: z_r = 0.4 m, rate 0)."""

    def __init__(self, altitude_initial=1.0, altitude_rate=0.1, attitude_deg=(10.0, 10.0, 10.0)):
        self.z0 = check_finite("reference.altitude.initial", altitude_initial, -1e4, 1e4)
        self.rate = check_finite("reference.altitude.rate", altitude_rate, -100.0, 100.0)
        if len(attitude_deg) != 3:
            raise ValueError("reference.attitude_deg: expected 3 angles (roll, pitch, yaw)")
        self.attitude = tuple(
            math.radians(check_finite(f"reference.attitude_deg[{i}]", a, -89.0, 89.0))
            for i, a in enumerate(attitude_deg)
        )

    def __call__(self, t):
        return Reference((self.z0 + self.rate * t, *self.attitude), (self.rate, 0.0, 0.0, 0.0))
