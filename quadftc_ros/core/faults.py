"""Actuator faults and parameter uncertainty as time-stamped events.

Two fault models, both from the thesis, both applied in the plant only:

* rotor effectiveness b_i in (0, 1] (Ch. 4): rotor i delivers b_i times the thrust it is
  commanded, F_i = b_i * F_cmd_i, so U_A = P_A(b) P_A^-1 U.
* channel effectiveness b*_j in (0, 1] (Ch. 5, Eq. 5-1): the virtual control actually applied
  is U_c = B* U. In the plant this is realised on the rotor commands as
  F = B_u^+ B* B_u F_cmd (for the thesis' '+' frame P_A^-1 B* P_A F_cmd), before rotor
  effectiveness; with more than four rotors the part of F_cmd that makes no wrench is kept.

Parameter uncertainty scales the plant's mass and inertias (Ch. 3 and 5); the controller keeps
its nominal values. Time is held in integer nanoseconds so that the offline engine and the ROS
graph switch faults on exactly the same control step.

Beyond the thesis (its Sec. 7.3 future work), a rotor can also be *stuck* (it keeps one thrust
whatever it is commanded), *floating* (a seeded random thrust in a range, a new value each
control step), *degrading* (its effectiveness ramps linearly to a target over a duration) or
any of loss/failure/stuck/float *intermittently* (on for duty x period, then healthy again).
Stuck and floating rotors are modes of the state; a ramp is evaluated at each step's time
(``FaultState.at``); an intermittent fault is expanded into its on and off switches when the
schedule is built, so every engine sees the same piecewise timeline.
"""

import math
import random
from bisect import bisect_right
from dataclasses import dataclass, replace

from .errors import FaultError
from .textio import TextError, load_json_or_yaml, quote

NOMINAL4 = (1.0, 1.0, 1.0, 1.0)
EVENT_TYPES = (
    "rotor_loss",
    "rotor_failure",
    "rotor_stuck",
    "rotor_float",
    "rotor_degradation",
    "intermittent",
    "sensor_bias",
    "sensor_drift",
    "sensor_freeze",
    "sensor_dropout",
    "channel_loss",
    "uncertainty",
    "clear",
)
ROTOR_KINDS = ("rotor_loss", "rotor_failure", "rotor_stuck", "rotor_float", "rotor_degradation")
INTERMITTENT_KINDS = ("rotor_loss", "rotor_failure", "rotor_stuck", "rotor_float")
RESTORE = "_restore"  # the off switch of an intermittent fault (internal: never parsed)
SENSOR_KINDS = ("sensor_bias", "sensor_drift", "sensor_freeze", "sensor_dropout")
SENSOR_RESTORE = "_sensor_restore"  # the end of a dropout (internal)
# the odometry channels a sensor fault acts on (core/sensors.py): position (world, m), velocity
# (body, m/s), ZYX angles (rad), body rates (rad/s)
SENSOR_CHANNELS = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r")
SENSOR_OK, SENSOR_BIAS, SENSOR_DRIFT, SENSOR_FREEZE = 0, 1, 2, 3
SENSOR_VALUE_MAX = 1000.0  # a bias (m, m/s, rad, rad/s) or drift rate (per s) beyond this is a typo
NORMAL, STUCK, FLOAT = 0, 1, 2  # rotor modes
HELD = -1.0  # a stuck rotor's thrust: the thrust it delivered when it stuck
THRUST_MAX = 1000.0  # N; a stuck or floating thrust beyond this is a typo
SEED_MAX = 2**53 - 1  # seeds travel in float64 rows: exact up to here
MAX_SWITCHES = 2000  # on and off switches one intermittent fault may expand into
SCALE_MAX = 10.0  # largest accepted mass or inertia scale factor
TIME_MAX = 1e6  # s; a fault time beyond this is a typo (ns of it still fit a float64 exactly)
COMMAND_MAX_BYTES = 4096  # a fault command is a few dozen bytes; refuse more before parsing


