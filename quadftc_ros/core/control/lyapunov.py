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
from .base import Controller, ControlOutput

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


class LyapunovController(Controller):
    kind = "lyapunov"

    def __init__(self, params, gains: LyapunovGains):
        if not isinstance(gains, LyapunovGains):
            raise TypeError("gains must be LyapunovGains")
        self.params = params
        self.gains = gains

    def update(self, t, state, reference):
        p = self.params
        jx, jy, jz = p.inertia
        x = (state.position[2], *state.euler)
        dx = (state.velocity[2], *state.euler_rates)
        v = [0.0] * 4
        lyap = 0.0
        for i in range(4):
            ka, kb = self.gains.ka[i], self.gains.kb[i]
            z1 = reference.value[i] - x[i]
            if i:  # angles: the shorter way round
                z1 = wrap_angle(z1)
            z2 = reference.rate[i] + ka * z1 - dx[i]
            v[i] = reference.accel[i] + (1.0 - ka * ka) * z1 + (ka + kb) * z2
            lyap += 0.5 * (z1 * z1 + z2 * z2)
        roll, pitch = state.euler[0], state.euler[1]
        droll, dpitch, dyaw = state.euler_rates
        u1 = p.mass / (math.cos(pitch) * math.cos(roll)) * (v[0] + p.gravity)
        sx, sy, sz = p.geometry.scales
        u2 = ((jz - jy) * dpitch * dyaw + jx * v[1]) / sx
        u3 = ((jx - jz) * droll * dyaw + jy * v[2]) / sy
        u4 = ((jy - jx) * dpitch * droll + jz * v[3]) / sz
        return ControlOutput((u1, u2, u3, u4), lyap)
