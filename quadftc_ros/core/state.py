"""What a controller sees of the vehicle: the measured state, in SI units and radians."""

from dataclasses import dataclass

from .frames import canonical_euler, euler_rates_from_body_rates, is_canonical
from .model import body_rates, euler_rates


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
        """The state as a quaternion-based source (Odometry) would report it: Euler angles in
        their canonical ranges, rates re-expressed for them when they had to be changed."""
        if is_canonical(s[6], s[7], s[8]):
            return cls(t, (s[0], s[1], s[2]), (s[3], s[4], s[5]), (s[6], s[7], s[8]),
                       tuple(euler_rates(s, model)))
        angles = canonical_euler(s[6], s[7], s[8])
        p, q, r = body_rates(s, model)
        return cls(t, (s[0], s[1], s[2]), (s[3], s[4], s[5]), angles,
                   euler_rates_from_body_rates(angles[0], angles[1], p, q, r))
