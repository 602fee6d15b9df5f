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
"""

import math
from bisect import bisect_right
from dataclasses import dataclass, replace

from .errors import FaultError
from .textio import TextError, load_json_or_yaml, quote

NOMINAL4 = (1.0, 1.0, 1.0, 1.0)
EVENT_TYPES = ("rotor_loss", "rotor_failure", "channel_loss", "uncertainty", "clear")
ROTOR_KINDS = ("rotor_loss", "rotor_failure")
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
    """

    rotor_effectiveness: tuple = NOMINAL4
    channel_effectiveness: tuple = NOMINAL4
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    known_effectiveness: tuple = None

    def __post_init__(self):
        if self.known_effectiveness is None:
            object.__setattr__(self, "known_effectiveness", (1.0,) * len(self.rotor_effectiveness))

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
        return [
            *self.rotor_effectiveness,
            *self.channel_effectiveness,
            self.mass_scale,
            self.inertia_scale,
            *self.known_effectiveness,
        ]

    @classmethod
    def from_row(cls, row, n_rotors):
        row = [float(x) for x in row]
        n = n_rotors
        if len(row) != 2 * n + 6:
            raise FaultError(f"fault state row: expected {2 * n + 6} values for {n} rotors, got {len(row)}")
        state = cls(tuple(row[0:n]), tuple(row[n : n + 4]), row[n + 4], row[n + 5], tuple(row[n + 6 :]))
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


