"""Every ROS parameter of every node: name, default, description, units, valid range.

Pure data (no rclpy): the nodes declare from it (with FloatingPointRange / IntegerRange so
rclpy itself refuses out-of-range values), validate against it in their on-set callbacks,
and docs/parameters.md is generated from it.
"""

import math
from dataclasses import dataclass

from ..core.controllers.adaptive import AdaptiveGains
from ..core.controllers.base import CHANNELS
from ..core.geometry import PRESETS
from ..core.model import MODELS, UNCERTAINTY_READINGS
from ..core.params import THESIS_VEHICLE
from ..core.errors import QuadFTCError
from ..core.scenario import ATTITUDE_MAX_DEG, vehicle_from_sections
from ..qball.battery import BatteryParams
from ..qball.motor import MotorParams

GAIN_LOW, GAIN_HIGH = 1e-6, 1e6


@dataclass(frozen=True)
class Param:
    name: str
    default: object
    description: str
    units: str = ""
    low: float = None
    high: float = None
    choices: tuple = None
    length: int = None
    read_only: bool = False

    @property
    def kind(self):
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "int"
        if isinstance(d, float):
            return "double"
        if isinstance(d, str):
            return "string"
        if d and all(isinstance(x, str) for x in d):
            return "string[]"
        return "double[]"

    def range_text(self):
        if self.choices:
            return " | ".join(self.choices)
        if self.low is not None or self.high is not None:
            return f"[{self.low}, {self.high}]"
        return ""

    def validate(self, value):
        """None if ``value`` is acceptable, else the reason (naming the parameter)."""
        n = self.name
        kind = self.kind
        if kind == "string":
            if not isinstance(value, str):
                return f"{n}: expected a string"
            if self.choices and value not in self.choices:
                return f"{n}: must be one of {', '.join(self.choices)}, got {value!r}"
            return None
        if kind == "bool":
            return None if isinstance(value, bool) else f"{n}: expected true or false"
        values = list(value) if kind == "double[]" else [value]
        if kind == "double[]" and self.length is not None and len(values) != self.length:
            return f"{n}: expected {self.length} values, got {len(values)}"
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                return f"{n}: expected a number, got {v!r}"
            if not math.isfinite(v):
                return f"{n}: must be finite, got {v}"
            if self.low is not None and v < self.low:
                return f"{n}: must be >= {self.low} {self.units}".rstrip() + f", got {v}"
            if self.high is not None and v > self.high:
                return f"{n}: must be <= {self.high} {self.units}".rstrip() + f", got {v}"
        return None


def _vehicle(prefix_desc):
    """The vehicle and actuator parameters: the scenario files' 'vehicle' and 'actuators' keys,
    built into a vehicle by the same core function (core.scenario.vehicle_from_sections)."""
    v = THESIS_VEHICLE
    return [
        Param("vehicle.mass", v.mass, f"{prefix_desc} mass (Table 3-1)", "kg", 1e-6, 1e4, read_only=True),
        Param(
            "vehicle.inertia",
            list(v.inertia),
            f"{prefix_desc} inertias Jx, Jy, Jz",
            "kg m^2",
            1e-9,
            1e4,
            length=3,
            read_only=True,
        ),
        Param("vehicle.gravity", v.gravity, "gravitational acceleration g", "m/s^2", 0.0, 100.0, read_only=True),
        Param(
            "vehicle.geometry",
            "thesis_plus",
            "rotor geometry: a preset (README 'Bring your own vehicle') or 'custom' (vehicle.rotors.positions and .km)",
            choices=(*PRESETS, "custom"),
            read_only=True,
        ),
        Param(
            "vehicle.arm_length",
            0.0,
            "preset: centre-to-rotor distance (0 = the preset's own)",
            "m",
            0.0,
            100.0,
            read_only=True,
        ),
        Param(
            "vehicle.torque_ratio",
            0.0,
            "preset: the rotors' |k_m/k_f|, yaw moment per newton of thrust "
            "(0 = the preset's own; thesis_plus: l, as in Eq. 2-15)",
            "m",
            0.0,
            10.0,
            read_only=True,
        ),
        Param(
            "vehicle.rotors.positions",
            [0.0],
            "custom: x, y, z of each rotor in the body frame (FLU), 3 values per rotor",
            "m",
            -100.0,
            100.0,
            read_only=True,
        ),
        Param(
            "vehicle.rotors.km",
            [0.0],
            "custom: signed k_m/k_f per rotor (> 0: spins clockwise seen from above)",
            "m",
            -10.0,
            10.0,
            read_only=True,
        ),
        Param(
            "actuators.thrust_limited", False, "limit each rotor's thrust to [thrust_min, thrust_max]", read_only=True
        ),
        Param(
            "actuators.thrust_min",
            [0.0],
            "lowest rotor thrust when limited: one value or one per rotor",
            "N",
            -1e4,
            1e4,
            read_only=True,
        ),
        Param(
            "actuators.thrust_max",
            [10.0],
            "highest rotor thrust when limited: one value or one per rotor",
            "N",
            -1e4,
            1e4,
            read_only=True,
        ),
        Param(
            "actuators.time_constant",
            [0.0],
            "first-order motor lag: one value or one per rotor (0 = none)",
            "s",
            0.0,
            10.0,
            read_only=True,
        ),
    ]


