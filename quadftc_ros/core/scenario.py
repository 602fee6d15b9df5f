"""Scenario files: one trial fully described (initial state, reference, controller, plant,
faults, duration, rates). Every thesis simulation ships as one under config/scenarios/.

Unknown keys and bad values are refused with ScenarioError(file, key, reason).
"""

import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .control import CONTROLLER_TYPES, CONTROLLERS
from .control.failsafe import FailsafeSettings
from .control.position import PositionGains, Waypoint, WaypointReference
from .control.recovery import RecoverySettings
from .control.references import ThesisReference
from .errors import FaultError, ParameterError, ScenarioError
from .faults.detection import DetectorSettings
from .faults.events import SENSOR_KINDS
from .faults.sensors import SensorSettings
from .faults.state import ACCEL_CHANNELS, SENSOR_CHANNELS
from .faults.timeline import FaultSchedule
from .paramspec import check, defaults_of, spec
from .textio import TextError, copy_data, load_yaml, name_problem, quote
from .vehicle.disturbance import DisturbanceSettings
from .vehicle.geometry import PRESETS, ActuatorSpec, GeometrySpec, custom, preset
from .vehicle.model import MODELS, UNCERTAINTY_READINGS
from .vehicle.params import VehicleParams

ATTITUDE_MAX_DEG = 89.9  # initial roll/pitch/yaw


@dataclass(frozen=True)
class TrialSettings:
    """The scenario's top-level settings."""

    duration: float = spec(30.0, "trial length in sim time", "s", 1e-3, 3600.0)
    control_rate: float = spec(
        1000.0,
        "control steps per second of sim time (the period must be a whole number of nanoseconds)",
        "Hz",
        1.0,
        1e6,
    )
    physics_substeps: int = spec(1, "RK4 steps per control period", "", 1, 1000, integer=True)
    model: str = spec(
        "simplified", "plant model: Eq. 3-3, Eq. 2-20/2-21 with drag, or rigid body (Eq. 2-14/2-17)", choices=MODELS
    )
    uncertainty_reading: str = spec(
        "physical",
        "how mass/inertia scaling enters the plant: scaled everywhere, or Eq. 3-14 as printed "
        "(see core/vehicle/model.py)",
        choices=UNCERTAINTY_READINGS,
    )
    ground: bool = spec(False, "a floor at z = 0 the vehicle rests on until its thrust lifts it")
    ground_friction: float = spec(
        0.0,
        "Coulomb friction coefficient mu of the floor (ground: true): in contact the horizontal speed falls by "
        "mu g per second until it stops (0: frictionless)",
        "",
        0.0,
        2.0,
    )
    measurement: str = spec(
        "exact",
        "offline engine: what the controller sees: the state itself (exact; the "
        "thesis scenarios) or its Odometry encoding decoded again (odometry: bit for bit "
        "what the ROS controller sees, so even a tumbling trial stops on the same step in "
        "both engines)",
        choices=("exact", "odometry"),
    )


@dataclass(frozen=True)
class InitialConditions:
    """The 'initial' section: where the trial starts."""

    position: tuple = spec((0.0, 0.0, 0.0), "initial position x, y, z (world, ENU)", "m", -1e4, 1e4, length=3)
    velocity: tuple = spec((0.0, 0.0, 0.0), "initial velocity (world)", "m/s", -1e3, 1e3, length=3)
    attitude_deg: tuple = spec(
        (30.0, 30.0, 30.0), "initial roll, pitch, yaw (ZYX)", "deg", -ATTITUDE_MAX_DEG, ATTITUDE_MAX_DEG, length=3
    )
    rates_deg: tuple = spec((0.0, 0.0, 0.0), "initial Euler angle rates", "deg/s", -1e4, 1e4, length=3)


@dataclass(frozen=True)
class Criterion:
    """The 'criterion' section: the band of the thesis' 5% criterion (meets_5pct)."""

    altitude: float = spec(
        None, "altitude the fraction is taken of (unset: |final reference|)", "m", 1e-9, 1e6, optional=True
    )
    angle_deg: float = spec(
        None,
        "angle the fraction is taken of (unset: largest |final reference angle|)",
        "deg",
        1e-9,
        180.0,
        optional=True,
    )
    fraction: float = spec(0.05, "fraction of them the final error must stay under", "", 1e-9, 1.0)


