"""Fault events: one change of the fault state at a time, from a scenario file or a run-time
fault command, validated.

Beyond the thesis (its Sec. 7.3 future work), a rotor can also be *stuck* (it keeps one thrust
whatever it is commanded), *floating* (a seeded random thrust in a range, a new value each
control step), *degrading* (its effectiveness ramps linearly to a target over a duration) or
any of loss/failure/stuck/float *intermittently* (on for duty x period, then healthy again).
An intermittent fault is expanded into its on and off switches when the schedule is built, so
every engine sees the same piecewise timeline. Time is held in integer nanoseconds so that the
offline engine and the ROS graph switch faults on exactly the same control step.
"""

import math
import random
from dataclasses import dataclass, replace

from ..errors import FaultError
from ..faults.state import (
    FLOAT,
    HELD,
    NORMAL,
    SCALE_MAX,
    SEED_MAX,
    SENSOR_BIAS,
    SENSOR_CHANNELS,
    SENSOR_DRIFT,
    SENSOR_FREEZE,
    SENSOR_OK,
    SENSOR_VALUE_MAX,
    STUCK,
    THRUST_MAX,
    FaultState,
)
from ..textio import TextError, load_json_or_yaml, quote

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
MAX_SWITCHES = 2000  # on and off switches one intermittent fault may expand into
TIME_MAX = 1e6  # s; a fault time beyond this is a typo (ns of it still fit a float64 exactly)
COMMAND_MAX_BYTES = 4096  # a fault command is a few dozen bytes; refuse more before parsing


def seconds_to_ns(t):
    return int(round(float(t) * 1e9))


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
    "sensor_bias": {"type", "time", "channels", "value", "until"},
    "sensor_drift": {"type", "time", "channels", "rate", "until"},
    "sensor_freeze": {"type", "time", "channels", "until"},
    "sensor_dropout": {"type", "time", "channels", "duration"},
    "channel_loss": {"type", "time", "channels", "effectiveness"},
    "uncertainty": {"type", "time", "mass_scale", "inertia_scale"},
    "clear": {"type", "time", "rotors", "sensors"},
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
    (``mass_scale``/``inertia_scale``) or clear (everything, or only the ``targets`` rotors and
    the ``sensors`` channels named). A sensor fault with ``until_ns`` ends by itself then.
    ``values`` holds one value per target. An event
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
    until_ns: int = 0  # intermittent; a sensor fault's end (0: none)
    sensors: tuple = ()  # clear: the sensor channels it clears

    @property
    def time(self):
        return self.time_ns * 1e-9

    @property
    def rotors(self):
        """The rotors this event touches (an intermittent fault: its inner fault's)."""
        if self.kind == "intermittent":
            return self.inner.targets
        return self.targets if self.kind in ROTOR_KINDS or self.kind in (RESTORE, "clear") else ()

    def apply(self, state):
        if self.kind == "clear":
            return FaultState.healthy(len(state.rotor_effectiveness))
        if self.kind == "uncertainty":
            return replace(
                state,
                mass_scale=state.mass_scale if self.mass_scale is None else self.mass_scale,
                inertia_scale=state.inertia_scale if self.inertia_scale is None else self.inertia_scale,
            )
        if self.kind == SENSOR_RESTORE and state.sensors is None:
            return state  # no sensor fault to end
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
        if self.kind == "sensor_dropout" or (self.kind in SENSOR_KINDS and self.until_ns):
            at = self.time_ns + self.duration_ns if self.kind == "sensor_dropout" else self.until_ns
            return [self, FaultEvent(at, SENSOR_RESTORE, self.targets, (0.0,) * len(self.targets))]
        if self.kind == "clear" and (self.targets or self.sensors):  # only what it names
            out = [FaultEvent(self.time_ns, RESTORE, self.targets, (1.0,) * len(self.targets))] if self.targets else []
            if self.sensors:
                out.append(FaultEvent(self.time_ns, SENSOR_RESTORE, self.sensors, (0.0,) * len(self.sensors)))
            return out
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
            elif self.until_ns:
                d["until"] = self.until_ns * 1e-9
        elif self.kind == "clear":
            if self.targets:
                d["rotors"] = list(self.targets)
            if self.sensors:
                d["sensors"] = [SENSOR_CHANNELS[c] for c in self.sensors]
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
            return cls._rotor(kind, d, where, time_ns, n_rotors, annunciated)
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
        # clear: everything, or only the rotors and sensor channels it names
        rotors = _indices(d["rotors"], "rotors", where, n_rotors) if "rotors" in d else ()
        sensors = _sensor_channels(d["sensors"], "sensors", where) if "sensors" in d else ()
        return cls(time_ns, kind, rotors, sensors=sensors)

    @classmethod
    def _rotor(cls, kind, d, where, time_ns, n_rotors, annunciated):
        """A rotor failure, stuck, floating or degrading rotor (a loss is parsed with channel losses)."""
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
            high = _per_target(d["high"], "high", targets, where, lambda v: _number(v, "high", where, 0, THRUST_MAX))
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

    @classmethod
    def _sensor(cls, kind, d, where, time_ns):
        targets = _sensor_channels(d.get("channels"), "channels", where)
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
        until_ns = 0
        if "until" in d:
            until_ns = seconds_to_ns(_number(d["until"], "until", where, 0, TIME_MAX))
            if until_ns <= time_ns:
                raise FaultError(
                    f"{where}: 'until' ({until_ns * 1e-9:g} s) must be after 'time' ({time_ns * 1e-9:g} s)"
                )
        return cls(time_ns, kind, targets, values, duration_ns=duration_ns, until_ns=until_ns)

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


def _sensor_channels(names, key, where):
    """Sensor channel names (x y z vx vy vz roll pitch yaw p q r) to their indices, each once."""
    if not isinstance(names, (list, tuple)) or not names:
        raise FaultError(
            f"{where}: '{key}' must be a non-empty list of {', '.join(SENSOR_CHANNELS)}, got {quote(names)}"
        )
    targets = []
    for c in names:
        if not isinstance(c, str) or c not in SENSOR_CHANNELS:
            raise FaultError(f"{where}: '{key}' entries must be one of {', '.join(SENSOR_CHANNELS)}, got {quote(c)}")
        if SENSOR_CHANNELS.index(c) in targets:
            raise FaultError(f"{where}: '{key}' lists {c} twice")
        targets.append(SENSOR_CHANNELS.index(c))
    return tuple(targets)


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