def vehicle_sections(values):
    """The 'vehicle' and 'actuators' scenario sections from a node's parameter values."""
    v = {
        "mass": values["vehicle.mass"],
        "inertia": list(values["vehicle.inertia"]),
        "gravity": values["vehicle.gravity"],
        "geometry": values["vehicle.geometry"],
    }
    if "vehicle.drag" in values:
        v["drag"] = list(values["vehicle.drag"])
    if v["geometry"] == "custom":
        pos = list(values["vehicle.rotors.positions"])
        if len(pos) % 3:
            raise ValueError(f"vehicle.rotors.positions: expected 3 values per rotor, got {len(pos)}")
        v["rotors"] = {
            "positions": [pos[i : i + 3] for i in range(0, len(pos), 3)],
            "km": list(values["vehicle.rotors.km"]),
        }
    else:
        v["arm_length"] = values["vehicle.arm_length"] or None
        v["torque_ratio"] = values["vehicle.torque_ratio"] or None
    tc = list(values["actuators.time_constant"])
    a = {"time_constant": tc[0] if len(tc) == 1 else tc}
    if values["actuators.thrust_limited"]:
        for k in ("thrust_min", "thrust_max"):
            x = list(values[f"actuators.{k}"])
            a[k] = x[0] if len(x) == 1 else x
    return v, a


def build_vehicle(values, who):
    """VehicleParams from a node's parameter values, through the scenario files' own parser;
    ValueError naming the key when they do not make a vehicle."""
    try:
        return vehicle_from_sections(f"{who} parameters", *vehicle_sections(values))
    except (QuadFTCError, ValueError) as exc:
        raise ValueError(str(exc)) from None


def vehicle_parameters(vehicle):
    """Parameter values that rebuild ``vehicle`` (VehicleParams) in a node."""
    geo = vehicle.geometry
    out = {"vehicle.mass": vehicle.mass, "vehicle.inertia": list(vehicle.inertia), "vehicle.gravity": vehicle.gravity}
    if geo.name in PRESETS:
        out["vehicle.geometry"] = geo.name
        out["vehicle.arm_length"], out["vehicle.torque_ratio"] = geo.preset_args
    else:
        out.update(
            {
                "vehicle.geometry": "custom",
                "vehicle.rotors.positions": [x for r in geo.rotors for x in r.position],
                "vehicle.rotors.km": [r.km for r in geo.rotors],
            }
        )
    lo, hi = geo.thrust_limits()
    out["actuators.thrust_limited"] = geo.limited
    if geo.limited:
        out["actuators.thrust_min"] = [-1e4 if x is None else x for x in lo]
        out["actuators.thrust_max"] = [1e4 if x is None else x for x in hi]
    out["actuators.time_constant"] = [r.time_constant for r in geo.rotors]
    return out


