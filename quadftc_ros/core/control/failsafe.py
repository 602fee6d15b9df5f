"""The controller-side failsafe: what an autopilot does when its faults exceed what it tolerates,
or its state estimate goes stale: level the vehicle and descend at a set rate.

Not the plant's `failsafe` (hover / zero / hold_last): that one is ESC-like, what the motors do when
commands stop arriving. This one is the flight controller's decision, made from what the controller
knows: the annunciated rotor effectiveness, the measured tilt and (in the ROS node) the age of the
state. Once engaged it stays engaged (an autopilot in its landing mode does not climb back on its
own). Off in every shipped thesis scenario; the offline engine and the controller node run the same
code, so both engines agree on when it engages and what it commands.
"""

import math
from dataclasses import dataclass

from ..paramspec import check, spec
from .references import Reference

FAILSAFE_MODES = ("none", "descend", "land")


@dataclass(frozen=True)
class FailsafeSettings:
    mode: str = spec(
        "none",
        "controller-side failsafe: none; descend (level and descend at descent_rate to land_altitude); land "
        "(the same, then on the floor the motors stop: within land_band of land_altitude and slower than "
        "0.2 m/s for land_time)",
        choices=FAILSAFE_MODES,
    )
    descent_rate: float = spec(0.5, "failsafe descent rate", "m/s", 0.01, 10.0)
    descent_accel: float = spec(
        1.0, "failsafe: the descent rate is reached and left at this acceleration (no thrust step)", "m/s^2", 0.01, 50.0
    )
    land_altitude: float = spec(0.0, "failsafe: the descent stops and holds at this world z", "m", -1e4, 1e4)
    min_effectiveness: float = spec(
        0.0, "failsafe engages when a rotor's annunciated effectiveness is below this (0: never)", "", 0.0, 1.0
    )
    max_tilt_deg: float = spec(
        180.0, "failsafe engages when the measured tilt exceeds this (180: never)", "deg", 1.0, 180.0
    )
    land_band: float = spec(0.05, "failsafe land: how close to land_altitude counts as down", "m", 0.001, 10.0)
    land_time: float = spec(0.5, "failsafe land: how long it must stay down and still before disarming", "s", 0.0, 60.0)
    blind_thrust: float = spec(
        0.9,
        "failsafe with a stale state (controller node only): open-loop collective thrust, fraction of hover, "
        "zero moments",
        "",
        0.0,
        1.0,
    )

    def __post_init__(self):
        check(FailsafeSettings, vars(self), "failsafe.")

    @property
    def enabled(self):
        return self.mode != "none"


RAD_TO_DEG = 180.0 / math.pi
LAND_SPEED = 0.2  # m/s: slower than this, near the floor, the vehicle counts as still
THROUGH_FLOOR = 1.0  # m: mode land aims its descent this far below the floor (land_altitude)
NOT_DUE, EFFECTIVENESS_LOW, TILTED = 0, 1, 2  # failsafe_due's verdicts


def tilt(roll, pitch):
    """Angle between body z and world z, rad."""
    c = math.cos(roll) * math.cos(pitch)
    c = c if c < 1.0 else 1.0  # max(-1.0, min(1.0, c))
    return math.acos(c if c > -1.0 else -1.0)


def failsafe_due(least_known, min_effectiveness, max_tilt_deg, roll, pitch):
    """Whether the failsafe engages now, and why: a rotor's annunciated effectiveness (the lowest,
    ``least_known``) below its tolerance, or the measured tilt beyond its limit (180: never)."""
    if least_known < min_effectiveness:
        return EFFECTIVENESS_LOW
    if max_tilt_deg < 180.0 and tilt(roll, pitch) * RAD_TO_DEG > max_tilt_deg:
        return TILTED
    return NOT_DUE


def descent(z0, tau, rate, accel, land):
    """(z, dz/dt, d2z/dt2) of the descent tau s after engaging at z0: accelerate at ``accel``,
    descend at ``rate``, brake to ``land``; a hold where z0 is already at or below it. Plain
    arithmetic, so the batch engine's compiled loop runs this very function."""
    d = z0 - land
    if d <= 0.0:
        return z0, 0.0, 0.0  # already below: hold
    v = min(rate, math.sqrt(accel * d))  # a short descent never reaches the full rate
    t_acc = v / accel
    t_end = 2.0 * t_acc + (d - v * t_acc) / v
    if tau >= t_end:
        return land, 0.0, 0.0
    if tau < t_acc:
        fall, vel, acc = 0.5 * accel * tau * tau, accel * tau, accel
    elif tau < t_end - t_acc:
        fall, vel, acc = 0.5 * v * t_acc + v * (tau - t_acc), v, 0.0
    else:
        left = t_end - tau
        fall, vel, acc = d - 0.5 * accel * left * left, accel * left, -accel
    return z0 - fall, -vel, -acc