def _is_number(v):
    """A real number: a bool or the string "0.25" is not one (strict, as every input path)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _effectiveness(value, where):
    if not _is_number(value):
        raise FaultError(f"{where}: 'effectiveness' must be a number in (0, 1], got {quote(value)}")
    v = float(value)
    if not math.isfinite(v) or not 0.0 < v <= 1.0:
        raise FaultError(f"{where}: 'effectiveness' must be in (0, 1], got {quote(value)}")
    return v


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


_ALLOWED = {
    "rotor_loss": {"type", "time", "rotors", "effectiveness", "annunciated"},
    "rotor_failure": {"type", "time", "rotors", "annunciated"},
    "channel_loss": {"type", "time", "channels", "effectiveness"},
    "uncertainty": {"type", "time", "mass_scale", "inertia_scale"},
    "clear": {"type", "time"},
}


@dataclass(frozen=True)
class FaultEvent:
    """One change of the fault state at time ``time_ns`` (integer nanoseconds of sim time).

    kind: rotor_loss (``targets`` are rotors 1..N), rotor_failure (effectiveness 0: the rotor
    produces nothing), channel_loss (``targets`` are channels 1..4 = thrust, roll, pitch, yaw),
    uncertainty (``mass_scale``/``inertia_scale``) or clear. ``values`` holds one effectiveness per
    target. An event sets values; it does not multiply. ``annunciated`` (rotor faults): the
    controller side is told (its allocator redistributes); silent ones are seen only by the plant.
    """

    time_ns: int
    kind: str
    targets: tuple = ()
    values: tuple = ()
    mass_scale: float = None
    inertia_scale: float = None
    annunciated: bool = False

    @property
    def time(self):
        return self.time_ns * 1e-9

    def apply(self, state):
        if self.kind == "clear":
            return FaultState.healthy(len(state.rotor_effectiveness))
        if self.kind == "uncertainty":
            return replace(
                state,
                mass_scale=state.mass_scale if self.mass_scale is None else self.mass_scale,
                inertia_scale=state.inertia_scale if self.inertia_scale is None else self.inertia_scale,
            )
        field_name = "rotor_effectiveness" if self.kind in ROTOR_KINDS else "channel_effectiveness"
        eff = list(getattr(state, field_name))
        known = list(state.known_effectiveness)
        for i, v in zip(self.targets, self.values):
            eff[i - 1] = v
            if self.annunciated:
                known[i - 1] = v
        return replace(state, **{field_name: tuple(eff)}, known_effectiveness=tuple(known))

    def to_dict(self):
        d = {"type": self.kind, "time": self.time}
        if self.kind in ("rotor_loss", "rotor_failure", "channel_loss"):
            d["rotors" if self.kind in ROTOR_KINDS else "channels"] = list(self.targets)
            if self.kind != "rotor_failure":
                d["effectiveness"] = list(self.values) if len(set(self.values)) > 1 else self.values[0]
            if self.annunciated:
                d["annunciated"] = True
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
        if kind == "rotor_failure":
            if "rotors" not in d:
                raise FaultError(f"{where}: 'rotors' is required for {kind}")
            targets = _indices(d["rotors"], "rotors", where, n_rotors)
            return cls(time_ns, kind, targets, (0.0,) * len(targets), annunciated=annunciated)
        if kind in ("rotor_loss", "channel_loss"):
            key = "rotors" if kind == "rotor_loss" else "channels"
            if key not in d:
                raise FaultError(f"{where}: '{key}' is required for {kind}")
            if "effectiveness" not in d:
                raise FaultError(f"{where}: 'effectiveness' is required for {kind}")
            targets = _indices(d[key], key, where, n_rotors if kind == "rotor_loss" else 4)
            eff = d["effectiveness"]
            if isinstance(eff, (list, tuple)):
                if len(eff) != len(targets):
                    raise FaultError(f"{where}: 'effectiveness' has {len(eff)} values for {len(targets)} {key}")
                values = tuple(_effectiveness(v, where) for v in eff)
            else:
                values = (_effectiveness(eff, where),) * len(targets)
            return cls(time_ns, kind, targets, values, annunciated=annunciated)
        if kind == "uncertainty":
            if "mass_scale" not in d and "inertia_scale" not in d:
                raise FaultError(f"{where}: uncertainty needs 'mass_scale' and/or 'inertia_scale'")
            ms = _scale(d["mass_scale"], "mass_scale", where) if "mass_scale" in d else None
            js = _scale(d["inertia_scale"], "inertia_scale", where) if "inertia_scale" in d else None
            return cls(time_ns, kind, mass_scale=ms, inertia_scale=js)
        return cls(time_ns, kind)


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
    """An ordered list of fault events and the piecewise-constant fault state they define."""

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
            if e.kind in ROTOR_KINDS and max(e.targets) > n_rotors:
                raise FaultError(
                    f"events[{i}]: rotor {max(e.targets)} does not exist (the vehicle has {n_rotors} rotors)"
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
        timeline = [(0, FaultState.healthy(self.n_rotors))]
        for e in self._events:
            state = e.apply(timeline[-1][1])
            if e.time_ns == timeline[-1][0]:
                timeline[-1] = (e.time_ns, state)
            else:
                timeline.append((e.time_ns, state))
        self._timeline = timeline

    def add(self, event):
        if self._events and event.time_ns < self._events[-1].time_ns:
            self._events.append(event)
            self._rebuild()  # out of order: replay all
            return
        self._events.append(event)  # in order (the usual run-time command): O(1)
        t_last, last = self._timeline[-1]
        state = event.apply(last)
        if event.time_ns == t_last:
            self._timeline[-1] = (t_last, state)
        else:
            self._timeline.append((event.time_ns, state))

    def __len__(self):
        return len(self._events)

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
    """The fault state in force at ``t_ns``: that of the last entry starting at or before it. The
    one rule every engine, node and reader uses."""
    return timeline[_entry_at([t for t, _ in timeline], t_ns)][1]


def _entry_at(times, t_ns):
    return max(0, bisect_right(times, t_ns) - 1)


def timeline_columns(n_rotors):
    """Numbers per timeline row: t (ns), b1..bN, b*1..b*4, mass_scale, inertia_scale, then the
    annunciated k1..kN."""
    return 2 * n_rotors + 7


def timeline_to_rows(timeline):
    """A timeline flattened into rows of timeline_columns(N) numbers (the fault schedule topic).
    Times are integer nanoseconds (exact in a float64 up to 2^53 ns, 104 days)."""
    data = []
    for t_ns, state in timeline:
        data.append(float(t_ns))
        data.extend(state.to_row())
    return data


def timeline_from_rows(data, n_rotors):
    """Inverse of timeline_to_rows; FaultError when the rows are malformed or out of order."""
    data = list(data)
    n = timeline_columns(n_rotors)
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
    late = [(t, t_ns) for t, s in requested if t < t_ns and state_at(applied, t) != s]
    out = past + [(t_ns, state_at(requested, t_ns))] + [(t, s) for t, s in requested if t > t_ns]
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
            return self.state
        i = _entry_at(times, t_ns)
        self.changed = i != self._i and self._i is not None
        self._i = i
        self.state = self._timeline[i][1]
        return self.state