_B, _M = BatteryParams(), MotorParams()
MOTOR = [
    Param("motor.gain", _M.gain, "thrust per unit PWM duty at the nominal voltage, K", "N", 1e-6, 1e5, read_only=True),
    Param(
        "motor.bandwidth",
        _M.bandwidth,
        "first-order rotor lag omega in K omega/(s + omega)",
        "rad/s",
        1e-6,
        1e5,
        read_only=True,
    ),
    Param(
        "motor.nominal_voltage",
        _M.nominal_voltage,
        "battery voltage K was identified at",
        "V",
        1e-6,
        1e3,
        read_only=True,
    ),
    Param("motor.voltage_exponent", _M.voltage_exponent, "p in K(V) = K (V / V_nom)^p", "", 0.0, 4.0, read_only=True),
    Param("motor.pwm_min", _M.pwm_min, "lowest PWM duty", "", 0.0, 1.0, read_only=True),
    Param("motor.pwm_max", _M.pwm_max, "highest PWM duty", "", 0.0, 1.0, read_only=True),
    Param(
        "motor.current_coeff",
        _M.current_coeff,
        "current per motor = coeff * thrust^1.5",
        "A/N^1.5",
        0.0,
        100.0,
        read_only=True,
    ),
]
BATTERY = [
    Param("battery.cells", _B.cells, "LiPo cells in series per pack", "", 1, 24, read_only=True),
    Param("battery.packs", _B.packs, "packs in parallel", "", 1, 16, read_only=True),
    Param("battery.capacity_mah", _B.capacity_mah, "capacity of one pack", "mAh", 1e-3, 1e6, read_only=True),
    Param("battery.resistance", _B.resistance, "internal resistance of the battery", "ohm", 0.0, 10.0, read_only=True),
    Param("battery.soc", _B.soc, "initial state of charge", "", 0.0, 1.0, read_only=True),
    Param(
        "battery.noise_std",
        _B.noise_std,
        "voltage measurement noise (standard deviation)",
        "V",
        0.0,
        5.0,
        read_only=True,
    ),
    Param(
        "battery.ripple_amplitude",
        _B.ripple_amplitude,
        "terminal voltage ripple amplitude",
        "V",
        0.0,
        5.0,
        read_only=True,
    ),
    Param(
        "battery.ripple_frequency",
        _B.ripple_frequency,
        "terminal voltage ripple frequency",
        "Hz",
        0.0,
        1e4,
        read_only=True,
    ),
    Param("battery.seed", _B.seed, "noise seed", "", 0, 2**31 - 1, read_only=True),
]
PLANT = [
    Param(
        "model",
        "simplified",
        "plant model: Eq. 3-3, Eq. 2-20/2-21 with drag, or rigid body (Eq. 2-14/2-17)",
        choices=MODELS,
        read_only=True,
    ),
    Param(
        "uncertainty_reading",
        "physical",
        "how mass/inertia scaling enters the plant (see core/model.py)",
        choices=UNCERTAINTY_READINGS,
        read_only=True,
    ),
    Param(
        "mode",
        "lockstep",
        "lockstep: step when the period's command arrives; realtime: wall-clock timer",
        choices=("lockstep", "realtime"),
        read_only=True,
    ),
    Param("control_rate", 1000.0, "control steps per second of sim time", "Hz", 1.0, 1e6, read_only=True),
    Param("physics_substeps", 1, "RK4 steps per control period", "", 1, 1000, read_only=True),
    Param("duration", 0.0, "stop after this much sim time (0 = run until shut down)", "s", 0.0, 1e6, read_only=True),
    *_vehicle("plant"),
    Param(
        "vehicle.drag",
        [0.0] * 6,
        "drag kd1..kd3 (N s/m) and kd4..kd6 (N m s/rad); 'full' and 'rigid_body' only",
        "",
        0.0,
        1e4,
        length=6,
        read_only=True,
    ),
    Param(
        "initial.position",
        [0.0, 0.0, 0.0],
        "initial position x, y, z (world)",
        "m",
        -1e4,
        1e4,
        length=3,
        read_only=True,
    ),
    Param("initial.velocity", [0.0, 0.0, 0.0], "initial velocity (world)", "m/s", -1e3, 1e3, length=3, read_only=True),
    Param(
        "initial.attitude_deg",
        [30.0, 30.0, 30.0],
        "initial roll, pitch, yaw",
        "deg",
        -ATTITUDE_MAX_DEG,
        ATTITUDE_MAX_DEG,
        length=3,
        read_only=True,
    ),
    Param(
        "initial.rates_deg", [0.0, 0.0, 0.0], "initial Euler angle rates", "deg/s", -1e4, 1e4, length=3, read_only=True
    ),
    Param("command_timeout", 0.05, "realtime: command age after which the failsafe applies", "s", 1e-4, 10.0),
    Param(
        "failsafe",
        "hover",
        "realtime, commands stale: hover thrust, zero thrust, or hold the last command",
        choices=("hover", "zero", "hold_last"),
    ),
    Param("start_timeout", 30.0, "lockstep: wall time to wait for the controller and fault schedule", "s", 0.1, 600.0),
    Param(
        "resend_period", 0.5, "lockstep: wall time without a command after which the state is re-sent", "s", 0.01, 60.0
    ),
    Param(
        "min_recorders",
        0,
        "lockstep: wait until this many recorders subscribe to every output and "
        "announce on /quadftc/recorder_ready that they hear every per-step topic (so none misses the "
        "first steps)",
        "",
        0,
        100,
        read_only=True,
    ),
    Param(
        "recorder_window",
        2000,
        "lockstep with recorders: most control steps the plant may run ahead of "
        "the recorder (publishers keep 10,000 samples, so a recorder never falls behind that)",
        "",
        1,
        9000,
        read_only=True,
    ),
    Param("wait_for_fault_schedule", True, "lockstep: do not start before the fault schedule arrives", read_only=True),
    Param(
        "input",
        "thrust",
        "rotor commands: thrust (N, /quadftc/rotor_cmd) or PWM duty (/quadftc/rotor_pwm, Qball-X4 motors and battery)",
        choices=("thrust", "pwm"),
        read_only=True,
    ),
    Param("ground", False, "a floor at z = 0 the vehicle rests on until its thrust lifts it", read_only=True),
    *MOTOR,
    *BATTERY,
    Param("frame_id", "world", "odometry frame (ENU)", read_only=True),
    Param("child_frame_id", "base_link", "body frame (FLU)", read_only=True),
]

