"""The fault state: the true actuator and parameter condition of the plant at one instant.

Two fault models, both from the thesis, both applied in the plant only:

* rotor effectiveness b_i in (0, 1] (Ch. 4): rotor i delivers b_i times the thrust it is
  commanded, F_i = b_i * F_cmd_i, so U_A = P_A(b) P_A^-1 U.
* channel effectiveness b*_j in (0, 1] (Ch. 5, Eq. 5-1): the virtual control actually applied
  is U_c = B* U. In the plant this is realised on the rotor commands as
  F = B_u^+ B* B_u F_cmd (for the thesis' '+' frame P_A^-1 B* P_A F_cmd), before rotor
  effectiveness; with more than four rotors the part of F_cmd that makes no wrench is kept.

Parameter uncertainty scales the plant's mass and inertias (Ch. 3 and 5); the controller keeps
its nominal values. Beyond the thesis, a rotor can be stuck or floating (modes of the state), its
effectiveness can ramp (``FaultState.at``), and the sensor can carry faults per odometry channel.
"""

import math
from dataclasses import dataclass, replace

from ..errors import FaultError

NOMINAL4 = (1.0, 1.0, 1.0, 1.0)
# the channels a sensor fault acts on (core/faults/sensors.py): the odometry's position (world, m),
# velocity (body, m/s), ZYX angles (rad), body rates (rad/s: the gyro's under the estimator), then
# the accelerometer's specific force (body, m/s^2; read only by the estimator)
SENSOR_CHANNELS = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r", "ax", "ay", "az")
ODOMETRY_CHANNELS = 12  # the first 12: what the odometry carries
ACCEL_CHANNELS = SENSOR_CHANNELS[ODOMETRY_CHANNELS:]
SENSOR_OK, SENSOR_BIAS, SENSOR_DRIFT, SENSOR_FREEZE = 0, 1, 2, 3
SENSOR_VALUE_MAX = 1000.0  # a bias (m, m/s, rad, rad/s) or drift rate (per s) beyond this is a typo
NORMAL, STUCK, FLOAT = 0, 1, 2  # rotor modes
HELD = -1.0  # a stuck rotor's thrust: the thrust it delivered when it stuck
THRUST_MAX = 1000.0  # N; a stuck or floating thrust beyond this is a typo
SEED_MAX = 2**53 - 1  # seeds travel in float64 rows: exact up to here
SCALE_MAX = 10.0  # largest accepted mass or inertia scale factor


