"""Recovery after the complete loss of a quadrotor's rotor: give up yaw, spin, hold position.

A quadrotor that lost a rotor cannot hold a zero-moment hover: the rotor opposite the lost one
leaves an unbalanced roll/pitch moment, and the remaining rotors' reaction torque a yaw moment.
Mueller and D'Andrea (ICRA 2014; IJRR 2016, "relaxed hover solutions") show it can still hold
position by giving up yaw: the body spins about a primary axis fixed in it, and the direction of
that axis, steered by the rotors' moments, points the mean thrust. This module is such a
controller, in their spirit and in our own formulation:

* Relaxed hover: the lost rotor's diagonal partner is idled (their rho = 0), the other diagonal
  pair carries the weight (each m g / 2), the primary axis is body z. One lost rotor and two
  opposing ones are then the same case. The pair's reaction torque spins the body up until the
  aerodynamic yaw damping balances it (the vehicle's kd6; with none there is no steady spin).
* Inner loop: about the spin rate r the body rates p, q are coupled by the gyroscopic term
  (Jz - Jx) r, which makes the pair's one moment axis control both tilt axes. Linearised, with
  h = (h1, h2) the x and y components in body axes of the unit vector the thrust should point
  along, and the pair's thrust difference delta lagging its command by the motors' time constant:

      dp/dt = -(kd4 p + (Jz - Jy) q r) / Jx + bx delta      dh1/dt = r h2 - q
      dq/dt = -(kd5 q + (Jx - Jz) p r) / Jy + by delta      dh2/dt = p - r h1
      d delta/dt = (delta_cmd - delta) / tau

  Why the damping matters: with Jz = Jx + Jy (a flat vehicle, the thesis' and the flight
  vehicle's inertia to 0.3%) the nutation and the tilt's apparent turn share one frequency, r,
  and one moment axis cannot move both; the rate damping kd4, kd5 of the rotors' drag (rotorpy's
  inflow coefficient k_z is about twice its drag coefficient k_d, so about the yaw damping) is
  what separates them. The design assumes rate_damping for kd4 and kd5.
  A discrete LQR (the control period; core/control/lqr.py) gives delta_cmd = -K x;
  K is scheduled on the measured spin rate (computed on a grid at set-up, interpolated). Below
  spin_min the pair cannot yet steer both axes (at r = 0 one axis is uncontrollable): the gains
  of spin_min hold.
* The partner's brake: below spin_min the pair cannot reach one tilt axis at all, and a body
  already turning about it (an upset the fault lands on) would turn over before the spin builds.
  The idled partner pushes about that axis, one way only; while the spin is below spin_min it
  brakes such a turn when it can (the turn against its push, decaying at partner_brake) and never
  starts one, so it cannot leave a turn that nothing can stop. Past spin_min it is idled for good.
* Outer loop: a PID on position gives the wanted force F = m (a + g e_z) within a tilt limit;
  the thrust direction is F / |F| and the pair's collective thrust F . z_body.

The set-up (the relaxed hover, the schedule) is plain Python at construction; the step is plain
arithmetic over floats. Engaged when a rotor's known effectiveness falls below min_effectiveness
(annunciated, from the detector, or from /quadftc/rotor_health); it stays engaged.
"""

import math
from dataclasses import dataclass

from ..paramspec import check, spec
from ..vehicle.frames import body_rates_from_euler_rates, rotation_body_to_world
from .allocation import Allocation
from .base import new_output
from .failsafe import FailsafeStep, disarmed
from .lqr import discretise, dlqr, eye

RECOVERY_MODES = ("none", "spin")
GRID = 32  # spin rates in the gain schedule