_AG = AdaptiveGains()
CONTROLLER = [
    Param(
        "controller_type",
        "lyapunov",
        "control law: Eq. 3-13 or the adaptive law of Ch. 5",
        choices=("lyapunov", "adaptive"),
        read_only=True,
    ),
    *_vehicle("nominal (controller model)"),
    *[Param(f"lyapunov.ka_{c}", 5.0, f"Lyapunov gain ka, {c} channel", "1/s", GAIN_LOW, GAIN_HIGH) for c in CHANNELS],
    *[Param(f"lyapunov.kb_{c}", 30.0, f"Lyapunov gain kb, {c} channel", "1/s", GAIN_LOW, GAIN_HIGH) for c in CHANNELS],
    *[
        Param(f"adaptive.c1_{c}", _AG.c1[i], f"adaptive constant c_i1, {c} channel", "1/s", GAIN_LOW, GAIN_HIGH)
        for i, c in enumerate(CHANNELS)
    ],
    *[
        Param(f"adaptive.c2_{c}", _AG.c2[i], f"adaptive constant c_i2, {c} channel", "1/s", GAIN_LOW, GAIN_HIGH)
        for i, c in enumerate(CHANNELS)
    ],
    *[
        Param(f"adaptive.gamma_{c}", _AG.gamma[i], f"adaptation rate gamma_i, {c} channel", "", GAIN_LOW, GAIN_HIGH)
        for i, c in enumerate(CHANNELS)
    ],
    *[
        Param(
            f"adaptive.alpha_initial_{c}",
            1.0,
            f"initial alpha_hat (1/b*), {c} channel",
            "",
            GAIN_LOW,
            GAIN_HIGH,
            read_only=True,
        )
        for c in CHANNELS
    ],
    Param("adaptive.projection", False, "keep alpha_hat inside [alpha_min, alpha_max] (not in the thesis)"),
    Param("adaptive.alpha_min", 0.5, "projection lower bound", "", GAIN_LOW, GAIN_HIGH),
    Param("adaptive.alpha_max", 20.0, "projection upper bound", "", GAIN_LOW, GAIN_HIGH),
    Param(
        "reference_mode",
        "scenario",
        "scenario: z_r = initial + rate t, fixed angles; topic: /quadftc/reference",
        choices=("scenario", "topic"),
    ),
    Param("reference.altitude_initial", 1.0, "z_r at t = 0", "m", -1e4, 1e4),
    Param("reference.altitude_rate", 0.1, "dz_r/dt", "m/s", -100.0, 100.0),
    Param("reference.attitude_deg", [10.0, 10.0, 10.0], "reference roll, pitch, yaw", "deg", -89.0, 89.0, length=3),
    Param(
        "min_recorders",
        0,
        "answer states only once every output has this many subscribers besides "
        "the plant (a recorder that must not miss the first steps)",
        "",
        0,
        100,
        read_only=True,
    ),
    Param(
        "state_timeout",
        1.0,
        "wall time without a state message after which the state is reported stale",
        "s",
        1e-3,
        600.0,
    ),
]

