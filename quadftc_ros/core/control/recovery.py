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


def diagonal_pairs(geometry):
    """A quadrotor's diagonal pairs (i, j), i < j, in the order flying_pair tries them (none for
    other frames)."""
    if geometry.count != 4:
        return ()
    pos = [r.position for r in geometry.rotors]
    return tuple(
        (i, j)
        for i in range(4)
        for j in range(i + 1, 4)
        if all(abs(pos[i][k] + pos[j][k]) <= 1e-9 * (1.0 + abs(pos[i][k])) for k in range(2))
    )


def pair_of(known, min_effectiveness, pairs):
    """A step function: the index in ``pairs`` (diagonal_pairs) of the pair that flies on when
    rotors are lost (known effectiveness below ``min_effectiveness``), -1 when none is left whole
    or nothing (or more than two) is lost."""
    lost = 0
    for i in range(len(known)):
        if known[i] < min_effectiveness:
            lost += 1
    if lost == 0 or lost > 2:
        return -1
    for q in range(len(pairs)):
        if not known[pairs[q][0]] < min_effectiveness and not known[pairs[q][1]] < min_effectiveness:
            return q
    return -1


def partner_of(known, min_effectiveness, i, j):
    """A step function: the one whole rotor outside the flying pair (i, j), the lost rotor's
    diagonal partner, or -1 (two opposing rotors lost)."""
    found, count = -1, 0
    for k in range(len(known)):
        if k != i and k != j and not known[k] < min_effectiveness:
            found, count = k, count + 1
    return found if count == 1 else -1


def engagement(known, min_effectiveness, pairs, brake, axes, delivered):
    """A step function: what the recovery engages with when rotors are known lost (RecoveryStep
    and the batch's loops run it): (the index in ``pairs`` of the flying pair, -1: it does not
    engage; the braking partner, -1: none; its partner_axis from ``axes``; the lagged thrust
    difference of the pair, from the rotors' thrusts ``delivered``; the lost rotors as bits).
    ``brake``: partner_brake (0: no partner brakes)."""
    q = pair_of(known, min_effectiveness, pairs)
    if q < 0:
        return -1, -1, (0.0, 0.0, 1.0), 0.0, 0
    i, j = pairs[q][0], pairs[q][1]
    partner = partner_of(known, min_effectiveness, i, j) if brake > 0.0 else -1
    axis = (0.0, 0.0, 1.0)
    if partner >= 0:
        axis = (axes[partner][0], axes[partner][1], axes[partner][2])
    lost = 0
    for k in range(len(known)):
        if known[k] < min_effectiveness:
            lost += 1 << k
    return q, partner, axis, 0.5 * (delivered[i] - delivered[j]), lost


def flying_pair(geometry, known, min_effectiveness):
    """For a quadrotor with lost rotors (known effectiveness below ``min_effectiveness``): the
    diagonal pair (i, j) that flies on, or None when no diagonal pair is left whole or nothing is
    lost."""
    pairs = diagonal_pairs(geometry)
    q = pair_of(known, min_effectiveness, pairs)
    return None if q < 0 else pairs[q]


def engagement_reason(lost, pair, partner):
    """What the trial JSON says of an engagement: the lost rotors (indices), the pair, the
    braking partner (-1 or None: none)."""
    out = f"rotor(s) {[k + 1 for k in lost]} lost: spinning on rotors {pair[0] + 1} and {pair[1] + 1}"
    if partner is not None and partner >= 0:
        out += f" (rotor {partner + 1} brakes until the spin builds up)"
    return out


def motor_tau(geometry):
    """The motor time constant the design assumes (the first rotor's; 0: no lag)."""
    return geometry.rotors[0].time_constant if geometry.lagged else 0.0


def lag_factor(dt, tau):
    """The motor lag's step factor: a first-order lag of time constant tau over dt (1: none)."""
    return 1.0 - math.exp(-dt / tau) if tau > 0.0 else 1.0


def pair_sign(geometry, pair):
    """Which way the pair's reaction torque spins the body (+1: positive yaw rate)."""
    return 1.0 if geometry.unit[3][pair[0]] > 0.0 else -1.0


def partner_axis(geometry, inertia, k):
    """(bx, by, bx^2 + by^2): the roll and pitch acceleration per N of rotor k's thrust, the one
    way it turns the body."""
    jx, jy, _ = inertia
    b0, b1 = geometry.scales[0] * geometry.unit[1][k] / jx, geometry.scales[1] * geometry.unit[2][k] / jy
    return b0, b1, b0 * b0 + b1 * b1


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


