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
from .geometry import PRESETS, custom, preset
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
    "vehicle": {
        "mass": 0.612,
        "inertia": [0.0154, 0.0154, 0.0309],
        "gravity": 9.81,
        "drag": [0.0] * 6,
        "geometry": "thesis_plus",
        "arm_length": None,
        "torque_ratio": None,
        "rotors": None,
    },
    "actuators": {"thrust_min": None, "thrust_max": None, "time_constant": 0.0},
    "initial": {
        "position": [0.0, 0.0, 0.0],
        "velocity": [0.0, 0.0, 0.0],
        "attitude_deg": [30.0, 30.0, 30.0],
        "rates_deg": [0.0, 0.0, 0.0],
    },
    "reference": {"altitude_initial": 1.0, "altitude_rate": 0.1, "attitude_deg": [10.0, 10.0, 10.0]},
    "controller": {"type": "lyapunov"},
    "events": [],
    "criterion": {"altitude": None, "angle_deg": None, "fraction": 0.05},
    "ground": False,
    "qball": None,
    "thesis": None,
}
ATTITUDE_MAX_DEG = 89.9  # initial roll/pitch/yaw; the plant node's parameter has the same range
ROTOR_KEYS = {"positions", "directions", "km", "axes"}
RENAMED = {"vehicle.yaw_moment_arm": "vehicle.torque_ratio (the rotors' k_m/k_f, m)"}

# Optional sections parsed by other packages (the Qball-X4's 'qball'), so the core imports none
# of them: name -> parse(source, value, vehicle) returning the section's config object.
SECTIONS = {}


def register_section(name, parse):
    SECTIONS[name] = parse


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
        if prefix + str(key) in RENAMED:
            raise ScenarioError(source, prefix + str(key), f"renamed: use {RENAMED[prefix + str(key)]}")
        if key not in defaults:
            raise ScenarioError(source, prefix + str(key), f"unknown key (allowed: {', '.join(sorted(defaults))})")
        if isinstance(defaults[key], dict) and key not in ("controller",) and isinstance(value, dict):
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
        raise ScenarioError(
            source,
            "uncertainty_reading",
            f"expected one of {', '.join(UNCERTAINTY_READINGS)}, got {d['uncertainty_reading']!r}",
        )
    vehicle = vehicle_from_sections(source, d["vehicle"], d["actuators"])
    i = d["initial"]
    att = _vec(source, "initial.attitude_deg", i["attitude_deg"], 3)
    if any(abs(x) > ATTITUDE_MAX_DEG for x in att):
        raise ScenarioError(
            source,
            "initial.attitude_deg",
            f"angles must be within [-{ATTITUDE_MAX_DEG}, {ATTITUDE_MAX_DEG}] deg, got {list(att)}",
        )
    r = d["reference"]
    try:
        reference = ThesisReference(
            r["altitude_initial"], r["altitude_rate"], _vec(source, "reference.attitude_deg", r["attitude_deg"], 3)
        )
    except (ValueError, ParameterError) as exc:
        raise ScenarioError(source, "reference", str(exc)) from None
    c = d["controller"]
    if not isinstance(c, dict) or c.get("type") not in CONTROLLER_TYPES:
        raise ScenarioError(source, "controller.type", f"expected one of {', '.join(CONTROLLER_TYPES)}")
    bad = sorted(set(c) - CONTROLLER_KEYS[c["type"]])
    if bad:
        raise ScenarioError(
            source,
            f"controller.{bad[0]}",
            f"unknown key for {c['type']} (allowed: {', '.join(sorted(CONTROLLER_KEYS[c['type']]))})",
        )
    args = {k: val for k, val in c.items() if k != "type"}
    try:
        gains = LyapunovGains(**args) if c["type"] == "lyapunov" else AdaptiveGains(**args)
    except (ParameterError, TypeError, ValueError) as exc:
        raise ScenarioError(source, "controller", str(exc)) from None
    try:
        schedule = FaultSchedule.from_dicts(d["events"], n_rotors=vehicle.geometry.count)
    except FaultError as exc:
        raise ScenarioError(source, "events", str(exc)) from None
    cr = d["criterion"]
    final_ref = reference(duration).value
    crit_alt = (
        abs(final_ref[0])
        if cr["altitude"] is None
        else _number(source, "criterion.altitude", cr["altitude"], 1e-9, 1e6)
    )
    crit_ang = (
        max(abs(math.degrees(x)) for x in final_ref[1:])
        if cr["angle_deg"] is None
        else _number(source, "criterion.angle_deg", cr["angle_deg"], 1e-9, 180.0)
    )
    frac = _number(source, "criterion.fraction", cr["fraction"], 1e-9, 1.0)
    if not isinstance(d["ground"], bool):
        raise ScenarioError(source, "ground", f"expected true or false, got {d['ground']!r}")
    qball = None
    if d["qball"] is not None:
        if "qball" not in SECTIONS:
            raise ScenarioError(source, "qball", "this section needs quadftc_ros.qball (import it first)")
        qball = SECTIONS["qball"](source, d["qball"], vehicle)
    thesis = d["thesis"]
    if thesis is not None:
        if not isinstance(thesis, dict) or set(thesis) - THESIS_KEYS:
            raise ScenarioError(source, "thesis", f"expected a mapping with keys {', '.join(sorted(THESIS_KEYS))}")
    d["name"] = name
    return Scenario(
        name=name,
        source=str(source),
        description=str(d["description"]),
        chapter=d["chapter"],
        duration=duration,
        control_rate=rate,
        physics_substeps=substeps,
        model=d["model"],
        uncertainty_reading=d["uncertainty_reading"],
        vehicle=vehicle,
        initial_position=_vec(source, "initial.position", i["position"], 3),
        initial_velocity=_vec(source, "initial.velocity", i["velocity"], 3),
        initial_attitude=tuple(math.radians(x) for x in att),
        initial_rates=tuple(math.radians(x) for x in _vec(source, "initial.rates_deg", i["rates_deg"], 3)),
        reference=reference,
        controller_type=c["type"],
        gains=gains,
        schedule=schedule,
        criterion_altitude=crit_alt,
        criterion_angle_deg=crit_ang or 1.0,
        criterion_fraction=frac,
        ground=d["ground"],
        qball=qball,
        thesis=thesis,
        raw=d,
    )