def seconds_to_ns(t):
    return int(round(float(t) * 1e9))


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
    sensors                per odometry channel (SENSOR_CHANNELS) (mode, value, start_ns): a bias of
                           value, a drift of value per second since start, or a frozen output. None:
                           a healthy sensor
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
            x = max(0.0, (t_ns - start) / (end - start))
            eff[i] = b0 + (eff[i] - b0) * x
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
            *(float(x) for s in (self.sensors or ((SENSOR_OK, 0.0, 0),) * 12) for x in s),
        ]

    @classmethod
    def from_row(cls, row, n_rotors):
        """From ``to_row``'s numbers; rows of the older layout (no modes or ramps) are read too."""
        row = [float(x) for x in row]
        n = n_rotors
        full = STATE_COLUMNS_PER_ROTOR * n + 6 + STATE_SENSOR_COLUMNS
        if len(row) not in (2 * n + 6, full):
            raise FaultError(f"fault state row: expected {full} values for {n} rotors, got {len(row)}")
        modes = ramps = sensors = None
        if len(row) > 2 * n + 6:
            s = row[10 * n + 6 :]
            sensors = tuple(
                (int(s[3 * c]) if s[3 * c] in (0, 1, 2, 3) else -1, s[3 * c + 1], s[3 * c + 2]) for c in range(12)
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
STATE_SENSOR_COLUMNS = 36  # per odometry channel: sensor fault mode, value, start ns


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


def _is_number(v):
    """A real number: a bool or the string "0.25" is not one (strict, as every input path)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _indices(value, key, where, high=4):
    if not isinstance(value, (list, tuple)) or not value:
        raise FaultError(f"{where}: '{key}' must be a non-empty list of integers 1..{high}, got {quote(value)}")
    if len(value) > high:
        raise FaultError(f"{where}: '{key}' lists {len(value)} entries; there are {high}")
    out = []
    for v in value:
        if not _is_number(v) or not math.isfinite(v) or v != int(v) or not 1 <= int(v) <= high:
            raise FaultError(f"{where}: '{key}' entries must be integers 1..{high}, got {quote(v)}")
        if int(v) in out:
            raise FaultError(f"{where}: '{key}' lists {int(v)} twice")
        out.append(int(v))
    return tuple(out)


def _scale(value, key, where):
    if not _is_number(value):
        raise FaultError(f"{where}: '{key}' must be a number in (0, {SCALE_MAX}], got {quote(value)}")
    v = float(value)
    if not math.isfinite(v) or not 0.0 < v <= SCALE_MAX:
        raise FaultError(f"{where}: '{key}' must be in (0, {SCALE_MAX}], got {quote(value)}")
    return v


def _number(value, key, where, low, high, low_open=False):
    """A finite number in [low, high] (or (low, high]), else a FaultError naming ``key``."""
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}]"
    if not _is_number(value):
        raise FaultError(f"{where}: '{key}' must be a number in {interval}, got {quote(value)}")
    v = float(value)
    if not math.isfinite(v) or not (low < v if low_open else low <= v) or not v <= high:
        raise FaultError(f"{where}: '{key}' must be in {interval}, got {quote(value)}")
    return v


def _per_target(value, key, targets, where, check, what="rotors"):
    """One value for every target, or a list with one per target, each through ``check``."""
    if isinstance(value, (list, tuple)):
        if len(value) != len(targets):
            raise FaultError(f"{where}: '{key}' has {len(value)} values for {len(targets)} {what}")
        return tuple(check(v) for v in value)
    return (check(value),) * len(targets)


_ALLOWED = {
    "rotor_loss": {"type", "time", "rotors", "effectiveness", "annunciated"},
    "rotor_failure": {"type", "time", "rotors", "annunciated"},
    "rotor_stuck": {"type", "time", "rotors", "thrust", "annunciated"},
    "rotor_float": {"type", "time", "rotors", "low", "high", "seed", "annunciated"},
    "rotor_degradation": {"type", "time", "rotors", "effectiveness", "duration", "annunciated"},
    "intermittent": {"type", "time", "fault", "period", "duty", "until", "seed"},
    "sensor_bias": {"type", "time", "channels", "value"},
    "sensor_drift": {"type", "time", "channels", "rate"},
    "sensor_freeze": {"type", "time", "channels"},
    "sensor_dropout": {"type", "time", "channels", "duration"},
    "channel_loss": {"type", "time", "channels", "effectiveness"},
    "uncertainty": {"type", "time", "mass_scale", "inertia_scale"},
    "clear": {"type", "time"},
}


@dataclass(frozen=True)
class FaultEvent:
    """One change of the fault state at time ``time_ns`` (integer nanoseconds of sim time).

    kind: rotor_loss (``targets`` are rotors 1..N), rotor_failure (effectiveness 0: the rotor
    produces nothing), rotor_stuck (``values``: thrust in N, or HELD), rotor_float (``values``:
    low thrust, ``high``, ``seed``), rotor_degradation (``values``: target effectiveness reached
    ``duration_ns`` after the event), intermittent (``inner`` switched on for ``duty`` of every
    ``period_ns`` until ``until_ns``; seeded random on/off times with ``seed``), channel_loss
    (``targets`` are channels 1..4 = thrust, roll, pitch, yaw), uncertainty
    (``mass_scale``/``inertia_scale``) or clear. ``values`` holds one value per target. An event
    sets values; it does not multiply. ``annunciated`` (rotor faults): the controller side is
    told (its allocator redistributes; a stuck or floating rotor is announced as effectiveness
    0); silent ones are seen only by the plant.
    """

    time_ns: int
    kind: str
    targets: tuple = ()
    values: tuple = ()
    mass_scale: float = None
    inertia_scale: float = None
    annunciated: bool = False
    high: tuple = ()  # rotor_float: the upper end of each range, N
    seed: int = None  # rotor_float: thrust; intermittent: random on/off times
    duration_ns: int = 0  # rotor_degradation
    inner: "FaultEvent" = None  # intermittent
    period_ns: int = 0
    duty: float = 0.0
    until_ns: int = 0

    @property
    def time(self):
        return self.time_ns * 1e-9

    @property
    def rotors(self):
        """The rotors this event touches (an intermittent fault: its inner fault's)."""
        if self.kind == "intermittent":
            return self.inner.targets
        return self.targets if self.kind in ROTOR_KINDS or self.kind == RESTORE else ()

    def apply(self, state):
        if self.kind == "clear":
            return FaultState.healthy(len(state.rotor_effectiveness))
        if self.kind == "uncertainty":
            return replace(
                state,
                mass_scale=state.mass_scale if self.mass_scale is None else self.mass_scale,
                inertia_scale=state.inertia_scale if self.inertia_scale is None else self.inertia_scale,
            )
        if self.kind in SENSOR_KINDS or self.kind == SENSOR_RESTORE:
            sensors = list(state.sensors or ((SENSOR_OK, 0.0, 0),) * len(SENSOR_CHANNELS))
            mode = {
                "sensor_bias": SENSOR_BIAS,
                "sensor_drift": SENSOR_DRIFT,
                "sensor_freeze": SENSOR_FREEZE,
                "sensor_dropout": SENSOR_FREEZE,  # nothing new arrives: the last value repeats
            }.get(self.kind, SENSOR_OK)
            for c, v in zip(self.targets, self.values):
                sensors[c] = (mode, v if mode in (SENSOR_BIAS, SENSOR_DRIFT) else 0.0, self.time_ns if mode else 0)
            return replace(state, sensors=tuple(sensors))
        if self.kind == "channel_loss":
            eff = list(state.channel_effectiveness)
            for i, v in zip(self.targets, self.values):
                eff[i - 1] = v
            return replace(state, channel_effectiveness=tuple(eff))
        n = len(state.rotor_effectiveness)
        now = state.at(self.time_ns)  # a ramp under way: its value now is where a new ramp starts
        eff, known = list(state.rotor_effectiveness), list(state.known_effectiveness)
        modes = list(state.modes or ((NORMAL, 0.0, 0.0, 0.0),) * n)
        ramps = list(state.ramps or (None,) * n)
        for j, (i, v) in enumerate(zip(self.targets, self.values)):
            k = i - 1
            mode, ramp, b = (NORMAL, 0.0, 0.0, 0.0), None, v
            if self.kind == "rotor_stuck":
                mode, b = (STUCK, v, 0.0, 0.0), 0.0
            elif self.kind == "rotor_float":
                mode, b = (FLOAT, v, self.high[j], float(self.seed)), 0.0
            elif self.kind == "rotor_degradation":
                ramp = (
                    self.time_ns,
                    self.time_ns + self.duration_ns,
                    now.rotor_effectiveness[k],
                    int(self.annunciated),
                )
            elif self.kind == RESTORE:
                b = 1.0
            eff[k], modes[k], ramps[k] = b, mode, ramp
            if self.annunciated or self.kind == RESTORE:
                known[k] = b  # an annunciated ramp's target: FaultState.at has it follow the ramp
        return replace(
            state,
            rotor_effectiveness=tuple(eff),
            known_effectiveness=tuple(known),
            modes=tuple(modes),
            ramps=tuple(ramps),
        )

    def expand(self):
        """The primitive changes this event makes: itself, a dropout's start and end, or an
        intermittent fault's switches."""
        if self.kind == "sensor_dropout":
            end = FaultEvent(self.time_ns + self.duration_ns, SENSOR_RESTORE, self.targets, (0.0,) * len(self.targets))
            return [self, end]
        if self.kind != "intermittent":
            return [self]
        out, t, on = [], self.time_ns, True
        rng = None if self.seed is None else random.Random(self.seed)
        while t < self.until_ns:
            mean = self.duty * self.period_ns if on else (1.0 - self.duty) * self.period_ns
            span = max(1, round(mean if rng is None else rng.expovariate(1.0) * mean))
            if len(out) > MAX_SWITCHES:  # refused by from_dict; never loop on a hostile period
                break
            if on:
                out.append(replace(self.inner, time_ns=t))
            else:
                out.append(FaultEvent(t, RESTORE, self.inner.targets, (1.0,) * len(self.inner.targets)))
            t, on = t + span, not on
        if not on:  # ends healthy at 'until'
            out.append(FaultEvent(self.until_ns, RESTORE, self.inner.targets, (1.0,) * len(self.inner.targets)))
        return out

    def to_dict(self):
        d = {"type": self.kind, "time": self.time}
        if self.kind in ROTOR_KINDS or self.kind == "channel_loss":
            d["rotors" if self.kind in ROTOR_KINDS else "channels"] = list(self.targets)

            def one_or_list(values):
                return list(values) if len(set(values)) > 1 else values[0]

            if self.kind in ("rotor_loss", "rotor_degradation", "channel_loss"):
                d["effectiveness"] = one_or_list(self.values)
            if self.kind == "rotor_degradation":
                d["duration"] = self.duration_ns * 1e-9
            if self.kind == "rotor_stuck" and self.values[0] != HELD:
                d["thrust"] = one_or_list(self.values)
            if self.kind == "rotor_float":
                d.update(low=one_or_list(self.values), high=one_or_list(self.high), seed=self.seed)
            if self.annunciated:
                d["annunciated"] = True
        elif self.kind == "intermittent":
            inner = self.inner.to_dict()
            del inner["time"]
            d.update(fault=inner, period=self.period_ns * 1e-9, duty=self.duty, until=self.until_ns * 1e-9)
            if self.seed is not None:
                d["seed"] = self.seed
        elif self.kind in SENSOR_KINDS:
            d["channels"] = [SENSOR_CHANNELS[c] for c in self.targets]
            if self.kind in ("sensor_bias", "sensor_drift"):
                d["value" if self.kind == "sensor_bias" else "rate"] = (
                    list(self.values) if len(set(self.values)) > 1 else self.values[0]
                )
            if self.kind == "sensor_dropout":
                d["duration"] = self.duration_ns * 1e-9
        elif self.kind == "uncertainty":
            if self.mass_scale is not None:
                d["mass_scale"] = self.mass_scale
            if self.inertia_scale is not None:
                d["inertia_scale"] = self.inertia_scale
        return d

    @classmethod
    def from_dict(cls, d, where="event", default_time=None, n_rotors=4):
        """Validate a mapping (from a scenario file or a fault command) into an event for a
        vehicle with ``n_rotors`` rotors."""
        if not isinstance(d, dict):
            raise FaultError(f"{where}: expected a mapping with a 'type', got {type(d).__name__}")
        kind = d.get("type")
        if not isinstance(kind, str) or kind not in EVENT_TYPES:
            raise FaultError(f"{where}: 'type' must be one of {', '.join(EVENT_TYPES)}, got {quote(kind)}")
        unknown = [k for k in d if k not in _ALLOWED[kind]]
        if unknown:
            shown = ", ".join(quote(k, 40) for k in unknown[:3]) + (", ..." if len(unknown) > 3 else "")
            raise FaultError(
                f"{where}: unknown key(s) for {kind}: {shown} (allowed: {', '.join(sorted(_ALLOWED[kind]))})"
            )
        if "time" in d and d["time"] is not None:
            t = d["time"]
            if not _is_number(t) or not math.isfinite(t) or not 0 <= t <= TIME_MAX:
                raise FaultError(f"{where}: 'time' must be a number of seconds in [0, {TIME_MAX:g}], got {quote(t)}")
            time_ns = seconds_to_ns(t)
        elif default_time is not None:
            time_ns = int(default_time)
        else:
            raise FaultError(f"{where}: 'time' (s) is required")
        annunciated = d.get("annunciated", False)
        if not isinstance(annunciated, bool):
            raise FaultError(f"{where}: 'annunciated' must be true or false, got {quote(annunciated)}")
        if kind == "intermittent":
            return cls._intermittent(d, where, time_ns, n_rotors)
        if kind in SENSOR_KINDS:
            return cls._sensor(kind, d, where, time_ns)
        if kind in ROTOR_KINDS and kind != "rotor_loss":
            if "rotors" not in d:
                raise FaultError(f"{where}: 'rotors' is required for {kind}")
            targets = _indices(d["rotors"], "rotors", where, n_rotors)
            n = len(targets)
            if kind == "rotor_failure":
                return cls(time_ns, kind, targets, (0.0,) * n, annunciated=annunciated)
            if kind == "rotor_stuck":
                thrust = (HELD,) * n
                if "thrust" in d:
                    thrust = _per_target(
                        d["thrust"], "thrust", targets, where, lambda v: _number(v, "thrust", where, 0, THRUST_MAX)
                    )
                return cls(time_ns, kind, targets, thrust, annunciated=annunciated)
            if kind == "rotor_float":
                for key in ("low", "high"):
                    if key not in d:
                        raise FaultError(f"{where}: '{key}' (N) is required for {kind}")
                low = _per_target(d["low"], "low", targets, where, lambda v: _number(v, "low", where, 0, THRUST_MAX))
                high = _per_target(
                    d["high"], "high", targets, where, lambda v: _number(v, "high", where, 0, THRUST_MAX)
                )
                if any(h < lo for lo, h in zip(low, high)):
                    raise FaultError(f"{where}: 'high' must be at least 'low' for every rotor")
                seed = _seed(d.get("seed", 0), where)
                return cls(time_ns, kind, targets, low, annunciated=annunciated, high=high, seed=seed)
            # rotor_degradation
            for key in ("effectiveness", "duration"):
                if key not in d:
                    raise FaultError(f"{where}: '{key}' is required for {kind}")
            target = _per_target(
                d["effectiveness"], "effectiveness", targets, where, lambda v: _number(v, "effectiveness", where, 0, 1)
            )
            duration_ns = seconds_to_ns(_number(d["duration"], "duration", where, 0, TIME_MAX, low_open=True))
            if duration_ns < 1:
                raise FaultError(f"{where}: 'duration' must be at least 1 ns, got {quote(d['duration'])}")
            return cls(time_ns, kind, targets, target, annunciated=annunciated, duration_ns=duration_ns)
        if kind in ("rotor_loss", "channel_loss"):
            key = "rotors" if kind == "rotor_loss" else "channels"
            if key not in d:
                raise FaultError(f"{where}: '{key}' is required for {kind}")
            if "effectiveness" not in d:
                raise FaultError(f"{where}: 'effectiveness' is required for {kind}")
            targets = _indices(d[key], key, where, n_rotors if kind == "rotor_loss" else 4)
            values = _per_target(
                d["effectiveness"],
                "effectiveness",
                targets,
                where,
                lambda v: _number(v, "effectiveness", where, 0, 1, low_open=True),
                what=key,
            )
            return cls(time_ns, kind, targets, values, annunciated=annunciated)
        if kind == "uncertainty":
            if "mass_scale" not in d and "inertia_scale" not in d:
                raise FaultError(f"{where}: uncertainty needs 'mass_scale' and/or 'inertia_scale'")
            ms = _scale(d["mass_scale"], "mass_scale", where) if "mass_scale" in d else None
            js = _scale(d["inertia_scale"], "inertia_scale", where) if "inertia_scale" in d else None
            return cls(time_ns, kind, mass_scale=ms, inertia_scale=js)
        return cls(time_ns, kind)

    @classmethod
    def _sensor(cls, kind, d, where, time_ns):
        names = d.get("channels")
        if not isinstance(names, (list, tuple)) or not names:
            raise FaultError(
                f"{where}: 'channels' must be a non-empty list of {', '.join(SENSOR_CHANNELS)}, got {quote(names)}"
            )
        targets = []
        for c in names:
            if not isinstance(c, str) or c not in SENSOR_CHANNELS:
                raise FaultError(
                    f"{where}: 'channels' entries must be one of {', '.join(SENSOR_CHANNELS)}, got {quote(c)}"
                )
            if SENSOR_CHANNELS.index(c) in targets:
                raise FaultError(f"{where}: 'channels' lists {c} twice")
            targets.append(SENSOR_CHANNELS.index(c))
        targets = tuple(targets)
        key = {"sensor_bias": "value", "sensor_drift": "rate"}.get(kind)
        values, duration_ns = (0.0,) * len(targets), 0
        if key:
            if key not in d:
                units = "m, m/s, rad or rad/s" + ("" if key == "value" else ", per s")
                raise FaultError(f"{where}: '{key}' is required for {kind} ({units})")
            m = SENSOR_VALUE_MAX
            values = _per_target(d[key], key, targets, where, lambda v: _number(v, key, where, -m, m))
        if kind == "sensor_dropout":
            if "duration" not in d:
                raise FaultError(f"{where}: 'duration' is required for {kind}")
            duration_ns = seconds_to_ns(_number(d["duration"], "duration", where, 0, TIME_MAX, low_open=True))
            if duration_ns < 1:
                raise FaultError(f"{where}: 'duration' must be at least 1 ns")
        return cls(time_ns, kind, targets, values, duration_ns=duration_ns)

    @classmethod
    def _intermittent(cls, d, where, time_ns, n_rotors):
        for key in ("fault", "period", "duty", "until"):
            if key not in d:
                raise FaultError(f"{where}: '{key}' is required for intermittent")
        inner = d["fault"]
        if not isinstance(inner, dict) or inner.get("type") not in INTERMITTENT_KINDS:
            got = inner.get("type") if isinstance(inner, dict) else inner
            raise FaultError(
                f"{where}: 'fault' must be a mapping whose 'type' is one of {', '.join(INTERMITTENT_KINDS)}, "
                f"got {quote(got)}"
            )
        if "time" in inner:
            raise FaultError(f"{where}.fault: no 'time' here (the intermittent fault's own 'time' starts it)")
        inner = cls.from_dict(inner, where=f"{where}.fault", default_time=time_ns, n_rotors=n_rotors)
        period_ns = seconds_to_ns(_number(d["period"], "period", where, 0, TIME_MAX, low_open=True))
        duty = _number(d["duty"], "duty", where, 0, 1, low_open=True)
        if duty >= 1.0 or period_ns < 2:
            raise FaultError(
                f"{where}: 'duty' must be in (0, 1) and 'period' at least 2 ns (else it is not intermittent)"
            )
        until_ns = seconds_to_ns(_number(d["until"], "until", where, 0, TIME_MAX))
        if until_ns <= time_ns:
            raise FaultError(f"{where}: 'until' ({until_ns * 1e-9:g} s) must be after 'time' ({time_ns * 1e-9:g} s)")
        seed = _seed(d["seed"], where) if "seed" in d else None
        if seed is None and 2 * (until_ns - time_ns) / period_ns > MAX_SWITCHES:
            raise FaultError(f"{where}: {2 * (until_ns - time_ns) / period_ns:.0f} switches; at most {MAX_SWITCHES}")
        event = cls(time_ns, "intermittent", inner=inner, period_ns=period_ns, duty=duty, until_ns=until_ns, seed=seed)
        if seed is not None and len(event.expand()) > MAX_SWITCHES:
            raise FaultError(f"{where}: the random on/off times make more than {MAX_SWITCHES} switches")
        return event


def _seed(value, where):
    if not _is_number(value) or not math.isfinite(value) or value != int(value) or not 0 <= value <= SEED_MAX:
        raise FaultError(f"{where}: 'seed' must be an integer in [0, {SEED_MAX}], got {quote(value)}")
    return int(value)


def parse_fault_command(text, now_ns, n_rotors=4):
    """Parse a run-time fault command (JSON or YAML text) into a FaultEvent.

    Without 'time' the event applies at ``now_ns``. A start time in the past is refused.
    """
    if not isinstance(text, str) or not text.strip():
        raise FaultError("fault command: empty message")
    try:
        data = load_json_or_yaml(text, COMMAND_MAX_BYTES)
    except TextError as exc:
        raise FaultError(f"fault command: {exc}") from None
    event = FaultEvent.from_dict(data, where="fault command", default_time=now_ns, n_rotors=n_rotors)
    if event.time_ns < now_ns:
        raise FaultError(
            f"fault command: start time {event.time:.6f} s is before the current sim time {now_ns * 1e-9:.6f} s"
        )
    return event


class FaultSchedule:
    """An ordered list of fault events and the timeline of fault states they define (piecewise,
    each entry's ramps evaluated at the step's time). ``len`` counts the primitive changes: an
    intermittent fault counts as its switches."""

    def __init__(self, events=(), require_order=True, n_rotors=4):
        self.n_rotors = n_rotors
        self._events = []
        last = -1
        for i, e in enumerate(events):
            if require_order and e.time_ns < last:
                raise FaultError(
                    f"events[{i}]: time {e.time} s is earlier than the event before it "
                    f"({last * 1e-9} s); events must be in time order"
                )
            if e.rotors and max(e.rotors) > n_rotors:
                raise FaultError(
                    f"events[{i}]: rotor {max(e.rotors)} does not exist (the vehicle has {n_rotors} rotors)"
                )
            last = e.time_ns
            self._events.append(e)
        self._rebuild()

    @classmethod
    def from_dicts(cls, dicts, where="events", n_rotors=4):
        if dicts is None:
            dicts = []
        if not isinstance(dicts, (list, tuple)):
            raise FaultError(f"{where}: expected a list of events")
        return cls(
            [FaultEvent.from_dict(d, where=f"{where}[{i}]", n_rotors=n_rotors) for i, d in enumerate(dicts)],
            n_rotors=n_rotors,
        )

    def _rebuild(self):
        self._events.sort(key=lambda e: e.time_ns)  # stable: ties keep their order
        changes = sorted((p for e in self._events for p in e.expand()), key=lambda p: p.time_ns)
        self._timeline = [(0, FaultState.healthy(self.n_rotors))]
        self._changes = 0
        for c in changes:
            self._apply(c)

    def _apply(self, change):
        t_last, last = self._timeline[-1]
        state = change.apply(last)
        if change.time_ns == t_last:
            self._timeline[-1] = (t_last, state)
        else:
            self._timeline.append((change.time_ns, state))
        self._changes += 1
        self._last_ns = change.time_ns

    def add(self, event):
        expanded = event.expand()
        self._events.append(event)
        if len(expanded) > 1 or (self._changes and event.time_ns < self._last_ns):
            self._rebuild()  # out of order (or switches that interleave with others): replay all
            return
        self._apply(expanded[0])  # in order (the usual run-time command): O(1)

    def __len__(self):
        return self._changes

    @staticmethod
    def size(event):
        """How many primitive changes ``event`` adds (the injector's max_events counts these)."""
        return len(event.expand())

    @property
    def events(self):
        return tuple(self._events)

    @property
    def timeline(self):
        """((time_ns, FaultState), ...), starting at t = 0."""
        return tuple(self._timeline)

    @property
    def first_fault_ns(self):
        return self._events[0].time_ns if self._events else None

    def state_at(self, t_ns):
        return state_at(self._timeline, t_ns)


def state_at(timeline, t_ns):
    """The fault state in force at ``t_ns``: that of the last entry starting at or before it, its
    ramps evaluated at ``t_ns``. The one rule every engine, node and reader uses."""
    return entry_at(timeline, t_ns).at(t_ns)


def entry_at(timeline, t_ns):
    """The timeline entry in force at ``t_ns`` as listed (ramps not evaluated)."""
    return timeline[_entry_at([t for t, _ in timeline], t_ns)][1]


def _entry_at(times, t_ns):
    return max(0, bisect_right(times, t_ns) - 1)


def timeline_columns(n_rotors):
    """Numbers per timeline row: t (ns), b1..bN, b*1..b*4, mass_scale, inertia_scale, the
    annunciated k1..kN, then per rotor its mode and 3 parameters, then per rotor its ramp (start
    ns, end ns, from, annunciated), then per odometry channel its sensor fault (mode, value,
    start ns)."""
    return STATE_COLUMNS_PER_ROTOR * n_rotors + 7 + STATE_SENSOR_COLUMNS


def timeline_labels(n_rotors):
    """The column names of a timeline row (the schedule topic's layout label)."""
    r = range(1, n_rotors + 1)
    return (
        ["t_ns", *(f"b{i}" for i in r), "c1", "c2", "c3", "c4", "mass_scale", "inertia_scale", *(f"k{i}" for i in r)]
        + [f"{name}{i}" for i in r for name in ("mode", "p1_", "p2_", "p3_")]
        + [f"{name}{i}" for i in r for name in ("ramp_start", "ramp_end", "ramp_from", "ramp_ann")]
        + [f"sensor_{c}_{name}" for c in SENSOR_CHANNELS for name in ("mode", "value", "start")]
    )


def timeline_to_rows(timeline):
    """A timeline flattened into rows of timeline_columns(N) numbers (the fault schedule topic).
    Times are integer nanoseconds (exact in a float64 up to 2^53 ns, 104 days)."""
    data = []
    for t_ns, state in timeline:
        data.append(float(t_ns))
        data.extend(state.to_row())
    return data


def timeline_from_rows(data, n_rotors, columns=None):
    """Inverse of timeline_to_rows; ``columns`` (from the message layout) also reads rows of the
    older layout without modes and ramps (2N + 7). FaultError when the rows are malformed or out
    of order."""
    data = list(data)
    n = timeline_columns(n_rotors)
    if columns == 2 * n_rotors + 7:
        n = columns
    if not data or len(data) % n:
        raise FaultError(f"fault schedule must hold rows of {n} values ({n_rotors} rotors), got {len(data)} values")
    if not all(math.isfinite(x) for x in data):
        raise FaultError("fault schedule holds a non-finite value")
    timeline = []
    for i in range(0, len(data), n):
        t = data[i]
        if t != int(t) or not 0 <= t < 2.0**53:
            raise FaultError(f"fault schedule time {t!r} is not a whole number of nanoseconds")
        timeline.append((int(t), FaultState.from_row(data[i + 1 : i + n], n_rotors)))
    if timeline[0][0] != 0 or any(b[0] <= a[0] for a, b in zip(timeline, timeline[1:])):
        raise FaultError("fault schedule times must start at 0 and increase")
    return timeline


def merge_late(applied, requested, t_ns):
    """The plant is the judge of time. ``applied`` is the timeline it has followed, ``t_ns`` the
    start of the next step it will take, ``requested`` a new timeline from the fault injector.

    Returns (timeline, late): the past is kept as it happened (steps before ``t_ns`` are not
    redone); what ``requested`` puts in force at ``t_ns`` applies from ``t_ns``; its future entries
    follow. ``late`` lists (requested_ns, applied_ns) for each requested change of the past that
    had not been applied: it takes effect at ``t_ns`` instead and the returned timeline says so.
    """
    applied, requested = list(applied), list(requested)
    past = [(t, s) for t, s in applied if t < t_ns]
    late = [(t, t_ns) for t, s in requested if t < t_ns and entry_at(applied, t) != s]
    out = past + [(t_ns, entry_at(requested, t_ns))] + [(t, s) for t, s in requested if t > t_ns]
    merged = [out[0]]  # past[0] or (t_ns = 0, ...): a timeline opens at 0
    for t, s in out[1:]:
        if s != merged[-1][1]:  # a timeline lists changes only
            merged.append((t, s))
    return merged, late


class TimelineCursor:
    """The state in force as time moves on (the plant's hot path), by the rule of ``state_at``."""

    def __init__(self, timeline):
        self.reset(timeline)

    def reset(self, timeline, t_ns=0):
        self._timeline = list(timeline)
        self._times = [t for t, _ in self._timeline]
        self._i = None
        self.advance(t_ns)

    def advance(self, t_ns):
        """Return the state in force at ``t_ns``; ``changed`` tells whether it switched."""
        i = self._i
        times = self._times
        if i is not None and times[i] <= t_ns and (i + 1 == len(times) or t_ns < times[i + 1]):
            self.changed = False  # still in the same entry (every step but a switch): no search
            if self.entry.ramps is not None:
                self.state = self.entry.at(t_ns)
            return self.state
        i = _entry_at(times, t_ns)
        self.changed = i != self._i and self._i is not None
        self._i = i
        self.entry = self._timeline[i][1]
        self.state = self.entry.at(t_ns)
        return self.state