def schedule_at(rates, r_abs):
    """Where |spin rate| r_abs falls on the schedule's grid: (lo, hi, w), the gain row
    gains[lo] + w (gains[hi] - gains[lo]) (lo == hi: gains[lo] itself, at and beyond the ends)."""
    last = len(rates) - 1
    if r_abs <= rates[0]:
        return 0, 0, 0.0
    if r_abs >= rates[last]:
        return last, last, 0.0
    lo, hi = 0, last
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if rates[mid] <= r_abs:
            lo = mid
        else:
            hi = mid
    return lo, hi, (r_abs - rates[lo]) / (rates[hi] - rates[lo])


def spin_command(m, target, velocity_ref, integral, gains, ng, at, delta_hat, c):
    """One recovery step's arithmetic: (collective thrust N, delta_cmd N, h1, h2, p, q, and the
    wanted roll and pitch rad) for the measured state m (12 values, Euler rates), the target
    position and velocity, the position integral, the schedule's gain rows ``gains`` (the first
    ``ng`` gains of each) at ``at`` (schedule_at) and the lag estimate delta_hat. ``c``: (mass, g,
    kp, kd, ki, tan(tilt_max))."""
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
    lo, hi, w = at
    a, b = gains[lo], gains[hi]
    delta = 0.0
    for k in range(ng):
        gain = a[k] if lo == hi else a[k] + w * (b[k] - a[k])
        delta -= gain * x[k]
    # what is tracked, as the position loop reports it: the wanted tilt about the measured heading
    cy, sy = math.cos(m[8]), math.sin(m[8])
    s = -(-sy * fx + cy * fy) / norm
    roll_d = math.asin(max(-1.0, min(1.0, s)))
    pitch_d = math.atan2(cy * fx + sy * fy, fz)
    return (thrust if thrust > 0.0 else 0.0), delta, n1, n2, p, q, roll_d, pitch_d


def spin_step(
    m, target, velocity_ref, integral, rates, gains, ng, sign, delta_hat, c, pair, partner, axis, k, lo, hi, f
):
    """The recovery's whole step (a step function: SpinRecovery.update and the batch loop run it):
    the pair's thrusts and the braking partner's into f (the other rotors at 0), the integral
    advanced in place; returns (delta_hat, partner: -1 once the spin has built up, Lyapunov value,
    wanted roll, wanted pitch). ``axis``: partner_axis of the partner; ``k``: (spin_min,
    partner_brake, dt, i_max, lag factor)."""
    spin_min, brake, dt, i_max, lag = k
    r_abs = body_rates_from_euler_rates(m[6], m[7], m[9], m[10], m[11])[2] * sign
    at = schedule_at(rates, r_abs if r_abs > 0.0 else 0.0)
    thrust, delta, h1, h2, p, q, roll_d, pitch_d = spin_command(
        m, target, velocity_ref, integral, gains, ng, at, delta_hat, c
    )
    i, j = pair
    fp = 0.0
    if partner >= 0 and r_abs >= spin_min:
        partner = -1  # the spin has built up: the pair steers both axes from now on
    if partner >= 0:
        # braking only: while the body turns against the partner's push, the push slows that turn
        # at partner_brake; it never starts a turn, so it never leaves one that nothing can stop
        w = p * axis[0] + q * axis[1]  # the turn's rate along the push, times |b|
        if w < 0.0:
            fp = min(-brake * w / axis[2], hi[partner])
    top, bottom = min(hi[i], hi[j]), max(lo[i], lo[j])
    half = 0.5 * (thrust - fp)
    span = 0.5 * (top - bottom)
    delta = max(-span, min(span, delta))  # the tilt comes first: the collective gives way
    half = max(bottom + abs(delta), min(top - abs(delta), half))
    for r in range(len(f)):
        f[r] = 0.0
    f[i] = half + delta
    f[j] = half - delta
    if partner >= 0:
        f[partner] = fp
    delta_hat += lag * (delta - delta_hat)
    if c[4] > 0.0:  # ki
        for a in range(3):
            v = integral[a] + (target[a] - m[a]) * dt
            integral[a] = max(-i_max, min(i_max, v))
    e0, e1, e2 = target[0] - m[0], target[1] - m[1], target[2] - m[2]
    lyap = 0.5 * (e0 * e0 + e1 * e1 + e2 * e2) + 0.5 * (p * p + q * q + h1 * h1 + h2 * h2)
    return delta_hat, partner, lyap, roll_d, pitch_d