# Spec'd sections: key -> the core dataclasses whose fields are its keys (one source of truth).
SPEC_SECTIONS = {
    "": (TrialSettings,),
    "vehicle": (VehicleParams, GeometrySpec),
    "actuators": (ActuatorSpec,),
    "initial": (InitialConditions,),
    "reference": (ThesisReference,),
    "criterion": (Criterion,),
}
DEFAULTS = {"name": None, "description": "", "chapter": None, **defaults_of(TrialSettings)}
for _key, _classes in SPEC_SECTIONS.items():
    if _key:
        DEFAULTS[_key] = {k: v for cls in _classes for k, v in defaults_of(cls).items()}
DEFAULTS["vehicle"]["rotors"] = None
DEFAULTS["reference"].update({"mode": "thesis", "waypoints": None})
REFERENCE_MODES = ("thesis", "position")
WAYPOINT_KEYS = set(defaults_of(Waypoint))
DEFAULTS.update(
    {
        "controller": {"type": "lyapunov"},
        "events": [],
        "qball": None,
        "thesis": None,
        "sensor": None,
        "detector": None,
        "disturbance": None,
    }
)
FAULT_SOURCES = ("none", "annunciated", "detector")
ROTOR_KEYS = {"positions", "directions", "km", "axes"}
RENAMED = {"vehicle.yaw_moment_arm": "vehicle.torque_ratio (the rotors' k_m/k_f, m)"}

# Optional sections parsed by other packages (the Qball-X4's 'qball'), so the core imports none
# of them: name -> parse(source, value, vehicle) returning the section's config object.
SECTIONS = {}


def register_section(name, parse):
    SECTIONS[name] = parse


