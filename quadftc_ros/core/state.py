"""What a controller sees of the vehicle: the measured state, in SI units and radians."""

from dataclasses import dataclass

from .model import euler_rates


@dataclass(frozen=True)
class VehicleState:
    """Measured vehicle state at sim time ``t`` (s).

    position     (x, y, z) world frame, m
    velocity     (vx, vy, vz) world frame, m/s
    euler        (roll, pitch, yaw) ZYX, rad
    euler_rates  (roll_dot, pitch_dot, yaw_dot), rad/s
    """

    t: float
    position: tuple
    velocity: tuple
    euler: tuple
    euler_rates: tuple

    @classmethod
    def from_vector(cls, t, s, model):
        return cls(t, (s[0], s[1], s[2]), (s[3], s[4], s[5]), (s[6], s[7], s[8]),
                   tuple(euler_rates(s, model)))