FAULT_INJECTOR = [
    Param("scenario", "", "scenario name or YAML file whose events are applied ('' = none)", read_only=True),
    Param("events", "", "extra events as a YAML/JSON list, same format as a scenario's 'events'", read_only=True),
    Param(
        "rotors",
        0,
        "rotor count of the vehicle faults refer to (0 = the scenario's, or 4 without one)",
        "",
        0,
        16,
        read_only=True,
    ),
    Param("diagnostics_period", 1.0, "period of the /diagnostics status", "s", 0.01, 3600.0),
]

QBALL_MAPPER = [
    Param("compensation", False, "scale PWM by nominal/measured voltage so thrust follows the command"),
    *MOTOR,
    Param(
        "min_recorders",
        0,
        "answer commands only once every output has this many subscribers besides the plant",
        "",
        0,
        100,
        read_only=True,
    ),
]

RECORDER = [
    Param("output", "", "bag folder to write ('' = keep the trace in memory only)", read_only=True),
    Param("storage", "mcap", "rosbag2 storage plugin", choices=("mcap", "sqlite3"), read_only=True),
    Param("metrics_file", "", "write metrics JSON here when the trial finishes ('' = none)", read_only=True),
    Param("scenario", "", "scenario (name or file) the criteria and fault time come from", read_only=True),
]

NODES = {
    "plant": PLANT,
    "controller": CONTROLLER,
    "fault_injector": FAULT_INJECTOR,
    "qball_mapper": QBALL_MAPPER,
    "recorder": RECORDER,
}


def group(values, prefix):
    """The parameters under ``prefix`` ('motor.', 'battery.', 'vehicle.') with it stripped: the
    keyword arguments of the core's parameter classes."""
    return {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}


def scenario_parameters(scenario):
    """Per-node parameter values that make the nodes run ``scenario`` (for --params-file)."""
    vehicle = vehicle_parameters(scenario.vehicle)
    plant = {
        "model": scenario.model,
        "uncertainty_reading": scenario.uncertainty_reading,
        "mode": "lockstep",
        "control_rate": scenario.control_rate,
        "physics_substeps": scenario.physics_substeps,
        "duration": scenario.duration,
        **vehicle,
        "vehicle.drag": list(scenario.vehicle.drag),
        "initial.position": list(scenario.initial_position),
        "initial.velocity": list(scenario.initial_velocity),
        "initial.attitude_deg": [math.degrees(a) for a in scenario.initial_attitude],
        "initial.rates_deg": [math.degrees(a) for a in scenario.initial_rates],
    }
    ctrl = {
        "controller_type": scenario.controller_type,
        **vehicle,
        "reference_mode": "scenario",
        "reference.altitude_initial": scenario.reference.z0,
        "reference.altitude_rate": scenario.reference.rate,
        "reference.attitude_deg": [math.degrees(a) for a in scenario.reference.attitude],
    }
    g = scenario.gains
    if scenario.controller_type == "lyapunov":
        for i, c in enumerate(CHANNELS):
            ctrl[f"lyapunov.ka_{c}"] = g.ka[i]
            ctrl[f"lyapunov.kb_{c}"] = g.kb[i]
    else:
        for i, c in enumerate(CHANNELS):
            ctrl[f"adaptive.c1_{c}"] = g.c1[i]
            ctrl[f"adaptive.c2_{c}"] = g.c2[i]
            ctrl[f"adaptive.gamma_{c}"] = g.gamma[i]
            ctrl[f"adaptive.alpha_initial_{c}"] = g.alpha_initial[i]
        if g.alpha_min is not None or g.alpha_max is not None:
            ctrl["adaptive.projection"] = True
            ctrl["adaptive.alpha_min"] = g.alpha_min if g.alpha_min is not None else GAIN_LOW
            ctrl["adaptive.alpha_max"] = g.alpha_max if g.alpha_max is not None else GAIN_HIGH
    plant["ground"] = scenario.ground
    out = {"plant": plant, "controller": ctrl, "fault_injector": {"scenario": scenario.source}}
    if scenario.qball is not None:
        q = scenario.qball
        motor = {f"motor.{k}": float(v) for k, v in vars(q.motor).items()}
        plant["input"] = "pwm"
        plant.update(motor)
        plant.update({f"battery.{k}": (float(v) if isinstance(v, float) else v) for k, v in vars(q.battery).items()})
        out["qball_mapper"] = {"compensation": q.compensation, **motor}
    return out
