"""The Lyapunov (backstepping) controller of Eq. 3-13.

For each channel x in (z, roll, pitch, yaw) with reference r:
    z1 = r - x,  z2 = r_dot + ka z1 - x_dot                         (Eq. 3-4, 3-8)
    v  = r_ddot + (1 - ka^2) z1 + (ka + kb) z2                       (Eq. 3-12)
    u1 = m / (cos(theta) cos(phi)) (v_z + g)
    u2 = ((Jz - Jy) theta_dot psi_dot + Jx v_phi) / s_x   (likewise u3, u4)
u is the virtual control of the vehicle's geometry (core/vehicle/geometry.py): u1 the thrust (N), u2..u4
the body moments over the scales s of the geometry; for the thesis' '+' frame s = (l, l, l) and
u is the thesis' U exactly.
The Lyapunov function reported is V2 = sum over channels of (z1^2 + z2^2) / 2, whose derivative
along the nominal closed loop is -sum(ka z1^2 + kb z2^2).
"""

import math
from dataclasses import dataclass

from ..paramspec import check, per_channel, spec
from ..vehicle.frames import wrap_angle
from .base import Controller, new_output

GAIN_LOW, GAIN_HIGH = 1e-6, 1e6


@dataclass(frozen=True)
class LyapunovGains:
    """ka, kb per channel (z, roll, pitch, yaw): one value or four (thesis: 1 & 3, 5 & 30, 1.8 & 0.9)."""

    ka: tuple = spec((5.0,) * 4, "Lyapunov gain ka (Eq. 3-4)", "1/s", GAIN_LOW, GAIN_HIGH, per_channel=True, live=True)
    kb: tuple = spec((30.0,) * 4, "Lyapunov gain kb (Eq. 3-8)", "1/s", GAIN_LOW, GAIN_HIGH, per_channel=True, live=True)

    def __post_init__(self):
        check(LyapunovGains, vars(self))
        for name in ("ka", "kb"):
            object.__setattr__(self, name, per_channel(getattr(self, name)))


def backstep(ka, kb, r, r_dot, r_ddot, x, x_dot, angle):
    """One channel of Eq. 3-4..3-12: (v, (z1^2 + z2^2) / 2) for reference r with its first and
    second derivative, measured x and x_dot; an ``angle`` error goes the shorter way round."""
    z1 = r - x
    if angle:
        z1 = wrap_angle(z1)
    z2 = r_dot + ka * z1 - x_dot
    return r_ddot + (1.0 - ka * ka) * z1 + (ka + kb) * z2, 0.5 * (z1 * z1 + z2 * z2)


def lyapunov_law(ka, kb, vehicle, m, rv, rr, ra):
    """Eq. 3-13: (u1, u2, u3, u4, V2) for the measured state m (12 values: position, velocity,
    Euler angles, Euler rates) and the reference's value, rate and acceleration rv, rr, ra of
    (z, roll, pitch, yaw). ``vehicle``: the controller's (mass, g, Jx, Jy, Jz, s_x, s_y, s_z)."""
    mass, g, jx, jy, jz, sx, sy, sz = vehicle
    v0, l0 = backstep(ka[0], kb[0], rv[0], rr[0], ra[0], m[2], m[5], False)
    v1, l1 = backstep(ka[1], kb[1], rv[1], rr[1], ra[1], m[6], m[9], True)
    v2, l2 = backstep(ka[2], kb[2], rv[2], rr[2], ra[2], m[7], m[10], True)
    v3, l3 = backstep(ka[3], kb[3], rv[3], rr[3], ra[3], m[8], m[11], True)
    roll, pitch = m[6], m[7]
    droll, dpitch, dyaw = m[9], m[10], m[11]
    u1 = mass / (math.cos(pitch) * math.cos(roll)) * (v0 + g)
    u2 = ((jz - jy) * dpitch * dyaw + jx * v1) / sx
    u3 = ((jx - jz) * droll * dyaw + jy * v2) / sy
    u4 = ((jy - jx) * dpitch * droll + jz * v3) / sz
    return u1, u2, u3, u4, 0.0 + l0 + l1 + l2 + l3


class LyapunovController(Controller):
    controller_type = "lyapunov"

    def __init__(self, params, gains: LyapunovGains):
        if not isinstance(gains, LyapunovGains):
            raise TypeError("gains must be LyapunovGains")
        self.params = params
        self.gains = gains
        self.vehicle = params.control_constants

    def update(self, t, state, reference):
        g = self.gains
        rv, rr, ra = reference
        out = lyapunov_law(g.ka, g.kb, self.vehicle, state.values, rv, rr, ra)
        return new_output(out[:4], out[4], None, None)
