"""Position hold and waypoint flight: an outer PID loop on position around the thesis' attitude
laws (not in the thesis; its Sec. 7 asks for position control on a test bed).

Why a PID outer loop around the backstepping inner loop: the thesis' laws (Eq. 3-13, Ch. 5)
control altitude and Euler angles; position enters only through the tilt of the thrust vector,
two integrations further out. A cascaded design keeps the thesis' inner loop as it is and adds
the missing loop in the simplest form whose properties are well known: a PD term places the
outer poles (well below the inner loop's bandwidth), and an integral term removes the steady
offset a silent rotor fault leaves (no thesis law has integral action). The integrator is frozen
while the allocator saturates and while an axis' error is outside a band (anti-windup: a setpoint
step does not wind it up), and clamped.

    e = p_ref - p,  a = kp e + kd (v_ref - v) + ki int(e) dt,  |a_xy| <= (g + a_z) tan(tilt_max)
    f = m (a + g e_z)                              desired thrust vector, world frame
    roll_d = asin(-f'_y / |f|),  pitch_d = atan2(f'_x, f_z)   with f' = Rz(-yaw) f, yaw measured
    u1 = f . (R e_z)                               thrust along the current body z axis
The inner law gets (roll_d, pitch_d, yaw_ref) as its references and supplies u2..u4; its own
altitude channel is given a zero error, so an adaptive inner law does not adapt on it.
"""

import math
from dataclasses import dataclass

from ..paramspec import check, spec
from .base import Controller, ControlOutput
from .references import Reference

G_LOW, G_HIGH = 0.0, 1e4


@dataclass(frozen=True)
class PositionGains:
    """The outer loop's gains and limits (the scenario's 'controller.position' section)."""

    kp: float = spec(6.0, "position gain: commanded acceleration per metre of error", "1/s^2", G_LOW, G_HIGH, live=True)
    kd: float = spec(4.5, "velocity gain", "1/s", G_LOW, G_HIGH, live=True)
    ki: float = spec(2.0, "integral gain on the position error (0: none)", "1/s^3", G_LOW, G_HIGH, live=True)
    i_max: float = spec(2.0, "bound of the integrated position error, per axis", "m s", 0.0, 1e3, live=True)
    i_band: float = spec(
        0.5,
        "integrate an axis only while its error is within this band (a step of the "
        "setpoint does not wind the integrator up)",
        "m",
        0.0,
        1e3,
        live=True,
    )
    tilt_max_deg: float = spec(30.0, "largest tilt of the commanded thrust from vertical", "deg", 1.0, 80.0, live=True)
    climb_accel_max: float = spec(
        5.0, "largest commanded vertical acceleration, up or down", "m/s^2", 0.1, 50.0, live=True
    )

    def __post_init__(self):
        check(PositionGains, vars(self), "controller.position.")

    @property
    def loop(self):
        """What position_command takes: (kp, kd, ki, tan(tilt_max), climb_accel_max)."""
        return (self.kp, self.kd, self.ki, math.tan(math.radians(self.tilt_max_deg)), self.climb_accel_max)


@dataclass(frozen=True)
class Setpoint:
    """Where to be: position (x, y, z) m in the world frame and yaw rad, with optional feed-forward
    velocity (m/s) and acceleration (m/s^2)."""

    position: tuple
    yaw: float = 0.0
    velocity: tuple = (0.0, 0.0, 0.0)
    accel: tuple = (0.0, 0.0, 0.0)


def integrate_position(integral, e, dt, i_max, i_band):
    """The integral of the position error e (3) after dt s: an axis integrates only while its error
    is within i_band, and stays within +-i_max."""
    return (
        _integrate_axis(integral[0], e[0], dt, i_max, i_band),
        _integrate_axis(integral[1], e[1], dt, i_max, i_band),
        _integrate_axis(integral[2], e[2], dt, i_max, i_band),
    )


def _integrate_axis(i, e, dt, i_max, i_band):
    if not abs(e) <= i_band:
        return i
    v = i + e * dt
    v = -i_max if -i_max > v else v  # min(max(v, -i_max), i_max)
    return i_max if i_max < v else v