@dataclass(frozen=True)
class FaultState:
    """The true actuator and parameter condition of the plant at one instant.

    rotor_effectiveness    (b1..bN), one per rotor, dimensionless, each in [0, 1] (0: failed)
    channel_effectiveness  (b*1..b*4) on (u1..u4), dimensionless, each in (0, 1]
    mass_scale             plant mass / nominal mass, in (0, 10]
    inertia_scale          plant inertias / nominal inertias, in (0, 10]
    known_effectiveness    (b1..bN) as annunciated to the controller side: what an annunciated
                           rotor fault set, 1 where the faults were silent (the controller's
                           allocator redistributes over it); None: all 1
    modes                  per rotor (mode, p1, p2, p3): (NORMAL, 0, 0, 0); (STUCK, thrust N or
                           HELD, 0, 0); (FLOAT, low N, high N, seed). A stuck or floating rotor
                           ignores its command (its b_i is 0: it does not respond). None: all normal
    ramps                  per rotor (start_ns, end_ns, from_b, annunciated) or None: b_i goes
                           linearly from from_b at start to the b_i above at end (a degradation).
                           None: no ramps
    sensors                per sensor channel (SENSOR_CHANNELS: the odometry's 12, the
                           accelerometer's 3) (mode, value, start_ns): a bias of value, a drift of
                           value per second since start, or a frozen output. None: a healthy sensor
    """

    rotor_effectiveness: tuple = NOMINAL4
    channel_effectiveness: tuple = NOMINAL4
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    known_effectiveness: tuple = None
    modes: tuple = None
    ramps: tuple = None
    sensors: tuple = None

    def __post_init__(self):
        if self.known_effectiveness is None:
            object.__setattr__(self, "known_effectiveness", (1.0,) * len(self.rotor_effectiveness))
        # canonical form, so that equal conditions compare equal (a timeline lists changes only)
        if self.modes is not None and all(m[0] == NORMAL for m in self.modes):
            object.__setattr__(self, "modes", None)
        if self.ramps is not None and all(r is None for r in self.ramps):
            object.__setattr__(self, "ramps", None)
        if self.sensors is not None and all(s[0] == SENSOR_OK for s in self.sensors):
            object.__setattr__(self, "sensors", None)

    def at(self, t_ns):
        """The state in force at ``t_ns`` of this entry: ramps evaluated (a ramp's b_i is exactly
        its target from its end on), everything else as it is."""
        if self.ramps is None:
            return self
        eff = known = None
        for i, r in enumerate(self.ramps):
            if r is None or t_ns >= r[1]:
                continue
            if eff is None:
                eff, known = list(self.rotor_effectiveness), list(self.known_effectiveness)
            start, end, b0, ann = r
            eff[i] = ramp_value(eff[i], start, end, b0, t_ns)
            if ann:
                known[i] = eff[i]
        if eff is None:  # every ramp has ended
            return self
        return replace(self, rotor_effectiveness=tuple(eff), known_effectiveness=tuple(known))

    @classmethod
    def healthy(cls, n_rotors=4):
        return cls((1.0,) * n_rotors)

    @property
    def nominal(self):
        return self == FaultState.healthy(len(self.rotor_effectiveness))

    def applied_thrust(self, commanded, geometry):
        """Rotor forces (N) the plant really produces for commanded forces ``commanded``."""
        f = commanded
        c = self.channel_effectiveness
        if c != NOMINAL4:
            u = geometry.virtual(f)
            if geometry.count == 4:
                f = geometry.allocate((c[0] * u[0], c[1] * u[1], c[2] * u[2], c[3] * u[3]))
            else:  # scale the wrench, keep the null-space part of the command
                d = geometry.allocate(tuple((ci - 1.0) * ui for ci, ui in zip(c, u)))
                f = tuple(a + b for a, b in zip(f, d))
        return tuple(b * x for b, x in zip(self.rotor_effectiveness, f))

    def to_row(self):
        n = len(self.rotor_effectiveness)
        modes = self.modes or ((NORMAL, 0.0, 0.0, 0.0),) * n
        ramps = self.ramps or (None,) * n
        return [
            *self.rotor_effectiveness,
            *self.channel_effectiveness,
            self.mass_scale,
            self.inertia_scale,
            *self.known_effectiveness,
            *(float(x) for m in modes for x in m),
            *(float(x) for r in ramps for x in (r or (0, 0, 1.0, 0))),
            *(float(x) for s in (self.sensors or ((SENSOR_OK, 0.0, 0),) * len(SENSOR_CHANNELS)) for x in s),
        ]

    @classmethod
    def from_row(cls, row, n_rotors):
        """From ``to_row``'s numbers; rows of the older layouts (no modes or ramps; the odometry's
        12 sensor channels only) are read too."""
        row = [float(x) for x in row]
        n = n_rotors
        full = STATE_COLUMNS_PER_ROTOR * n + 6 + STATE_SENSOR_COLUMNS
        odometry_only = full - 3 * len(ACCEL_CHANNELS)
        if len(row) not in (2 * n + 6, odometry_only, full):
            raise FaultError(f"fault state row: expected {full} values for {n} rotors, got {len(row)}")
        modes = ramps = sensors = None
        if len(row) > 2 * n + 6:
            s = row[10 * n + 6 :] + [0.0] * (full - len(row))  # (the accelerometer's healthy in the older)
            sensors = tuple(
                (int(s[3 * c]) if s[3 * c] in (0, 1, 2, 3) else -1, s[3 * c + 1], s[3 * c + 2])
                for c in range(len(SENSOR_CHANNELS))
            )
            m = row[2 * n + 6 : 6 * n + 6]
            modes = tuple((int(m[4 * i]) if m[4 * i] in (0, 1, 2) else -1, *m[4 * i + 1 : 4 * i + 4]) for i in range(n))
            r = row[6 * n + 6 : 10 * n + 6]
            ramps = tuple(
                None
                if r[4 * i] == r[4 * i + 1] == 0
                else (int(r[4 * i]), int(r[4 * i + 1]), r[4 * i + 2], r[4 * i + 3])
                for i in range(n)
            )
            for i in range(n):  # ns as floats: whole numbers only
                if ramps[i] is not None and (ramps[i][0] != r[4 * i] or ramps[i][1] != r[4 * i + 1]):
                    raise FaultError(f"fault state: ramp {i + 1} times must be whole nanoseconds")
        state = cls(
            tuple(row[0:n]),
            tuple(row[n : n + 4]),
            row[n + 4],
            row[n + 5],
            tuple(row[n + 6 : 2 * n + 6]),
            modes,
            ramps,
            sensors,
        )
        state.check()
        return state

    def check(self):
        """FaultError unless every value is in the range a fault event can set: what arrives off
        the wire passes the same rules as a fault command."""
        groups = (
            ("rotor effectiveness", self.rotor_effectiveness, 0.0, True),
            ("annunciated effectiveness", self.known_effectiveness, 0.0, True),
            ("channel effectiveness", self.channel_effectiveness, 0.0, False),
        )
        for name, values, low, closed in groups:
            for i, v in enumerate(values):
                if not (math.isfinite(v) and (low <= v if closed else low < v) and v <= 1.0):
                    raise FaultError(f"fault state: {name} {i + 1} must be in {'[' if closed else '('}0, 1], got {v!r}")
        for name in ("mass_scale", "inertia_scale"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 < v <= SCALE_MAX):
                raise FaultError(f"fault state: {name} must be in (0, {SCALE_MAX}], got {v!r}")
        for i, (mode, p1, p2, p3) in enumerate(self.modes or ()):
            ok = {
                NORMAL: p1 == p2 == p3 == 0,
                STUCK: (p1 == HELD or 0 <= p1 <= THRUST_MAX) and p2 == p3 == 0,
                FLOAT: 0 <= p1 <= p2 <= THRUST_MAX and p3 == int(p3) and 0 <= p3 <= SEED_MAX,
            }.get(mode, False)
            if not ok:
                raise FaultError(f"fault state: rotor {i + 1} mode {(mode, p1, p2, p3)!r} is not a valid rotor mode")
        for i, r in enumerate(self.ramps or ()):
            if r is not None and not (0 <= r[0] < r[1] and 0.0 <= r[2] <= 1.0 and r[3] in (0, 1)):
                raise FaultError(f"fault state: rotor {i + 1} ramp {r!r} is not a valid degradation ramp")
        for c, (mode, value, start) in enumerate(self.sensors or ()):
            if not (
                mode in (SENSOR_OK, SENSOR_BIAS, SENSOR_DRIFT, SENSOR_FREEZE)
                and math.isfinite(value)
                and abs(value) <= SENSOR_VALUE_MAX
                and start == int(start)
                and 0 <= start < 2.0**53
            ):
                raise FaultError(
                    f"fault state: sensor channel {SENSOR_CHANNELS[c]} {(mode, value, start)!r} is not valid"
                )


STATE_COLUMNS_PER_ROTOR = 10  # b_i, k_i, mode and its 3 parameters, ramp start, end, from, annunciated
STATE_SENSOR_COLUMNS = 3 * len(SENSOR_CHANNELS)  # per sensor channel: sensor fault mode, value, start ns


def ramp_value(target, start_ns, end_ns, b0, t_ns):
    """A degradation ramp's effectiveness at t_ns (before its end): from b0 at its start, linear to
    its target at its end."""
    x = (t_ns - start_ns) / (end_ns - start_ns)
    return b0 + (target - b0) * (x if x > 0.0 else 0.0)  # max(0.0, x)


def unit_random(seed, rotor, step):
    """A number in [0, 1) from (seed, rotor, control step) alone (splitmix64): a floating rotor's
    thrust does not depend on how often, or in which engine, it was asked for."""
    mask = (1 << 64) - 1
    z = (int(seed) * 0x9E3779B97F4A7C15 + rotor * 0xBF58476D1CE4E5B9 + step * 0x94D049BB133111EB) & mask
    for _ in range(2):
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        z ^= z >> 31
    return (z >> 11) * (1.0 / (1 << 53))