@dataclass(frozen=True)
class RecoverySettings:
    """The scenario's 'controller.recovery' section."""

    mode: str = spec(
        "none",
        "recovery after a complete rotor loss: none, or spin (give up yaw, hold position)",
        choices=RECOVERY_MODES,
    )
    min_effectiveness: float = spec(0.1, "a rotor whose known effectiveness is below this counts as lost", "", 0.0, 1.0)
    kp: float = spec(2.0, "recovery position gain", "1/s^2", 0.0, 1e3)
    kd: float = spec(2.5, "recovery velocity gain", "1/s", 0.0, 1e3)
    ki: float = spec(0.3, "recovery integral gain on the position error", "1/s^3", 0.0, 1e3)
    i_max: float = spec(1.0, "bound of the recovery's integrated position error, per axis", "m s", 0.0, 1e3)
    tilt_max_deg: float = spec(20.0, "largest tilt of the recovery's wanted thrust from vertical", "deg", 1.0, 60.0)
    q_rate: float = spec(1.0, "LQR weight of the body rates p, q", "1/(rad/s)^2", 1e-6, 1e6)
    q_tilt: float = spec(1000.0, "LQR weight of the thrust-direction error h1, h2", "", 1e-6, 1e6)
    r_delta: float = spec(10.0, "LQR weight of the pair's thrust difference", "1/N^2", 1e-6, 1e6)
    spin_min: float = spec(1.5, "the gain schedule's lowest spin rate (below it its gains hold)", "rad/s", 0.1, 100.0)
    spin_max: float = spec(80.0, "the gain schedule's highest spin rate", "rad/s", 1.0, 1000.0)
    partner_brake: float = spec(
        15.0,
        "while the spin is below spin_min (once past it, for good) the lost rotor's diagonal partner brakes the "
        "body's turn about the axis the pair cannot yet reach, at this rate of decay (it pushes one way only); "
        "0: idled from the start",
        "1/s",
        0.0,
        1e3,
    )
    rate_damping: float = spec(
        0.01,
        "the roll and pitch rate damping the design assumes (the vehicle's kd4, kd5 where known); with none, a "
        "flat vehicle (Jz = Jx + Jy) flying on one diagonal pair is all but uncontrollable",
        "N m s/rad",
        0.0,
        10.0,
    )

    def __post_init__(self):
        check(RecoverySettings, vars(self), "controller.recovery.")
        if not self.spin_min < self.spin_max:
            from ..errors import ParameterError

            raise ParameterError(
                f"controller.recovery.spin_min ({self.spin_min}) must be below spin_max ({self.spin_max})"
            )

    @property
    def enabled(self):
        return self.mode != "none"


# --- the relaxed hover and the schedule ----------------------------------------------------------


def flying_pair(geometry, known, min_effectiveness):
    """For a quadrotor with lost rotors (known effectiveness below ``min_effectiveness``): the
    diagonal pair (i, j) that flies on, or None when no diagonal pair is left whole or nothing is
    lost."""
    if geometry.count != 4:
        return None
    lost = [i for i in range(4) if known[i] < min_effectiveness]
    if not lost or len(lost) > 2:
        return None
    pos = [r.position for r in geometry.rotors]
    for i in range(4):
        for j in range(i + 1, 4):
            opposite = all(abs(pos[i][k] + pos[j][k]) <= 1e-9 * (1.0 + abs(pos[i][k])) for k in range(2))
            if opposite and i not in lost and j not in lost:
                return i, j
    return None


def spin_model(vehicle, geometry, pair, tau, r, damping):
    """The linearised inner loop (module docstring) at spin rate r: (A, B) with the state
    (p, q, h1, h2[, delta]) (delta only with a motor lag tau > 0) and the input delta_cmd;
    ``damping``: the roll and pitch rate damping kd4 = kd5 assumed."""
    jx, jy, jz = vehicle.inertia
    kd = (0.0, 0.0, 0.0, damping, damping)
    i, j = pair
    sx, sy = geometry.scales[0], geometry.scales[1]
    bx = sx * (geometry.unit[1][i] - geometry.unit[1][j]) / jx  # roll acceleration per N of delta
    by = sy * (geometry.unit[2][i] - geometry.unit[2][j]) / jy
    a = [
        [-kd[3] / jx, -(jz - jy) * r / jx, 0.0, 0.0],
        [-(jx - jz) * r / jy, -kd[4] / jy, 0.0, 0.0],
        [0.0, -1.0, 0.0, r],
        [1.0, 0.0, -r, 0.0],
    ]
    if tau <= 0.0:
        return a, [[bx], [by], [0.0], [0.0]]
    for k, row in enumerate(a):
        row.append((bx, by, 0.0, 0.0)[k])
    a.append([0.0, 0.0, 0.0, 0.0, -1.0 / tau])
    return a, [[0.0], [0.0], [0.0], [0.0], [1.0 / tau]]