def position_command(gains, vehicle, m, e, ev, integral, accel, yaw_ref):
    """The outer loop (see the module docstring): (thrust along the current body z N, roll_d,
    pitch_d rad) for the measured state m (12 values), the position and velocity errors e, ev (3
    each, world), the integral (3), the feed-forward acceleration (3) and the yaw setpoint.
    ``gains``: (kp, kd, ki, tan(tilt_max), climb_accel_max); ``vehicle``: the controller's (mass,
    g, ...)."""
    kp, kd, ki, tan_tilt, climb = gains
    mass, g = vehicle[0], vehicle[1]
    a0 = kp * e[0] + kd * ev[0] + ki * integral[0] + accel[0]
    a1 = kp * e[1] + kd * ev[1] + ki * integral[1] + accel[1]
    a2 = kp * e[2] + kd * ev[2] + ki * integral[2] + accel[2]
    a2 = -climb if -climb > a2 else a2  # min(max(a2, -climb), climb)
    a2 = climb if climb < a2 else a2
    fz = mass * (a2 + g)
    if fz < 0.1 * mass * g:  # never ask to fall faster than at 0.9 g
        fz = 0.1 * mass * g
    h_max = fz * tan_tilt
    fx, fy = mass * a0, mass * a1
    h = math.sqrt(fx * fx + fy * fy)
    if h > h_max:
        fx, fy = fx * h_max / h, fy * h_max / h
    # the tilt about the heading the vehicle has, not the one it is asked for: a vehicle that has
    # given up yaw (a hexarotor after a rotor failure) turns away from yaw_ref, and a tilt made
    # for yaw_ref would point its thrust the wrong way
    cyw, syw = math.cos(m[8]), math.sin(m[8])
    f_norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    fxb, fyb = cyw * fx + syw * fy, -syw * fx + cyw * fy
    s = -fyb / f_norm
    s = s if s < 1.0 else 1.0  # max(-1.0, min(1.0, s))
    s = s if s > -1.0 else -1.0
    roll_d = math.asin(s)
    pitch_d = math.atan2(fxb, fz)
    cr, sr, cp, sp = math.cos(m[6]), math.sin(m[6]), math.cos(m[7]), math.sin(m[7])
    thrust = fx * (cyw * sp * cr + syw * sr) + fy * (syw * sp * cr - cyw * sr) + fz * (cp * cr)
    return (thrust if thrust > 0.0 else 0.0), roll_d, pitch_d


class PositionController(Controller):
    """Outer position loop around an inner attitude law (LyapunovController or AdaptiveController).

    ``update(t, state, setpoint)`` takes a Setpoint relative to ``origin``, the position of the
    first state it sees (take-off from anywhere); ``saturated`` (set by the control step after
    allocating) freezes the integrator for the next step.
    """

    controller_type = "position"

    def __init__(self, params, gains: PositionGains, inner: Controller):
        if not isinstance(gains, PositionGains):
            raise TypeError("gains must be PositionGains")
        self.params = params
        self.gains = gains
        self.inner = inner
        self.vehicle = params.control_constants
        self.saturated = False
        self.reset()

    def reset(self):
        self.inner.reset()
        self._integral = (0.0, 0.0, 0.0)
        self._t_last = None
        self.origin = None

    def update(self, t, state, setpoint):
        g = self.gains
        m = state.values
        if self.origin is None:  # setpoints are relative to where the vehicle is when control starts
            self.origin = m[0:3]
        o, p, v = self.origin, setpoint.position, setpoint.velocity
        target = (o[0] + p[0], o[1] + p[1], o[2] + p[2])
        e = (target[0] - m[0], target[1] - m[1], target[2] - m[2])
        ev = (v[0] - m[3], v[1] - m[4], v[2] - m[5])
        if self._t_last is not None and t > self._t_last and not self.saturated and g.ki > 0.0:
            self._integral = integrate_position(self._integral, e, t - self._t_last, g.i_max, g.i_band)
        self._t_last = t
        thrust, roll_d, pitch_d = position_command(
            g.loop, self.vehicle, m, e, ev, self._integral, setpoint.accel, setpoint.yaw
        )
        if self.inner.controller_type == "adaptive":
            # The adaptive law keeps its own altitude channel (Eq. 5-5..5-8) on the setpoint's
            # altitude, so its estimate alpha_hat_z sees a thrust channel loss; x, y come from
            # the outer loop through the tilt.
            out = self.inner.update(t, state, Reference((target[2], roll_d, pitch_d, setpoint.yaw)))
            thrust = out.u[0]
        else:  # the inner law's altitude channel is given no error
            out = self.inner.update(t, state, Reference((m[2], roll_d, pitch_d, setpoint.yaw), (m[5], 0.0, 0.0, 0.0)))
        lyap = out.lyapunov + 0.5 * (0 + e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        return ControlOutput(
            (thrust, out.u[1], out.u[2], out.u[3]), lyap, out.estimates, (*target, roll_d, pitch_d, setpoint.yaw)
        )


@dataclass(frozen=True)
class Waypoint:
    """One entry of a scenario's 'reference.waypoints'."""

    time: float = spec(0.0, "from when the setpoint holds", "s", 0.0, 1e6)
    position: tuple = spec((0.0, 0.0, 0.0), "x, y, z from where control starts", "m", -1e4, 1e4, length=3)
    yaw_deg: float = spec(0.0, "yaw setpoint", "deg", -360.0, 360.0)


class WaypointReference:
    """Setpoints held from their time on (the first at t = 0): a hover, a square, a sequence."""

    def __init__(self, waypoints):
        wps = sorted(waypoints, key=lambda w: w.time)
        if not wps or wps[0].time != 0.0:
            raise ValueError("waypoints: the first must be at time 0")
        self.waypoints = tuple(wps)
        self._setpoints = [(w.time, Setpoint(tuple(map(float, w.position)), math.radians(w.yaw_deg))) for w in wps]

    def __call__(self, t):
        sp = self._setpoints[0][1]
        for t0, s in self._setpoints:
            if t0 <= t + 1e-12:
                sp = s
            else:
                break
        return sp