CONTROLLER_KEYS = {
    kind: {"type", "position", "failsafe", "recovery", "fault_source", *defaults_of(gains)}
    for kind, (_, gains) in CONTROLLERS.items()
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
    out = copy_data(defaults)
    for key, value in data.items():
        if prefix + str(key) in RENAMED:
            raise ScenarioError(source, prefix + str(key), f"renamed: use {RENAMED[prefix + str(key)]}")
        if key not in defaults:
            raise ScenarioError(
                source, prefix + quote(key, 60).strip("'"), f"unknown key (allowed: {', '.join(sorted(defaults))})"
            )
        if isinstance(defaults[key], dict) and key not in ("controller",) and isinstance(value, dict):
            out[key] = _merge(defaults[key], value, source, prefix + key + ".")
        else:
            out[key] = value
    return out


def _checked(source, classes, values, prefix="", count=None):
    """Validate a section's spec'd keys; ScenarioError(file, key, reason) on the first bad one."""
    for cls in classes:
        try:
            check(cls, values, prefix, count)
        except ParameterError as exc:
            key, _, reason = str(exc).partition(": ")
            raise ScenarioError(source, key, reason) from None


def _subsection(source, cls, values, key):
    """A mapping of ``cls``'s keys under ``key`` (controller.position, controller.failsafe), checked and built."""
    if not isinstance(values, dict) or set(values) - set(defaults_of(cls)):
        raise ScenarioError(source, key, f"expected a mapping with keys from {', '.join(defaults_of(cls))}")
    _checked(source, (cls,), values, f"{key}.")
    return _build(source, cls, values, f"{key}.")


def _build(source, cls, values, prefix):
    """An instance of a spec'd section dataclass (its own checks too), errors with file and key."""
    try:
        return cls(**{k: v for k, v in values.items() if k in defaults_of(cls)})
    except ParameterError as exc:
        raise ScenarioError(source, prefix.rstrip(".") or cls.__name__, str(exc)) from None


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
    ground_friction: float
    qball: object  # QballConfig or None
    thesis: object
    reference_mode: str = "thesis"
    position_gains: object = None  # PositionGains when reference_mode is 'position'
    failsafe: object = None  # FailsafeSettings when the controller has a failsafe
    recovery: object = None  # RecoverySettings when the controller has a recovery section
    sensor: object = None  # SensorSettings: the measurement has noise and may have sensor faults
    detector: object = None  # DetectorSettings: the fault detector runs (monitoring, or for the allocator)
    fault_source: str = "annunciated"  # what the controller's allocator is told: none, annunciated, detector
    disturbance: object = None  # DisturbanceSettings: wind, gusts, a centre of mass offset (flight profile)
    settings: TrialSettings = None
    initial: InitialConditions = None
    raw: dict = field(repr=False, default=None)

    @property
    def dt_ns(self):
        return int(round(1e9 / self.control_rate))

    @property
    def steps(self):
        return int(round(self.duration * 1e9 / self.dt_ns))

    def to_dict(self):
        """The scenario as resolved (defaults filled in), as plain data."""
        return copy_data(self.raw)


def _check_sensor_events(source, schedule, sensor):
    """A sensor fault needs a sensor; one on the accelerometer, its state estimator."""
    for i, e in enumerate(schedule.events):
        if e.kind not in SENSOR_KINDS:
            continue
        if sensor is None:
            raise ScenarioError(
                source, f"events[{i}].type", f"{e.kind} needs a 'sensor' section (it may have zero noise)"
            )
        accel = [SENSOR_CHANNELS[c] for c in e.targets if SENSOR_CHANNELS[c] in ACCEL_CHANNELS]
        if accel and sensor.estimator == "none":
            raise ScenarioError(
                source,
                f"events[{i}].channels",
                f"{', '.join(accel)}: the IMU's accelerometer, read only by the state estimator "
                "(sensor.estimator: complementary)",
            )


def parse_scenario(data, source="<scenario>", overrides=None):
    if data is not None and not isinstance(data, dict):
        raise ScenarioError(source, "file", f"must be a mapping of scenario keys, got a {type(data).__name__}")
    bad = [k for k in (data or {}) if not isinstance(k, str)]
    if bad:
        raise ScenarioError(source, quote(bad[0]), "keys must be strings")
    data = dict(data or {})
    if overrides:
        data.update({k: v for k, v in overrides.items() if v is not None})
    d = _merge(DEFAULTS, data, source)
    name = d["name"] or Path(str(source)).stem
    bad = name_problem(name)  # it becomes a run folder's name
    if bad:
        raise ScenarioError(source, "name", bad)
    _checked(source, (TrialSettings,), d)
    settings = _build(source, TrialSettings, d, "")
    rate = float(settings.control_rate)
    if abs(1e9 / rate - round(1e9 / rate)) > 1e-6:
        raise ScenarioError(source, "control_rate", f"1/{rate} s is not a whole number of nanoseconds")
    vehicle = vehicle_from_sections(source, d["vehicle"], d["actuators"])
    _can_hover(source, vehicle)
    _checked(source, (InitialConditions,), d["initial"], "initial.")
    initial = _build(source, InitialConditions, d["initial"], "initial.")
    mode, reference = _reference(source, d["reference"], (data.get("reference") or {}))
    for key in defaults_of(ThesisReference) if mode == "position" else ("waypoints",):
        d["reference"].pop(key)  # the resolved scenario keeps only the keys of its mode
    c = d["controller"]
    if not isinstance(c, dict) or c.get("type") not in CONTROLLER_TYPES:
        got = c.get("type") if isinstance(c, dict) else c
        raise ScenarioError(
            source, "controller.type", f"expected one of {', '.join(CONTROLLER_TYPES)}, got {quote(got)}"
        )
    bad = sorted(set(c) - CONTROLLER_KEYS[c["type"]])
    if bad:
        raise ScenarioError(
            source,
            f"controller.{bad[0]}",
            f"unknown key for {c['type']} (allowed: {', '.join(sorted(CONTROLLER_KEYS[c['type']]))})",
        )
    gains_cls = CONTROLLERS[c["type"]][1]
    args = {k: val for k, val in c.items() if k not in ("type", "position", "failsafe", "recovery", "fault_source")}
    fault_source = c.get("fault_source", "annunciated")
    if fault_source not in FAULT_SOURCES:
        raise ScenarioError(
            source, "controller.fault_source", f"expected one of {', '.join(FAULT_SOURCES)}, got {quote(fault_source)}"
        )
    failsafe = _subsection(source, FailsafeSettings, c["failsafe"], "controller.failsafe") if "failsafe" in c else None
    recovery = _recovery(source, c, mode, vehicle)
    position_gains = None
    if mode == "position":
        position_gains = _subsection(source, PositionGains, c.get("position") or {}, "controller.position")
    elif "position" in c:
        raise ScenarioError(source, "controller.position", "only with reference.mode: position")
    _checked(source, (gains_cls,), args, "controller.")
    gains = _build(source, gains_cls, args, "controller.")
    end_ns = round(settings.duration * 1e9)
    shortened = bool(overrides and overrides.get("duration") is not None)  # a shorter run of a file: allowed
    if shortened and isinstance(d["events"], list):
        # what comes after the end never applies: the run is the file's first part, in every engine
        # (the run folder's scenario.yaml, which the nodes load, must not hold an event after its end)
        d["events"] = [e for e in d["events"] if not _after(e, end_ns)]
    try:
        schedule = FaultSchedule.from_dicts(d["events"], n_rotors=vehicle.geometry.count)
    except FaultError as exc:
        raise ScenarioError(source, "events", str(exc)) from None
    sensor = _subsection(source, SensorSettings, d["sensor"], "sensor") if d["sensor"] is not None else None
    detector = _subsection(source, DetectorSettings, d["detector"], "detector") if d["detector"] is not None else None
    if fault_source == "detector" and detector is None:
        detector = DetectorSettings()
    disturbance = _disturbance(source, d["disturbance"], settings, vehicle)
    _check_sensor_events(source, schedule, sensor)
    for i, e in enumerate(schedule.events):
        if e.time_ns > end_ns and not shortened:
            raise ScenarioError(
                source, f"events[{i}].time", f"{e.time:g} s is after the end of the trial ({settings.duration:g} s)"
            )
    cr = d["criterion"]
    _checked(source, (Criterion,), cr, "criterion.")
    if mode == "position":
        final = reference(settings.duration)
        final_ref = (final.position[2] + initial.position[2], 0.0, 0.0, final.yaw)
    else:
        final_ref = reference(settings.duration).value
    crit_alt = abs(final_ref[0]) if cr["altitude"] is None else float(cr["altitude"])
    crit_ang = max(abs(math.degrees(x)) for x in final_ref[1:]) if cr["angle_deg"] is None else float(cr["angle_deg"])
    if mode == "position" and cr["angle_deg"] is None:
        crit_ang = 10.0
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
        duration=float(settings.duration),
        control_rate=rate,
        physics_substeps=int(settings.physics_substeps),
        model=settings.model,
        uncertainty_reading=settings.uncertainty_reading,
        vehicle=vehicle,
        initial_position=tuple(map(float, initial.position)),
        initial_velocity=tuple(map(float, initial.velocity)),
        initial_attitude=tuple(math.radians(x) for x in initial.attitude_deg),
        initial_rates=tuple(math.radians(x) for x in initial.rates_deg),
        reference=reference,
        controller_type=c["type"],
        gains=gains,
        schedule=schedule,
        criterion_altitude=crit_alt,
        criterion_angle_deg=crit_ang or 1.0,
        criterion_fraction=float(cr["fraction"]),
        ground=settings.ground,
        ground_friction=settings.ground_friction,
        qball=qball,
        thesis=thesis,
        reference_mode=mode,
        position_gains=position_gains,
        failsafe=failsafe,
        recovery=recovery,
        sensor=sensor,
        detector=detector,
        fault_source=fault_source,
        disturbance=disturbance,
        settings=settings,
        initial=initial,
        raw=d,
    )


