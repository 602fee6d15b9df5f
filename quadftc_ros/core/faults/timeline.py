"""The fault timeline: the schedule of events, the fault state in force at any time, its rows on
the schedule topic, and the plant's rule for changes that arrive late."""

import math
from bisect import bisect_right

from ..errors import FaultError
from ..faults.events import FaultEvent
from ..faults.state import ACCEL_CHANNELS, SENSOR_CHANNELS, STATE_COLUMNS_PER_ROTOR, STATE_SENSOR_COLUMNS, FaultState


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
    ns, end ns, from, annunciated), then per sensor channel (the odometry's 12, the
    accelerometer's 3) its sensor fault (mode, value, start ns)."""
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
    older layouts: without modes and ramps (2N + 7), without the accelerometer's channels (9
    fewer). FaultError when the rows are malformed or out of order."""
    data = list(data)
    n = timeline_columns(n_rotors)
    if columns in (2 * n_rotors + 7, n - 3 * len(ACCEL_CHANNELS)):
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
    # a past change is late once: if an earlier update already applied it (late, at a later step
    # than asked), the applied timeline has it in force somewhere from its time on
    late = [
        (t, t_ns)
        for t, s in requested
        if t < t_ns and entry_at(applied, t) != s and not any(t <= ta < t_ns and sa == s for ta, sa in applied)
    ]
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