class Failsafe:
    """Decides when to engage and gives the descent reference: z from where it engaged down to
    ``land_altitude`` at ``descent_rate``, roll and pitch zero, yaw held."""

    def __init__(self, settings: FailsafeSettings):
        self.settings = settings
        self.engaged_at = None  # s, sim time
        self.reason = None
        self._z0 = self._yaw0 = 0.0

    @property
    def engaged(self):
        return self.engaged_at is not None

    def check(self, t, state, known=None):
        """Engage on a fault beyond tolerance; returns the reason when it engages on this call."""
        s = self.settings
        if not s.enabled or self.engaged:
            return None
        roll, pitch = state.values[6], state.values[7]
        why = failsafe_due(1.0 if known is None else min(known), s.min_effectiveness, s.max_tilt_deg, roll, pitch)
        if why == EFFECTIVENESS_LOW:
            i = min(range(len(known)), key=known.__getitem__)
            return self.engage(
                t, state, f"rotor {i + 1} effectiveness {known[i]:g} below min_effectiveness {s.min_effectiveness:g}"
            )
        if why == TILTED:
            return self.engage(t, state, f"tilt {tilt(roll, pitch) * RAD_TO_DEG:.1f} deg above {s.max_tilt_deg:g} deg")
        return None

    def engage(self, t, state, reason):
        if self.engaged:
            return None
        self.engaged_at, self.reason = t, reason
        self._z0, self._yaw0 = state.position[2], state.euler[2]
        return reason

    def reference(self, t):
        """A trapezoidal descent (accelerate, descend at the rate, brake) from where it engaged; in
        mode land aimed THROUGH_FLOOR below land_altitude, so that it meets the floor at the rate."""
        s = self.settings
        bottom = s.land_altitude - THROUGH_FLOOR if s.mode == "land" else s.land_altitude
        z, dz, ddz = descent(self._z0, t - self.engaged_at, s.descent_rate, s.descent_accel, bottom)
        return Reference((z, 0.0, 0.0, self._yaw0), (dz, 0.0, 0.0, 0.0), (ddz, 0.0, 0.0, 0.0))

    def describe(self):
        return None if not self.engaged else {"engaged_at": self.engaged_at, "reason": self.reason}

    def hold_setpoint(self, t, origin, setpoint):
        """The descent as a position setpoint relative to ``origin`` (mode land, and the spin
        recovery): x, y and yaw of ``setpoint`` held, z and its rate from the descent."""
        from .position import Setpoint

        ref = self.reference(t)
        p = setpoint.position
        return Setpoint(
            (p[0], p[1], ref.value[0] - origin[2]), setpoint.yaw, (0.0, 0.0, ref.rate[0]), (0.0, 0.0, ref.accel[0])
        )


class Landing:
    """Land detection (failsafe mode land): down and still for land_time, then disarmed for good."""

    def __init__(self, settings: FailsafeSettings):
        self.settings = settings
        self.landed_at = None
        self._since = None

    def update(self, t, state):
        """Whether the motors are to stop from this step on."""
        if self.landed_at is not None:
            return True
        s = self.settings
        v = state.values
        down = v[2] <= s.land_altitude + s.land_band and abs(v[5]) < LAND_SPEED
        self._since = (self._since if self._since is not None else t) if down else None
        if down and t - self._since >= s.land_time:
            self.landed_at = t
        return self.landed_at is not None


def disarmed(n, reference):
    """The control decision of disarmed motors: no thrust, no moment (n rotors); ``reference``:
    what the trace shows as tracked."""
    from .allocation import Allocation
    from .base import new_output

    zero = (0.0, 0.0, 0.0, 0.0)
    return new_output(zero, 0.0, None, reference), Allocation((0.0,) * n, zero, (False,) * n, zero, 0.0)


class FailsafeStep:
    """A control step (engine.ControlStep) with the failsafe in front: once engaged, the attitude
    law (the position loop's inner law, if any) tracks the descent reference directly; in mode
    land under position control the position loop flies the descent over the setpoint's x, y,
    and once landed the motors stop."""

    def __init__(self, step, settings: FailsafeSettings):
        self.step = step
        self.failsafe = Failsafe(settings)
        self.landing = Landing(settings) if settings.mode == "land" else None
        self.inner = getattr(step.controller, "inner", step.controller)
        self.allocator = step.allocator

    @property
    def controller(self):
        return self.step.controller

    def __call__(self, t, state, reference, known=None):
        fs = self.failsafe
        fs.check(t, state, known)
        if not fs.engaged:
            return self.step(t, state, reference, known)
        if self.landing is not None:
            if self.landing.update(t, state):
                return disarmed(self.allocator.geometry.count, (math.nan, math.nan, *fs.reference(t).value))
            origin = getattr(self.step.controller, "origin", None)
            if origin is not None:  # mode land under position control: the position loop lands it where it is
                return self.step(t, state, fs.hold_setpoint(t, origin, reference), known)
        ref = fs.reference(t)
        out, alloc = self.step(t, state, ref, known, controller=self.inner)
        return type(out)(out.u, out.lyapunov, out.estimates, (math.nan, math.nan, *ref.value)), alloc

    def blind(self, hover_thrust):
        """The stale-state command: collective thrust blind_thrust x hover, zero moments."""
        return self.allocator.allocate((self.failsafe.settings.blind_thrust * hover_thrust, 0.0, 0.0, 0.0))