def _can_hover(source, vehicle):
    """A healthy vehicle whose rotors at their limits cannot carry its weight would only fall and be
    reported DIVERGED: refused with the numbers instead."""
    geo = vehicle.geometry
    if not geo.limited:
        return
    _, hi = geo.thrust_limits()
    if not all(math.isfinite(h) for h in hi):  # an unlimited rotor can always lift
        return
    lift = sum(h * r.axis[2] for h, r in zip(hi, geo.rotors))
    weight = vehicle.mass * vehicle.gravity
    if lift < weight:
        raise ScenarioError(
            source,
            "actuators.thrust_max",
            f"the rotors lift at most {lift:.4g} N and the vehicle weighs {weight:.4g} N (thrust-to-weight "
            f"{lift / weight:.2f} < 1): it cannot hover even healthy",
        )


def _after(event, end_ns):
    """Whether an event (as written) is timed after ``end_ns``; anything malformed is left for the
    schedule's own checks to refuse."""
    t = event.get("time") if isinstance(event, dict) else None
    return isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) and round(t * 1e9) > end_ns


def _disturbance(source, section, settings, vehicle):
    """The 'disturbance' section (DisturbanceSettings), or None. Wind acts through the airframe's
    linear drag: on a model without drag (the thesis' simplified one, or zero kd1..kd3) it would
    do nothing, so it is refused there."""
    if section is None:
        return None
    out = _subsection(source, DisturbanceSettings, section, "disturbance")
    if out.windy and (settings.model == "simplified" or not any(vehicle.drag[:3])):
        raise ScenarioError(
            source,
            "disturbance.wind",
            "wind acts through the airframe's linear drag: needs model full or rigid_body and a vehicle.drag with "
            "nonzero kd1..kd3",
        )
    return out


