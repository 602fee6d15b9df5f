"""Scenario files: one trial fully described (initial state, reference, controller, plant,
faults, duration, rates). Every thesis simulation ships as one under config/scenarios/.

Unknown keys and bad values are refused with ScenarioError(file, key, reason).
"""

import copy
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .controllers import CONTROLLER_TYPES, AdaptiveGains, LyapunovGains
from .errors import FaultError, ParameterError, ScenarioError
from .faults import FaultSchedule
from .model import MODELS, UNCERTAINTY_READINGS
from .params import VehicleParams
from .references import ThesisReference

DEFAULTS = {
    "name": None,
    "description": "",
    "chapter": None,
    "duration": 30.0,
    "control_rate": 1000.0,
    "physics_substeps": 1,
    "model": "simplified",
    "uncertainty_reading": "physical",
    "vehicle": {"mass": 0.612, "arm_length": 0.305, "inertia": [0.0154, 0.0154, 0.0309],
                "gravity": 9.81, "drag": [0.0] * 6, "yaw_moment_arm": 0.305},
    "actuators": {"thrust_min": None, "thrust_max": None},
    "initial": {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
                "attitude_deg": [30.0, 30.0, 30.0], "rates_deg": [0.0, 0.0, 0.0]},
    "reference": {"altitude_initial": 1.0, "altitude_rate": 0.1, "attitude_deg": [10.0, 10.0, 10.0]},
    "controller": {"type": "lyapunov"},
    "events": [],
    "criterion": {"altitude": None, "angle_deg": None, "fraction": 0.05},
    "ground": False,
    "qball": None,
    "thesis": None,
}
QBALL_KEYS = {"battery", "motor", "compensation"}

CONTROLLER_KEYS = {
    "lyapunov": {"type", "ka", "kb"},
    "adaptive": {"type", "c1", "c2", "gamma", "alpha_initial", "alpha_min", "alpha_max"},
}
THESIS_KEYS = {"source", "final_error", "note", "figure"}


def scenario_dirs():
    """Where named scenarios are looked up, first match wins."""
    dirs = []
    env = os.environ.get("QUADFTC_SCENARIO_DIR")
    if env:
        dirs.append(Path(env))
    here = Path(__file__).resolve()
    dirs.append(here.parents[2] / "config" / "scenarios")  # source checkout / editable install
    dirs.append(Path(sys.prefix) / "share" / "quadftc_ros" / "config" / "scenarios")
    try:  # a colcon install or a full ROS environment
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory("quadftc_ros")) / "config" / "scenarios")
    except Exception:  # noqa: BLE001 - ament index absent or package not registered
        pass
    return [d for d in dirs if d.is_dir()]


def list_scenarios():
    names = {}
    for d in reversed(scenario_dirs()):
        for p in d.glob("*.yaml"):
            names[p.stem] = p
    return dict(sorted(names.items()))


def find_scenario(name_or_path):
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or os.sep in str(name_or_path):
        if not p.is_file():
            raise ScenarioError(p, "file", "no such scenario file")
        return p
    for d in scenario_dirs():
        cand = d / f"{name_or_path}.yaml"
        if cand.is_file():
            return cand
    known = ", ".join(list_scenarios()) or "none found"
    raise ScenarioError(name_or_path, "name", f"unknown scenario (known: {known})")


def _merge(defaults, data, source, prefix=""):
    if not isinstance(data, dict):
        raise ScenarioError(source, prefix.rstrip(".") or "scenario", "expected a mapping")
    out = copy.deepcopy(defaults)
    for key, value in data.items():
        if key not in defaults:
            raise ScenarioError(source, prefix + str(key),
                                f"unknown key (allowed: {', '.join(sorted(defaults))})")
        if isinstance(defaults[key], dict) and key not in ("controller",):
            out[key] = _merge(defaults[key], value, source, prefix + key + ".")
        else:
            out[key] = value
    return out


