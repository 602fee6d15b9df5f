"""One source of truth per parameter: its default, range, units and description live once, in the
metadata of the core dataclass field that holds it.

From those fields come the scenario files' validation (core/scenario.py), the nodes' ROS
parameter descriptors and checks (nodes/specs.py), the docs' parameter tables and the
scenario -> node parameter mapping. No rclpy here.

    mass: float = spec(0.612, "vehicle mass (Table 3-1)", "kg", 1e-6, 1e4)

Shapes: a number, an integer, a bool, a string (optionally one of ``choices``), a list of
``length`` numbers, ``per_channel`` (one number or four: z, roll, pitch, yaw) or ``per_rotor``
(one number or one per rotor). ``optional``: None is allowed (it means "not set": unlimited,
the preset's own, ...).
"""

import math
from dataclasses import MISSING, dataclass, field, fields

from .errors import ParameterError
from .textio import quote

CHANNELS = ("z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Param:
    """One parameter: name (as a scenario key path or ROS parameter name), default, description,
    units, inclusive range, and shape."""

    name: str
    default: object
    description: str
    units: str = ""
    low: float = None
    high: float = None
    choices: tuple = None
    length: int = None
    read_only: bool = False
    per_channel: bool = False
    per_rotor: bool = False
    optional: bool = False
    integer: bool = False

    @property
    def ros_type(self):
        """The ROS parameter type: bool, int, double, string, double[] or string[]."""
        d = self.default
        if self.per_rotor or self.length is not None:
            return "double[]"
        if isinstance(d, bool):
            return "bool"
        if self.integer or isinstance(d, int):
            return "int"
        if isinstance(d, str):
            return "string"
        if isinstance(d, (list, tuple)):
            return "string[]" if d and all(isinstance(x, str) for x in d) else "double[]"
        return "double"

    def range_text(self):
        if self.choices:
            return " | ".join(self.choices)
        if self.low is not None or self.high is not None:
            return f"[{self.low}, {self.high}]"
        return ""

    def renamed(self, name, **changes):
        return Param(**{**{f.name: getattr(self, f.name) for f in fields(self)}, "name": name, **changes})

    def _number(self, v, n):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return f"{n}: expected a number, got {_short(v)}"
        if not math.isfinite(v):
            return f"{n}: must be finite, got {v}"
        if self.integer and v != int(v):
            return f"{n}: expected an integer, got {v}"
        if self.low is not None and v < self.low:
            return f"{n}: must be >= {self.low} {self.units}".rstrip() + f", got {v}"
        if self.high is not None and v > self.high:
            return f"{n}: must be <= {self.high} {self.units}".rstrip() + f", got {v}"
        return None

    def validate(self, value, count=None):
        """None if ``value`` is acceptable, else the reason (naming the parameter). ``count``: the
        rotor count a per-rotor list must match."""
        n = self.name
        if value is None:
            return None if self.optional else f"{n}: a value is required"
        kind = self.ros_type
        if kind == "string" or self.choices:
            if not isinstance(value, str):
                return f"{n}: expected a string, got {_short(value)}"
            if self.choices and value not in self.choices:
                return f"{n}: must be one of {', '.join(self.choices)}, got {_short(value)}"
            return None
        if kind == "bool":
            return None if isinstance(value, bool) else f"{n}: expected true or false, got {_short(value)}"
        if kind == "string[]":
            ok = isinstance(value, (list, tuple)) and all(isinstance(x, str) for x in value)
            return None if ok else f"{n}: expected a list of strings, got {_short(value)}"
        many = self.per_channel or self.per_rotor or self.length is not None or kind == "double[]"
        if many and isinstance(value, (list, tuple)):
            values = list(value)
            want = 4 if self.per_channel else (count if self.per_rotor else self.length)
            if self.length is not None and len(values) != self.length:
                return f"{n}: expected {self.length} values, got {len(values)}"
            if (self.per_channel or self.per_rotor) and len(values) != 1 and want is not None and len(values) != want:
                what = "z, roll, pitch, yaw" if self.per_channel else "one per rotor"
                return f"{n}: expected one value or {want} ({what}), got {len(values)}"
        elif self.length is not None or (kind == "double[]" and not (self.per_channel or self.per_rotor)):
            what = f"{self.length} numbers" if self.length is not None else "numbers"
            return f"{n}: expected a list of {what}, got {_short(value)}"
        else:
            values = [value]
        listed = isinstance(value, (list, tuple))
        for i, v in enumerate(values):
            if v is None and self.per_rotor and self.optional:
                continue
            reason = self._number(v, f"{n}[{i}]" if listed else n)
            if reason:
                return reason
        return None


def _short(value, limit=100):
    """A value as quoted in a refusal: at most ``limit`` characters (core/textio.py)."""
    return quote(value, limit)


def spec(default, description, units="", low=None, high=None, live=False, **shape):
    """A dataclass field whose metadata is its parameter specification (see the module doc).
    ``live``: a node may change it while running (gains, references); else it is read-only."""
    meta = {"description": description, "units": units, "low": low, "high": high, "read_only": not live, **shape}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata={"param": meta})
    return field(default=default, metadata={"param": meta})


def params_of(cls, prefix=""):
    """The Param of every spec'd field of dataclass ``cls``, named ``prefix + field`` (a new list;
    the Params, frozen, are built once per class and prefix: a study parses thousands of scenarios)."""
    key = (cls, prefix)
    if key not in _PARAMS:
        _PARAMS[key] = tuple(_params_of(cls, prefix))
    return list(_PARAMS[key])


_PARAMS = {}


def _params_of(cls, prefix):
    out = []
    for f in fields(cls):
        meta = f.metadata.get("param")
        if meta is None:
            continue
        default = f.default if f.default is not MISSING else f.default_factory()
        out.append(Param(prefix + f.name, default, **meta))
    return out


def defaults_of(cls):
    """{field: default} of the spec'd fields (lists copied)."""
    return {p.name: (list(p.default) if isinstance(p.default, (list, tuple)) else p.default) for p in params_of(cls)}


def check(cls, values, prefix="", count=None):
    """Validate the spec'd fields present in ``values`` (a mapping of field -> value); raise
    ParameterError naming ``prefix + field`` and the reason."""
    for p in params_of(cls, prefix):
        key = p.name[len(prefix) :]
        if key in values:
            reason = p.validate(values[key], count)
            if reason:
                raise ParameterError(reason)


def per_channel(value):
    """One value or four -> a tuple of four floats (validated by the spec beforehand)."""
    if isinstance(value, (list, tuple)):
        return tuple(float(v) for v in (value * 4 if len(value) == 1 else value))
    return (float(value),) * 4