def _limits(source, key, value, n):
    """One value for every rotor, or a list with one per rotor (None: unlimited)."""
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ScenarioError(source, key, f"expected one value or {n} (one per rotor), got {len(value)}")
        return [None if v is None else _number(source, key, v, -1e4, 1e4) for v in value]
    return None if value is None else _number(source, key, value, -1e4, 1e4)


def vehicle_from_sections(source, vehicle, actuators):
    """VehicleParams from a scenario's 'vehicle' and 'actuators' sections (missing keys take their
    defaults). The plant and controller nodes build theirs with this too, from their parameters,
    so a vehicle that validates in a scenario file starts in the ROS graph and vice versa."""
    v = _merge(DEFAULTS["vehicle"], vehicle, source, "vehicle.")
    a = _merge(DEFAULTS["actuators"], actuators, source, "actuators.")
    name = v["geometry"]
    if not isinstance(name, str) or (name not in PRESETS and name != "custom"):
        raise ScenarioError(
            source, "vehicle.geometry", f"expected a preset ({', '.join(PRESETS)}) or 'custom', got {name!r}"
        )
    rotors = v["rotors"]
    if name == "custom":
        if not isinstance(rotors, dict) or set(rotors) - ROTOR_KEYS or "positions" not in rotors:
            raise ScenarioError(
                source,
                "vehicle.rotors",
                "a custom geometry needs a mapping with 'positions' and "
                "'directions' (cw/ccw) or signed 'km' (keys: "
                f"{', '.join(sorted(ROTOR_KEYS))})",
            )
        if v["arm_length"] is not None:
            raise ScenarioError(
                source, "vehicle.arm_length", "a custom geometry takes rotor positions, not an arm length"
            )
        n = len(rotors["positions"]) if isinstance(rotors["positions"], list) else 0
    else:
        if rotors is not None:
            raise ScenarioError(source, "vehicle.rotors", f"only for geometry 'custom' (this is preset {name!r})")
        n = len(PRESETS[name]["angles"])
    lo = _limits(source, "actuators.thrust_min", a["thrust_min"], n)
    hi = _limits(source, "actuators.thrust_max", a["thrust_max"], n)
    tc = a["time_constant"]
    try:
        if name == "custom":
            km = rotors.get("km", v["torque_ratio"])
            geometry = custom(rotors["positions"], rotors.get("directions"), km, rotors.get("axes"), lo, hi, tc)
        else:
            geometry = preset(name, v["arm_length"], v["torque_ratio"], lo, hi, tc)
    except ParameterError as exc:
        raise ScenarioError(source, "vehicle" if name == "custom" else "actuators", str(exc)) from None
    try:
        return VehicleParams(
            mass=v["mass"],
            inertia=_vec(source, "vehicle.inertia", v["inertia"], 3),
            gravity=v["gravity"],
            drag=_vec(source, "vehicle.drag", v["drag"], 6),
            geometry=geometry,
        )
    except ParameterError as exc:
        raise ScenarioError(source, "vehicle", str(exc)) from None


def load_scenario(name_or_path, overrides=None):
    path = find_scenario(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(path, "file", f"not valid YAML: {str(exc).splitlines()[0]}") from None
    return parse_scenario(data, source=path, overrides=overrides)
