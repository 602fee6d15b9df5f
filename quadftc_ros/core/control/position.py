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
    roll_d = asin(-f'_y / |f|),  pitch_d = atan2(f'_x, f_z)   with f' = Rz(-yaw_ref) f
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


@dataclass(frozen=True)
class Setpoint:
    """Where to be: position (x, y, z) m in the world frame and yaw rad, with optional feed-forward
    velocity (m/s) and acceleration (m/s^2)."""

    position: tuple
    yaw: float = 0.0
    velocity: tuple = (0.0, 0.0, 0.0)
    accel: tuple = (0.0, 0.0, 0.0)


class PositionController(Controller):
    """Outer position loop around an inner attitude law (LyapunovController or AdaptiveController).

    ``update(t, state, setpoint)`` takes a Setpoint relative to ``origin``, the position of the
    first state it sees (take-off from anywhere); ``saturated`` (set by the control step after
    allocating) freezes the integrator for the next step.
    """

    kind = "position"

    def __init__(self, params, gains: PositionGains, inner: Controller):
        if not isinstance(gains, PositionGains):
            raise TypeError("gains must be PositionGains")
        self.params = params
        self.gains = gains
        self.inner = inner
        self.saturated = False
        self.reset()

    def reset(self):
        self.inner.reset()
        self._integral = [0.0, 0.0, 0.0]
        self._t_last = None
        self.origin = None

    def update(self, t, state, setpoint):
        p, g = self.params, self.gains
        if self.origin is None:  # setpoints are relative to where the vehicle is when control starts
            self.origin = tuple(state.position)
        target = tuple(o + s for o, s in zip(self.origin, setpoint.position))
        e = [r - x for r, x in zip(target, state.position)]
        ev = [r - v for r, v in zip(setpoint.velocity, state.velocity)]
        if self._t_last is not None and t > self._t_last and not self.saturated and g.ki > 0.0:
            dt = t - self._t_last
            self._integral = [
                min(max(i + ei * dt, -g.i_max), g.i_max) if abs(ei) <= g.i_band else i
                for i, ei in zip(self._integral, e)
            ]
        self._t_last = t
        a = [g.kp * ei + g.kd * evi + g.ki * ii + af for ei, evi, ii, af in zip(e, ev, self._integral, setpoint.accel)]
        a[2] = min(max(a[2], -g.climb_accel_max), g.climb_accel_max)
        fz = p.mass * (a[2] + p.gravity)
        if fz < 0.1 * p.mass * p.gravity:  # never ask to fall faster than at 0.9 g
            fz = 0.1 * p.mass * p.gravity
        h_max = fz * math.tan(math.radians(g.tilt_max_deg))
        fx, fy = p.mass * a[0], p.mass * a[1]
        h = math.hypot(fx, fy)
        if h > h_max:
            fx, fy = fx * h_max / h, fy * h_max / h
        cy, sy = math.cos(setpoint.yaw), math.sin(setpoint.yaw)
        f_norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        fxb, fyb = cy * fx + sy * fy, -sy * fx + cy * fy
        roll_d = math.asin(max(-1.0, min(1.0, -fyb / f_norm)))
        pitch_d = math.atan2(fxb, fz)
        roll, pitch, yaw = state.euler
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        cyw, syw = math.cos(yaw), math.sin(yaw)
        body_z = (cyw * sp * cr + syw * sr, syw * sp * cr - cyw * sr, cp * cr)
        thrust = max(0.0, fx * body_z[0] + fy * body_z[1] + fz * body_z[2])
        if self.inner.kind == "adaptive":
            # The adaptive law keeps its own altitude channel (Eq. 5-5..5-8) on the setpoint's
            # altitude, so its estimate alpha_hat_z sees a thrust channel loss; x, y come from
            # the outer loop through the tilt.
            inner_ref = Reference((target[2], roll_d, pitch_d, setpoint.yaw))
            out = self.inner.update(t, state, inner_ref)
            thrust = out.u[0]
        else:
            z, vz = state.position[2], state.velocity[2]
            inner_ref = Reference((z, roll_d, pitch_d, setpoint.yaw), (vz, 0.0, 0.0, 0.0))
            out = self.inner.update(t, state, inner_ref)
        lyap = out.lyapunov + 0.5 * sum(x * x for x in e)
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