def spin_schedule(vehicle, geometry, pair, tau, dt, settings, sign):
    """The gain schedule: spin rates (signed as the pair spins the body, ``sign``) on a geometric
    grid from spin_min to spin_max, and per rate the gain row K and the Riccati matrix X."""
    s = settings
    rates = [s.spin_min * (s.spin_max / s.spin_min) ** (k / (GRID - 1)) for k in range(GRID)]
    n = 5 if tau > 0.0 else 4
    q = eye(n)
    for k, w in enumerate((s.q_rate, s.q_rate, s.q_tilt, s.q_tilt, 0.0)[:n]):
        q[k][k] = w
    gains, riccati = [], []
    for rate in rates:
        a, b = discretise(*spin_model(vehicle, geometry, pair, tau, sign * rate, s.rate_damping), dt)
        k, x = dlqr(a, b, q, [[s.r_delta]])
        gains.append(tuple(k[0]))
        riccati.append(tuple(tuple(row) for row in x))
    return tuple(rates), tuple(gains), tuple(riccati)


def scheduled(rates, gains, r_abs):
    """The gain row at |spin rate| r_abs: linear between grid rates, the end rows beyond them."""
    if r_abs <= rates[0]:
        return gains[0]
    if r_abs >= rates[-1]:
        return gains[-1]
    lo, hi = 0, len(rates) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if rates[mid] <= r_abs:
            lo = mid
        else:
            hi = mid
    w = (r_abs - rates[lo]) / (rates[hi] - rates[lo])
    a, b = gains[lo], gains[hi]
    return tuple(x + w * (y - x) for x, y in zip(a, b))


def spin_command(m, target, velocity_ref, integral, gains_row, delta_hat, c):
    """One recovery step's arithmetic: (collective thrust N, delta_cmd N, h1, h2, p, q, and the
    wanted roll and pitch rad) for the
    measured state m (12 values, Euler rates), the target position and velocity, the position
    integral, the scheduled gain row and the lag estimate delta_hat. ``c``: (mass, g, kp, kd, ki,
    tan(tilt_max))."""
    mass, g, kp, kd, ki, tan_tilt = c
    ax = kp * (target[0] - m[0]) + kd * (velocity_ref[0] - m[3]) + ki * integral[0]
    ay = kp * (target[1] - m[1]) + kd * (velocity_ref[1] - m[4]) + ki * integral[1]
    az = kp * (target[2] - m[2]) + kd * (velocity_ref[2] - m[5]) + ki * integral[2]
    fz = mass * (az + g)
    fz = fz if fz > 0.2 * mass * g else 0.2 * mass * g
    fx, fy = mass * ax, mass * ay
    h = math.sqrt(fx * fx + fy * fy)
    if h > fz * tan_tilt:
        fx, fy = fx * fz * tan_tilt / h, fy * fz * tan_tilt / h
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    r = rotation_body_to_world(m[6], m[7], m[8])
    # the wanted thrust direction in body axes, and the thrust along the body z axis
    n1 = (r[0][0] * fx + r[1][0] * fy + r[2][0] * fz) / norm
    n2 = (r[0][1] * fx + r[1][1] * fy + r[2][1] * fz) / norm
    thrust = r[0][2] * fx + r[1][2] * fy + r[2][2] * fz
    p, q, _ = body_rates_from_euler_rates(m[6], m[7], m[9], m[10], m[11])
    x = (p, q, n1, n2, delta_hat)
    delta = 0.0
    for k in range(len(gains_row)):
        delta -= gains_row[k] * x[k]
    # what is tracked, as the position loop reports it: the wanted tilt about the measured heading
    cy, sy = math.cos(m[8]), math.sin(m[8])
    s = -(-sy * fx + cy * fy) / norm
    roll_d = math.asin(max(-1.0, min(1.0, s)))
    pitch_d = math.atan2(cy * fx + sy * fy, fz)
    return (thrust if thrust > 0.0 else 0.0), delta, n1, n2, p, q, roll_d, pitch_d