def _vec(source, key, value, n):
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ScenarioError(source, key, f"expected a list of {n} numbers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(source, key, f"expected finite numbers, got {v!r}")
        out.append(float(v))
    return tuple(out)


def _number(source, key, value, low, high, integer=False):
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if integer:
        ok = ok and float(value) == int(value)
    if not ok or not math.isfinite(value) or not low <= value <= high:
        kind = "an integer" if integer else "a number"
        raise ScenarioError(source, key, f"expected {kind} in [{low}, {high}], got {value!r}")
    return int(value) if integer else float(value)


@dataclass
class Scenario:
    name: str
    source: str
    description: str
    chapter: object
    duration: float
    control_rate: float
    physics_substeps: int
    model: str
    uncertainty_reading: str
    vehicle: VehicleParams
    thrust_min: object
    thrust_max: object
    initial_position: tuple
    initial_velocity: tuple
    initial_attitude: tuple  # rad
    initial_rates: tuple  # rad/s
    reference: ThesisReference
    controller_type: str
    gains: object
    schedule: FaultSchedule
    criterion_altitude: float
    criterion_angle_deg: float
    criterion_fraction: float
    ground: bool
    qball: object  # QballConfig or None
    thesis: object
    raw: dict = field(repr=False, default=None)

    @property
    def dt_ns(self):
        return int(round(1e9 / self.control_rate))

    @property
    def steps(self):
        return int(round(self.duration * 1e9 / self.dt_ns))

    def to_dict(self):
        """The scenario as resolved (defaults filled in), as plain data."""
        return copy.deepcopy(self.raw)


def parse_scenario(data, source="<scenario>", overrides=None):
    data = dict(data or {})
    if overrides:
        data.update({k: v for k, v in overrides.items() if v is not None})
    d = _merge(DEFAULTS, data, source)
    name = d["name"] or Path(str(source)).stem
    if not isinstance(name, str) or not name:
        raise ScenarioError(source, "name", "expected a non-empty string")
    duration = _number(source, "duration", d["duration"], 1e-3, 3600.0)
    rate = _number(source, "control_rate", d["control_rate"], 1.0, 1e6)
    if abs(1e9 / rate - round(1e9 / rate)) > 1e-6:
        raise ScenarioError(source, "control_rate", f"1/{rate} s is not a whole number of nanoseconds")
    substeps = _number(source, "physics_substeps", d["physics_substeps"], 1, 1000, integer=True)
    if d["model"] not in MODELS:
        raise ScenarioError(source, "model", f"expected one of {', '.join(MODELS)}, got {d['model']!r}")
    if d["uncertainty_reading"] not in UNCERTAINTY_READINGS:
        raise ScenarioError(source, "uncertainty_reading",
                            f"expected one of {', '.join(UNCERTAINTY_READINGS)}, got {d['uncertainty_reading']!r}")
    v = d["vehicle"]
    try:
        vehicle = VehicleParams(
            mass=v["mass"], arm_length=v["arm_length"], inertia=_vec(source, "vehicle.inertia", v["inertia"], 3),
            gravity=v["gravity"], drag=_vec(source, "vehicle.drag", v["drag"], 6),
            yaw_moment_arm=v["yaw_moment_arm"])
    except ParameterError as exc:
        raise ScenarioError(source, "vehicle", str(exc)) from None
    a = d["actuators"]
    tmin = None if a["thrust_min"] is None else _number(source, "actuators.thrust_min", a["thrust_min"], -1e4, 1e4)
    tmax = None if a["thrust_max"] is None else _number(source, "actuators.thrust_max", a["thrust_max"], -1e4, 1e4)
    if tmin is not None and tmax is not None and tmin >= tmax:
        raise ScenarioError(source, "actuators", f"thrust_min ({tmin}) must be below thrust_max ({tmax})")
    i = d["initial"]
    att = _vec(source, "initial.attitude_deg", i["attitude_deg"], 3)
    if any(abs(x) >= 90.0 for x in att):
        raise ScenarioError(source, "initial.attitude_deg", "angles must be inside (-90, 90) deg")
    r = d["reference"]
    try:
        reference = ThesisReference(r["altitude_initial"], r["altitude_rate"],
                                    _vec(source, "reference.attitude_deg", r["attitude_deg"], 3))
    except (ValueError, ParameterError) as exc:
        raise ScenarioError(source, "reference", str(exc)) from None
    c = d["controller"]
    if not isinstance(c, dict) or c.get("type") not in CONTROLLER_TYPES:
        raise ScenarioError(source, "controller.type", f"expected one of {', '.join(CONTROLLER_TYPES)}")
    bad = sorted(set(c) - CONTROLLER_KEYS[c["type"]])
    if bad:
        raise ScenarioError(source, f"controller.{bad[0]}",
                            f"unknown key for {c['type']} (allowed: {', '.join(sorted(CONTROLLER_KEYS[c['type']]))})")
    args = {k: val for k, val in c.items() if k != "type"}
    try:
        gains = LyapunovGains(**args) if c["type"] == "lyapunov" else AdaptiveGains(**args)
    except (ParameterError, TypeError, ValueError) as exc:
        raise ScenarioError(source, "controller", str(exc)) from None
    try:
        schedule = FaultSchedule.from_dicts(d["events"])
    except FaultError as exc:
        raise ScenarioError(source, "events", str(exc)) from None
    cr = d["criterion"]
    final_ref = reference(duration).value
    crit_alt = abs(final_ref[0]) if cr["altitude"] is None else _number(source, "criterion.altitude", cr["altitude"], 1e-9, 1e6)
    crit_ang = (max(abs(math.degrees(x)) for x in final_ref[1:]) if cr["angle_deg"] is None
                else _number(source, "criterion.angle_deg", cr["angle_deg"], 1e-9, 180.0))
    frac = _number(source, "criterion.fraction", cr["fraction"], 1e-9, 1.0)
    if not isinstance(d["ground"], bool):
        raise ScenarioError(source, "ground", f"expected true or false, got {d['ground']!r}")
    qball = _qball(source, d["qball"], vehicle)
    thesis = d["thesis"]
    if thesis is not None:
        if not isinstance(thesis, dict) or set(thesis) - THESIS_KEYS:
            raise ScenarioError(source, "thesis", f"expected a mapping with keys {', '.join(sorted(THESIS_KEYS))}")
    d["name"] = name
    return Scenario(
        name=name, source=str(source), description=str(d["description"]), chapter=d["chapter"],
        duration=duration, control_rate=rate, physics_substeps=substeps, model=d["model"],
        uncertainty_reading=d["uncertainty_reading"], vehicle=vehicle, thrust_min=tmin, thrust_max=tmax,
        initial_position=_vec(source, "initial.position", i["position"], 3),
        initial_velocity=_vec(source, "initial.velocity", i["velocity"], 3),
        initial_attitude=tuple(math.radians(x) for x in att),
        initial_rates=tuple(math.radians(x) for x in _vec(source, "initial.rates_deg", i["rates_deg"], 3)),
        reference=reference, controller_type=c["type"], gains=gains, schedule=schedule,
        criterion_altitude=crit_alt, criterion_angle_deg=crit_ang or 1.0, criterion_fraction=frac,
        ground=d["ground"], qball=qball, thesis=thesis, raw=d)


@dataclass(frozen=True)
class QballConfig:
    """Ch. 6: PWM-commanded rotors fed by a battery; the mapper compensates voltage or not."""

    battery: object  # BatteryParams
    motor: object  # MotorParams
    compensation: bool


def _qball(source, q, vehicle):
    if q is None:
        return None
    from ..qball.motor import MotorParams
    from ..qball.params import battery_from_spec
    if not isinstance(q, dict) or set(q) - QBALL_KEYS:
        raise ScenarioError(source, "qball", f"expected a mapping with keys {', '.join(sorted(QBALL_KEYS))}")
    comp = q.get("compensation", False)
    if not isinstance(comp, bool):
        raise ScenarioError(source, "qball.compensation", f"expected true or false, got {comp!r}")
    try:
        motor = MotorParams(**(q.get("motor") or {}))
    except TypeError as exc:
        raise ScenarioError(source, "qball.motor", f"unknown key ({exc})") from None
    except ParameterError as exc:
        raise ScenarioError(source, "qball.motor", str(exc)) from None
    try:
        battery = battery_from_spec(q.get("battery"), vehicle, motor)
    except (ParameterError, TypeError) as exc:
        raise ScenarioError(source, "qball.battery", str(exc)) from None
    return QballConfig(battery, motor, comp)


def load_scenario(name_or_path, overrides=None):
    path = find_scenario(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(path, "file", f"not valid YAML: {str(exc).splitlines()[0]}") from None
    return parse_scenario(data, source=path, overrides=overrides)
