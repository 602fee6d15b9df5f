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
from .base import Controller, new_output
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

    @property
    def low(self):
        """The projection's lower bound, -inf without projection."""
        return -math.inf if self.alpha_min is None else self.alpha_min

    @property
    def high(self):
        return math.inf if self.alpha_max is None else self.alpha_max


def adaptive_channel(c1, c2, gamma, gain, drift, r, r_dot, r_ddot, x, x_dot, alpha, angle):
    """One channel of Eq. 5-5..5-8: (u_i, alpha_hat_i's rate, (y1^2 + y2^2) / 2)."""
    y1 = x - r
    if angle:  # the shorter way round
        y1 = wrap_angle(y1)
    e_rate = x_dot - r_dot
    y2 = e_rate + c1 * y1
    dbeta = -c1 * e_rate
    uc = (-c2 * y2 - y1 + dbeta + r_ddot - drift) / gain
    return alpha * uc, -gamma * gain * uc * y2, 0.5 * (y1 * y1 + y2 * y2)


def adaptive_law(c1, c2, gamma, vehicle, m, rv, rr, ra, alpha):
    """Ch. 5's law: ((u1..u4), (alpha_hat rates), the tracking part of Eq. 5-9) for the measured
    state m (12 values), the reference's value, rate and acceleration (4 each) and the estimates
    alpha (4). ``vehicle``: the controller's (mass, g, Jx, Jy, Jz, s_x, s_y, s_z)."""
    mass, g, jx, jy, jz, sx, sy, sz = vehicle
    roll, pitch = m[6], m[7]
    droll, dpitch, dyaw = m[9], m[10], m[11]
    cc = math.cos(pitch) * math.cos(roll)
    gain0, gain1, gain2, gain3 = cc / mass, sx / jx, sy / jy, sz / jz
    d1 = -dpitch * dyaw * (jz - jy) / jx
    d2 = -droll * dyaw * (jx - jz) / jy
    d3 = -dpitch * droll * (jy - jx) / jz
    u0, a0, l0 = adaptive_channel(c1[0], c2[0], gamma[0], gain0, -g, rv[0], rr[0], ra[0], m[2], m[5], alpha[0], False)
    u1, a1, l1 = adaptive_channel(c1[1], c2[1], gamma[1], gain1, d1, rv[1], rr[1], ra[1], m[6], m[9], alpha[1], True)
    u2, a2, l2 = adaptive_channel(c1[2], c2[2], gamma[2], gain2, d2, rv[2], rr[2], ra[2], m[7], m[10], alpha[2], True)
    u3, a3, l3 = adaptive_channel(c1[3], c2[3], gamma[3], gain3, d3, rv[3], rr[3], ra[3], m[8], m[11], alpha[3], True)
    return (u0, u1, u2, u3), (a0, a1, a2, a3), 0.0 + l0 + l1 + l2 + l3


def advance_estimates(alpha, rate, dt, low, high):
    """alpha_hat after dt s of its rate (explicit Euler), kept in [low, high] (+-inf: no projection)."""
    out0 = _project(alpha[0] + dt * rate[0], low, high)
    out1 = _project(alpha[1] + dt * rate[1], low, high)
    out2 = _project(alpha[2] + dt * rate[2], low, high)
    out3 = _project(alpha[3] + dt * rate[3], low, high)
    return out0, out1, out2, out3


def _project(a, low, high):
    if a < low:
        a = low
    if a > high:
        a = high
    return a


class AdaptiveController(Controller):
    controller_type = "adaptive"

    def __init__(self, params, gains: AdaptiveGains):
        if not isinstance(gains, AdaptiveGains):
            raise TypeError("gains must be AdaptiveGains")
        self.params = params
        self.gains = gains
        self.vehicle = params.control_constants
        self.reset()

    saturated = False  # set by the control step after allocating: the allocator had a rotor at a limit

    def reset(self):
        self.alpha_hat = tuple(self.gains.alpha_initial)
        self._alpha_dot = (0.0,) * 4
        self._t_last = None

    def _advance_estimates(self, t):
        g = self.gains
        if self.saturated and g.freeze_on_saturation:
            self._t_last = t
            return
        if self._t_last is not None and t > self._t_last:
            self.alpha_hat = advance_estimates(self.alpha_hat, self._alpha_dot, t - self._t_last, g.low, g.high)
        self._t_last = t

    def update(self, t, state, reference):
        self._advance_estimates(t)
        g = self.gains
        u, self._alpha_dot, lyap = adaptive_law(
            g.c1, g.c2, g.gamma, self.vehicle, state.values, reference.value, reference.rate, reference.accel,
            self.alpha_hat,
        )  # fmt: skip
        return new_output(u, lyap, self.alpha_hat, None)