class SpinRecovery:
    """The recovery controller for one vehicle (nominal parameters), geometry and control period;
    ``engage(pair, origin, partner, delivered)`` picks the flying pair (and the lost rotor's partner,
    whole, to brake while the spin builds up) and builds the schedule."""

    def __init__(self, vehicle, geometry, dt, settings: RecoverySettings):
        self.vehicle, self.geometry, self.dt, self.settings = vehicle, geometry, dt, settings
        self.tau = geometry.rotors[0].time_constant if geometry.lagged else 0.0
        self.lo, self.hi = geometry.thrust_limits()
        self.pair = None
        self.partner = None
        self._schedule = None

    def engage(self, pair, origin, partner=None, delivered=None):
        """``partner``: the whole rotor idled with the lost one (None: none whole); ``delivered``:
        the rotors' thrusts now, where the lagged thrust difference starts from."""
        i, j = pair
        self.pair, self.origin = pair, origin
        # the pair spins the body the way its reaction torque turns it
        sign = 1.0 if self.geometry.unit[3][i] > 0.0 else -1.0
        self.sign = sign
        self._schedule = spin_schedule(self.vehicle, self.geometry, pair, self.tau, self.dt, self.settings, sign)
        self._integral = [0.0, 0.0, 0.0]
        self._delta_hat = 0.0 if delivered is None else 0.5 * (delivered[i] - delivered[j])
        self.partner = partner if self.settings.partner_brake > 0.0 else None
        if self.partner is not None:
            # the roll and pitch acceleration per N of the partner's thrust: the one way it turns the body
            g, (jx, jy, _) = self.geometry, self.vehicle.inertia
            b = (g.scales[0] * g.unit[1][partner] / jx, g.scales[1] * g.unit[2][partner] / jy)
            self._partner_axis = b
            self._partner_b2 = b[0] * b[0] + b[1] * b[1]
        self._lag = 1.0 - math.exp(-self.dt / self.tau) if self.tau > 0.0 else 1.0
        s = self.settings
        self._c = (self.vehicle.mass, self.vehicle.gravity, s.kp, s.kd, s.ki, math.tan(math.radians(s.tilt_max_deg)))

    def update(self, t, state, setpoint):
        """(ControlOutput, Allocation) for this step: the pair's thrusts, the others at 0."""
        m = state.values
        o, sp = self.origin, setpoint.position
        target = (o[0] + sp[0], o[1] + sp[1], o[2] + sp[2])
        rates, gains, _ = self._schedule  # (the Riccati matrices are not needed per step)
        r_body = body_rates_from_euler_rates(m[6], m[7], m[9], m[10], m[11])[2]
        r_abs = r_body * self.sign
        row = scheduled(rates, gains, r_abs if r_abs > 0.0 else 0.0)
        if self.tau <= 0.0:
            row = row[:4]
        thrust, delta, h1, h2, p, q, roll_d, pitch_d = spin_command(
            m, target, setpoint.velocity, self._integral, row, self._delta_hat, self._c
        )
        i, j = self.pair
        k, fp = self.partner, 0.0
        if k is not None and r_abs >= self.settings.spin_min:
            k = self.partner = None  # the spin has built up: the pair steers both axes from now on
        if k is not None:
            # braking only: while the body turns against the partner's push, the push slows that turn
            # at partner_brake; it never starts a turn, so it never leaves one that nothing can stop
            b = self._partner_axis
            w = p * b[0] + q * b[1]  # the turn's rate along the push, times |b|
            if w < 0.0:
                fp = min(-self.settings.partner_brake * w / self._partner_b2, self.hi[k])
        lo, hi = max(self.lo[i], self.lo[j]), min(self.hi[i], self.hi[j])
        half = 0.5 * (thrust - fp)
        span = 0.5 * (hi - lo)
        delta = max(-span, min(span, delta))  # the tilt comes first: the collective gives way
        half = max(lo + abs(delta), min(hi - abs(delta), half))
        f = [0.0] * self.geometry.count
        f[i], f[j] = half + delta, half - delta
        if k is not None:
            f[k] = fp
        self._delta_hat += self._lag * (delta - self._delta_hat)
        ki, i_max = self.settings.ki, self.settings.i_max
        if ki > 0.0:
            for k in range(3):
                v = self._integral[k] + (target[k] - m[k]) * self.dt
                self._integral[k] = max(-i_max, min(i_max, v))
        geo = self.geometry
        achieved = geo.virtual(f)
        flying = (i, j) if k is None else (i, j, k)
        saturated = tuple(c in flying and (f[c] <= self.lo[c] + 1e-9 or f[c] >= self.hi[c] - 1e-9) for c in range(4))
        e = (target[0] - m[0], target[1] - m[1], target[2] - m[2])
        lyap = 0.5 * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) + 0.5 * (p * p + q * q + h1 * h1 + h2 * h2)
        # the yaw is given up: its reference is where the body points now
        out = new_output(achieved, lyap, None, (*target, roll_d, pitch_d, m[8]))
        alloc = Allocation(tuple(f), achieved, saturated, (0.0, 0.0, 0.0, 0.0), 0.0)
        return out, alloc


