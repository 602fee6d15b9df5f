"""The Lyapunov-based adaptive controller of Ch. 5 (Eq. 5-5..5-28).

For each channel i (z, roll, pitch, yaw) with plant gain b*_i (Eq. 5-1) and alpha_i = 1/b*_i:
    y_i1 = x - r,  beta_i = -c_i1 y_i1,  y_i2 = x_dot - r_dot - beta_i
    beta_i_dot = -c_i1 (x_dot - r_dot)
    u_ci = G_i^-1 (-c_i2 y_i2 - y_i1 + beta_i_dot + r_ddot - Psi_i)      (Eq. 5-6, 5-16, ...)
    u_i  = alpha_hat_i u_ci                                             (Eq. 5-5, 5-15, ...)
    alpha_hat_i_dot = -gamma_i G_i u_ci y_i2                            (Eq. 5-8, 5-18, ...)
with G = (cos(theta)cos(phi)/m, s_x/Jx, s_y/Jy, s_z/Jz) and Psi the drift terms of Eq. 3-2; s are
the moment scales of the geometry's virtual control (l, l, l for the thesis' '+' frame).
(Eq. 5-14 and 5-16 print psi where psi_dot is meant; psi_dot is used.)

Discrete time: the law is evaluated once per control period and alpha_hat is advanced by
explicit Euler over the time since the previous call. With the thesis constants the loop is
stiff: it needs a control step of about 0.2 ms or finer (see docs/reproduction.md).

Optional projection (not in the thesis): alpha_hat is kept inside [alpha_min, alpha_max].

The Lyapunov value reported is the tracking part sum(y_i1^2 + y_i2^2)/2 of Eq. 5-9; the
estimation term b*_i (alpha_hat_i - alpha_i)^2 / (2 gamma_i) needs the true b*, which the
controller does not know.
"""

import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..paramspec import check, per_channel, spec
from ..vehicle.frames import wrap_angle
from .base import Controller, ControlOutput
from .lyapunov import GAIN_HIGH, GAIN_LOW


@dataclass(frozen=True)
class AdaptiveGains:
    """Constants of Ch. 5 per channel (z, roll, pitch, yaw).

    c1, c2        1/s, > 0     (thesis: 302/416/408/390 and 18/14/15/12.8)
    gamma         > 0          adaptation rates (0.01, 0.015, 0.0146, 0.013)
    alpha_initial             initial alpha_hat per channel, > 0 (1 = healthy actuators)
    alpha_min, alpha_max      projection bounds; None disables projection (thesis)
    """

    c1: tuple = spec(
        (302.0, 416.0, 408.0, 390.0), "adaptive constant c_i1", "1/s", GAIN_LOW, GAIN_HIGH, per_channel=True, live=True
    )
    c2: tuple = spec(
        (18.0, 14.0, 15.0, 12.8), "adaptive constant c_i2", "1/s", GAIN_LOW, GAIN_HIGH, per_channel=True, live=True
    )
    gamma: tuple = spec(
        (0.01, 0.015, 0.0146, 0.013), "adaptation rate gamma_i", "", GAIN_LOW, GAIN_HIGH, per_channel=True, live=True
    )
    alpha_initial: tuple = spec((1.0,) * 4, "initial alpha_hat (1/b*)", "", GAIN_LOW, GAIN_HIGH, per_channel=True)
    alpha_min: float = spec(
        None,
        "projection lower bound on alpha_hat (unset: no projection, as in the thesis)",
        "",
        GAIN_LOW,
        GAIN_HIGH,
        optional=True,
        live=True,
    )
    alpha_max: float = spec(
        None,
        "projection upper bound on alpha_hat (unset: no projection)",
        "",
        GAIN_LOW,
        GAIN_HIGH,
        optional=True,
        live=True,
    )
    freeze_on_saturation: bool = spec(
        False,
        "hold alpha_hat while the allocator has a rotor at a limit (not in the thesis: the law cannot tell a "
        "saturated rotor from a lost one)",
        live=True,
    )

    def __post_init__(self):
        check(AdaptiveGains, vars(self))
        for name in ("c1", "c2", "gamma", "alpha_initial"):
            object.__setattr__(self, name, per_channel(getattr(self, name)))
        lo, hi = self.alpha_min, self.alpha_max
        lo = None if lo is None else float(lo)
        hi = None if hi is None else float(hi)
        if lo is not None and hi is not None and lo >= hi:
            raise ParameterError(f"alpha_min ({lo}) must be below alpha_max ({hi})")
        object.__setattr__(self, "alpha_min", lo)
        object.__setattr__(self, "alpha_max", hi)


class AdaptiveController(Controller):
    kind = "adaptive"

    def __init__(self, params, gains: AdaptiveGains):
        if not isinstance(gains, AdaptiveGains):
            raise TypeError("gains must be AdaptiveGains")
        self.params = params
        self.gains = gains
        self.reset()

    saturated = False  # set by the control step after allocating: the allocator had a rotor at a limit

    def reset(self):
        self.alpha_hat = list(self.gains.alpha_initial)
        self._alpha_dot = [0.0] * 4
        self._t_last = None

    def _advance_estimates(self, t):
        if self.saturated and self.gains.freeze_on_saturation:
            self._t_last = t
            return
        if self._t_last is not None and t > self._t_last:
            dt = t - self._t_last
            lo, hi = self.gains.alpha_min, self.gains.alpha_max
            for i in range(4):
                a = self.alpha_hat[i] + dt * self._alpha_dot[i]
                if lo is not None and a < lo:
                    a = lo
                if hi is not None and a > hi:
                    a = hi
                self.alpha_hat[i] = a
        self._t_last = t

    def update(self, t, state, reference):
        self._advance_estimates(t)
        p, g = self.params, self.gains
        jx, jy, jz = p.inertia
        roll, pitch = state.euler[0], state.euler[1]
        droll, dpitch, dyaw = state.euler_rates
        cc = math.cos(pitch) * math.cos(roll)
        sx, sy, sz = p.geometry.scales
        gain = (cc / p.mass, sx / jx, sy / jy, sz / jz)
        drift = (
            -p.gravity,
            -dpitch * dyaw * (jz - jy) / jx,
            -droll * dyaw * (jx - jz) / jy,
            -dpitch * droll * (jy - jx) / jz,
        )
        x = (state.position[2], *state.euler)
        dx = (state.velocity[2], *state.euler_rates)
        u = [0.0] * 4
        lyap = 0.0
        for i in range(4):
            c1, c2 = g.c1[i], g.c2[i]
            y1 = x[i] - reference.value[i]
            if i:  # angles: the shorter way round
                y1 = wrap_angle(y1)
            e_rate = dx[i] - reference.rate[i]
            y2 = e_rate + c1 * y1
            dbeta = -c1 * e_rate
            uc = (-c2 * y2 - y1 + dbeta + reference.accel[i] - drift[i]) / gain[i]
            u[i] = self.alpha_hat[i] * uc
            self._alpha_dot[i] = -g.gamma[i] * gain[i] * uc * y2
            lyap += 0.5 * (y1 * y1 + y2 * y2)
        return ControlOutput(tuple(u), lyap, tuple(self.alpha_hat))