def _recovery(source, c, mode, vehicle):
    """The controller's recovery section (RecoverySettings), or None; the spin recovery is for
    quadrotors in position mode."""
    if "recovery" not in c:
        return None
    recovery = _subsection(source, RecoverySettings, c["recovery"], "controller.recovery")
    if recovery.enabled and mode != "position":
        raise ScenarioError(source, "controller.recovery", "only with reference.mode: position")
    if recovery.enabled and vehicle.geometry.count != 4:
        raise ScenarioError(
            source,
            "controller.recovery",
            f"the spin recovery is for quadrotors (4 rotors), this vehicle has {vehicle.geometry.count}; "
            "hexa- and octorotors survive a lost rotor with the allocator alone",
        )
    return recovery


def _reference(source, r, given):
    """(mode, reference): the thesis' ramp and angles, or position setpoints (waypoints)."""
    mode = r["mode"]
    if mode not in REFERENCE_MODES:
        raise ScenarioError(source, "reference.mode", f"must be one of {', '.join(REFERENCE_MODES)}, got {mode!r}")
    if mode == "thesis":
        if r["waypoints"] is not None:
            raise ScenarioError(source, "reference.waypoints", "only with reference.mode: position")
        _checked(source, (ThesisReference,), r, "reference.")
        return mode, _build(source, ThesisReference, r, "reference.")
    extra = sorted(set(given) & set(defaults_of(ThesisReference)))
    if extra:
        raise ScenarioError(source, f"reference.{extra[0]}", "only with reference.mode: thesis")
    wps = r["waypoints"] if r["waypoints"] is not None else [{"time": 0.0, "position": [0.0, 0.0, 0.0]}]
    if not isinstance(wps, list) or not wps:
        raise ScenarioError(source, "reference.waypoints", "expected a non-empty list of {time, position, yaw_deg}")
    out = []
    for i, w in enumerate(wps):
        key = f"reference.waypoints[{i}]"
        if not isinstance(w, dict) or set(w) - WAYPOINT_KEYS or not {"time", "position"} <= set(w):
            raise ScenarioError(
                source,
                key,
                "expected a mapping with 'time' (s), 'position' [x, y, z] (m, from "
                "where control starts) and optionally 'yaw_deg'",
            )
        _checked(source, (Waypoint,), w, key + ".")
        out.append(Waypoint(float(w["time"]), tuple(map(float, w["position"])), float(w.get("yaw_deg", 0.0))))
    try:
        return mode, WaypointReference(out)
    except ValueError as exc:
        raise ScenarioError(source, "reference.waypoints", str(exc)) from None


def vehicle_from_sections(source, vehicle, actuators):
    """VehicleParams from a scenario's 'vehicle' and 'actuators' sections (missing keys take their
    defaults). The plant and controller nodes build theirs with this too, from their parameters,
    so a vehicle that validates in a scenario file starts in the ROS graph and vice versa."""
    v = _merge(DEFAULTS["vehicle"], vehicle, source, "vehicle.")
    a = _merge(DEFAULTS["actuators"], actuators, source, "actuators.")
    _checked(source, (VehicleParams, GeometrySpec), v, "vehicle.")
    name = v["geometry"]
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
    _checked(source, (ActuatorSpec,), a, "actuators.", count=n)
    lo, hi, tc = a["thrust_min"], a["thrust_max"], a["time_constant"]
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
            mass=v["mass"], inertia=v["inertia"], gravity=v["gravity"], drag=v["drag"], geometry=geometry
        )
    except ParameterError as exc:
        raise ScenarioError(source, "vehicle", str(exc)) from None


SCENARIO_MAX_BYTES = 1_000_000  # the largest shipped scenario is a few kB


def load_scenario(name_or_path, overrides=None):
    """A scenario file: a non-empty YAML mapping with at least a ``controller`` section (a file
    without one is more likely a mistake than a wish for the default controller)."""
    path = find_scenario(name_or_path)
    try:
        size = path.stat().st_size
        if size > SCENARIO_MAX_BYTES:
            raise ScenarioError(path, "file", f"larger than {SCENARIO_MAX_BYTES} bytes ({size})")
        data = load_yaml(path.read_text(encoding="utf-8"), SCENARIO_MAX_BYTES)
    except TextError as exc:
        raise ScenarioError(path, "file", str(exc)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(path, "file", f"cannot be read: {type(exc).__name__}: {quote(str(exc))}") from None
    if data is None:
        raise ScenarioError(path, "file", "is empty")
    if not isinstance(data, dict):
        raise ScenarioError(path, "file", f"must be a mapping of scenario keys, got a {type(data).__name__}")
    if "controller" not in data:
        raise ScenarioError(path, "controller", "is required (e.g. controller: {type: lyapunov})")
    return parse_scenario(data, source=path, overrides=overrides)