class RecoveryStep:
    """A control step (ControlStep or FailsafeStep) with the spin recovery behind it: once a rotor
    is known lost and a diagonal pair is whole, the recovery flies the vehicle (position mode)."""

    def __init__(self, step, settings: RecoverySettings, vehicle, dt):
        self.step = step
        self.settings = settings
        self.recovery = SpinRecovery(vehicle, vehicle.geometry, dt, settings)
        self.allocator = step.allocator
        self.engaged_at = None
        self.reason = None
        if hasattr(step, "failsafe"):
            self.failsafe = step.failsafe
        # the rotors' delivered thrusts as the commands and the motor lag make them (from rest, as
        # the plant's), so the recovery's lagged state starts where the rotors are
        tau = self.recovery.tau
        self._lag = 1.0 - math.exp(-dt / tau) if tau > 0.0 else 1.0
        self._delivered = [0.0] * vehicle.geometry.count

    @property
    def controller(self):
        return self.step.controller

    @property
    def engaged(self):
        return self.engaged_at is not None

    def __call__(self, t, state, reference, known=None):
        if not self.engaged and known is not None:
            pair = flying_pair(self.recovery.geometry, known, self.settings.min_effectiveness)
            if pair is not None:
                origin = getattr(self.step.controller, "origin", None) or state.values[0:3]
                lost = [k for k in range(len(known)) if known[k] < self.settings.min_effectiveness]
                rest = [k for k in range(len(known)) if k not in lost and k not in pair]
                self.recovery.engage(pair, origin, rest[0] if len(rest) == 1 else None, self._delivered)
                self.engaged_at = t
                self.reason = (
                    f"rotor(s) {[k + 1 for k in lost]} lost: spinning on rotors {pair[0] + 1} and {pair[1] + 1}"
                )
                if self.recovery.partner is not None:
                    self.reason += f" (rotor {rest[0] + 1} brakes until the spin builds up)"
        if not self.engaged:
            out = self.step(t, state, reference, known)
            self._delivered = [x + self._lag * (c - x) for x, c in zip(self._delivered, out[1].thrust)]
            return out
        fs_step = self.step if isinstance(self.step, FailsafeStep) else None
        if fs_step is not None:  # the failsafe still decides; engaged, the recovery flies its descent
            fs = fs_step.failsafe
            fs.check(t, state, known)
            if fs.engaged:
                if fs_step.landing is not None and fs_step.landing.update(t, state):
                    return disarmed(self.recovery.geometry.count, (math.nan, math.nan, *fs.reference(t).value))
                reference = fs.hold_setpoint(t, self.recovery.origin, reference)
        return self.recovery.update(t, state, reference)

    def describe(self):
        return None if not self.engaged else {"engaged_at": self.engaged_at, "reason": self.reason, "mode": "spin"}

    def blind(self, hover_thrust):
        return self.step.blind(hover_thrust)


def engagements(step):
    """What the trial JSON says of the control step's modes: {'failsafe': ..., 'recovery': ...}
    for those configured, each None when not engaged, else its engagement (time, reason, mode;
    the failsafe's landing time in mode land, None while flying)."""
    out = {}
    fs_step = next((s for s in (step, getattr(step, "step", None)) if isinstance(s, FailsafeStep)), None)
    if fs_step is not None:
        d = fs_step.failsafe.describe()
        if d is not None:
            d = {**d, "mode": fs_step.failsafe.settings.mode}
            if fs_step.landing is not None:
                d["landed_at"] = fs_step.landing.landed_at
        out["failsafe"] = d
    if isinstance(step, RecoveryStep):
        out["recovery"] = step.describe()
    return out