class SpinRecovery:
    """The recovery controller for one vehicle (nominal parameters), geometry and control period;
    ``engage(pair, origin, partner, delivered)`` picks the flying pair (and the lost rotor's partner,
    whole, to brake while the spin builds up) and builds the schedule."""

    def __init__(self, vehicle, geometry, dt, settings: RecoverySettings):
        self.vehicle, self.geometry, self.dt, self.settings = vehicle, geometry, dt, settings
        self.tau = motor_tau(geometry)
        self.lo, self.hi = geometry.thrust_limits()
        self.pair = None
        self.partner = None
        self._schedule = None

    def engage(self, pair, origin, partner=None, delivered=None):
        """``partner``: the whole rotor idled with the lost one (None: none whole); ``delivered``:
        the rotors' thrusts now, where the lagged thrust difference starts from."""
        i, j = pair
        self.pair, self.origin = pair, origin
        self.sign = pair_sign(self.geometry, pair)  # the pair spins the body the way its reaction torque turns it
        self._schedule = spin_schedule(self.vehicle, self.geometry, pair, self.tau, self.dt, self.settings, self.sign)
        self._integral = [0.0, 0.0, 0.0]
        self._delta_hat = 0.0 if delivered is None else 0.5 * (delivered[i] - delivered[j])
        self.partner = partner if self.settings.partner_brake > 0.0 else None
        axis = None if self.partner is None else partner_axis(self.geometry, self.vehicle.inertia, partner)
        self._axis = (0.0, 0.0, 1.0) if axis is None else axis
        s = self.settings
        self._c = (self.vehicle.mass, self.vehicle.gravity, s.kp, s.kd, s.ki, math.tan(math.radians(s.tilt_max_deg)))
        self._k = (s.spin_min, s.partner_brake, self.dt, s.i_max, lag_factor(self.dt, self.tau))

    def update(self, t, state, setpoint):
        """(ControlOutput, Allocation) for this step: the pair's thrusts, the others at 0."""
        m = state.values
        o, sp = self.origin, setpoint.position
        target = (o[0] + sp[0], o[1] + sp[1], o[2] + sp[2])
        rates, gains, _ = self._schedule  # (the Riccati matrices are not needed per step)
        geo = self.geometry
        f = [0.0] * geo.count
        partner = -1 if self.partner is None else self.partner
        self._delta_hat, partner, lyap, roll_d, pitch_d = spin_step(
            m, target, setpoint.velocity, self._integral, rates, gains, len(gains[0]), self.sign,
            self._delta_hat, self._c, self.pair, partner, self._axis, self._k, self.lo, self.hi, f,
        )  # fmt: skip
        self.partner = None if partner < 0 else partner
        achieved = geo.virtual(f)
        flying = self.pair if self.partner is None else (*self.pair, self.partner)
        saturated = tuple(c in flying and (f[c] <= self.lo[c] + 1e-9 or f[c] >= self.hi[c] - 1e-9) for c in range(4))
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
        self._lag = lag_factor(dt, self.recovery.tau)
        self._delivered = [0.0] * vehicle.geometry.count
        geo = vehicle.geometry
        self._pairs = diagonal_pairs(geo)
        self._axes = [partner_axis(geo, vehicle.inertia, k) for k in range(geo.count)]

    @property
    def controller(self):
        return self.step.controller

    @property
    def engaged(self):
        return self.engaged_at is not None

    def __call__(self, t, state, reference, known=None):
        if not self.engaged and known is not None:
            s = self.settings
            q, partner, _, _, lost = engagement(
                known, s.min_effectiveness, self._pairs, s.partner_brake, self._axes, self._delivered
            )
            if q >= 0:
                pair = self._pairs[q]
                origin = getattr(self.step.controller, "origin", None) or state.values[0:3]
                self.recovery.engage(pair, origin, partner if partner >= 0 else None, self._delivered)
                self.engaged_at = t
                lost = [k for k in range(len(known)) if lost >> k & 1]
                self.reason = engagement_reason(lost, pair, self.recovery.partner)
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
