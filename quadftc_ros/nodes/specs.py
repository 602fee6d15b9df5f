"""Every ROS parameter of every node: name, default, description, units, valid range.

Pure data (no rclpy). Parameters that are also scenario keys are generated from the core
dataclass fields that define them (core/paramspec.py): same default, range, units and text, and
built back into core objects by the same constructors the scenario parser uses. The parameters
only nodes have (lockstep, realtime, recording, frames) are written here, once. The nodes declare
from these lists (with FloatingPointRange / IntegerRange so rclpy itself refuses out-of-range
values) and validate against them in their on-set callbacks; the docs' parameter tables come from them.
"""

import math

from ..core.control import CONTROLLER_TYPES, CONTROLLERS
from ..core.control.failsafe import FailsafeSettings
from ..core.control.position import PositionGains, Waypoint, WaypointReference
from ..core.control.recovery import RecoverySettings
from ..core.control.references import ThesisReference
from ..core.errors import QuadFTCError
from ..core.faults.detection import DetectorSettings
from ..core.faults.sensors import SensorSettings
from ..core.paramspec import CHANNELS, Param, params_of
from ..core.scenario import FAULT_SOURCES, InitialConditions, TrialSettings, vehicle_from_sections
from ..core.sim.plant import POSITION_BOX
from ..core.vehicle.disturbance import DisturbanceSettings
from ..core.vehicle.geometry import PRESETS, GeometrySpec
from ..core.vehicle.params import VehicleParams
from ..qball.battery import BatteryParams
from ..qball.motor import MotorParams

GAIN_LOW, GAIN_HIGH = 1e-6, 1e6


def ros_params(cls, prefix="", exclude=(), describe=""):
    """ROS parameters for the spec'd fields of ``cls``: per-channel fields become one parameter
    per channel (``ka_z`` .. ``ka_yaw``); an optional field's "unset" is 0."""
    out = []
    for p in params_of(cls, prefix):
        if p.name[len(prefix) :] in exclude:
            continue
        desc = f"{describe}{p.description}"
        if p.per_channel:
            for i, ch in enumerate(CHANNELS):
                d = p.default[i] if isinstance(p.default, (list, tuple)) else p.default
                out.append(
                    p.renamed(
                        f"{p.name}_{ch}", default=float(d), per_channel=False, description=f"{desc}, {ch} channel"
                    )
                )
        elif p.optional:
            out.append(p.renamed(p.name, default=0.0, low=0.0, optional=False, description=f"{desc} (0 = unset)"))
        else:
            d = list(p.default) if isinstance(p.default, tuple) else p.default
            out.append(p.renamed(p.name, default=d, description=desc))
    return out


def ros_values(obj, prefix="", exclude=()):
    """Parameter values of a spec'd core object, named as ``ros_params`` names them."""
    out = {}
    for p in params_of(type(obj), prefix):
        key = p.name[len(prefix) :]
        if key in exclude:
            continue
        v = getattr(obj, key)
        if p.per_channel:
            for ch, x in zip(CHANNELS, v):
                out[f"{p.name}_{ch}"] = float(x)
        elif p.optional:
            out[p.name] = 0.0 if v is None else v
        else:
            out[p.name] = list(v) if isinstance(v, tuple) else v
    return out


def from_ros(cls, values, prefix=""):
    """Keyword arguments for ``cls`` from parameter values named as ``ros_params`` names them."""
    kw = {}
    for p in params_of(cls, prefix):
        key = p.name[len(prefix) :]
        if p.per_channel:
            names = [f"{p.name}_{ch}" for ch in CHANNELS]
            if all(n in values for n in names):
                kw[key] = [values[n] for n in names]
        elif p.name in values:
            v = values[p.name]
            kw[key] = (v or None) if p.optional else v
    return kw


# --- the vehicle: the scenario's 'vehicle' and 'actuators' keys ----------------------------------
DETECTOR_PARAMS = [q.renamed(q.name, read_only=True) for q in ros_params(DetectorSettings, "detector.")]


def _vehicle(who, drag):
    return [
        *ros_params(VehicleParams, "vehicle.", exclude=() if drag else ("drag",), describe=f"{who}: "),
        *ros_params(GeometrySpec, "vehicle."),
        Param(
            "vehicle.rotors.positions",
            [0.0],
            "custom geometry: x, y, z of each rotor in the body frame (FLU), 3 values per rotor",
            "m",
            -100.0,
            100.0,
            read_only=True,
        ),
        Param(
            "vehicle.rotors.km",
            [0.0],
            "custom geometry: signed k_m/k_f per rotor (> 0: spins clockwise seen from above)",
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
    v = from_ros(VehicleParams, values, "vehicle.")
    v.update(from_ros(GeometrySpec, values, "vehicle."))
    if v["geometry"] == "custom":
        pos = list(values["vehicle.rotors.positions"])
        if len(pos) % 3:
            raise ValueError(f"vehicle.rotors.positions: expected 3 values per rotor, got {len(pos)}")
        v["rotors"] = {
            "positions": [pos[i : i + 3] for i in range(0, len(pos), 3)],
            "km": list(values["vehicle.rotors.km"]),
        }
        v.pop("arm_length", None)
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


def vehicle_parameters(vehicle, drag=True):
    """Parameter values that rebuild ``vehicle`` (VehicleParams) in a node."""
    geo = vehicle.geometry
    out = ros_values(vehicle, "vehicle.", exclude=() if drag else ("drag",))
    if geo.name in PRESETS:
        arm, k = geo.preset_args
        out.update(ros_values(GeometrySpec(geo.name, arm, k), "vehicle."))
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
        out["actuators.thrust_min"] = [x if math.isfinite(x) else -1e4 for x in lo]
        out["actuators.thrust_max"] = [x if math.isfinite(x) else 1e4 for x in hi]
    out["actuators.time_constant"] = [r.time_constant for r in geo.rotors]
    return out


# --- the Qball-X4 ---------------------------------------------------------------------------------
MOTOR = ros_params(MotorParams, "motor.")
BATTERY = ros_params(BatteryParams, "battery.")


# --- the nodes ------------------------------------------------------------------------------------
def _exit_after(what):
    return Param(
        "exit_after_trial",
        3.0,
        f"started alone (ros2 run): the process ends this long after {what} (0 = keep running)",
        "s",
        0.0,
        3600.0,
        read_only=True,
    )


PLANT = [
    _exit_after("its trial ends and its recorders have the last step"),
    *ros_params(TrialSettings, exclude=("duration", "measurement")),
    Param(
        "mode",
        "lockstep",
        "lockstep: step when the period's command arrives; realtime: wall-clock timer",
        choices=("lockstep", "realtime"),
        read_only=True,
    ),
    Param("duration", 0.0, "stop after this much sim time (0 = run until shut down)", "s", 0.0, 1e6, read_only=True),
    Param(
        "position_box",
        0.0,
        "position control: the trial ends as diverged when the vehicle is further than this "
        "from the setpoint of reference.waypoints (0 = not checked)",
        "m",
        0.0,
        1e6,
        read_only=True,
    ),
    Param(
        "reference.waypoints",
        [0.0, 0.0, 0.0, 0.0, 0.0],
        "with position_box: the controller's waypoints, t (s), x, y, z (m, from the start), yaw (deg) per waypoint",
        "",
        -1e4,
        1e4,
        read_only=True,
    ),
    *_vehicle("plant", drag=True),
    *ros_params(InitialConditions, "initial."),
    Param(
        "wait_for_detector",
        False,
        "lockstep: start only once a fault_detector has announced itself on /quadftc/recorder_ready "
        "(it then sees every step, as the recorder does)",
        read_only=True,
    ),
    Param(
        "sensor.enabled",
        False,
        "a sensor model: /quadftc/odom carries the measurement (noise below, sensor faults of the "
        "schedule) and /quadftc/ground_truth the true state",
        read_only=True,
    ),
    *(q.renamed(q.name, read_only=True) for q in ros_params(SensorSettings, "sensor.")),
    Param(
        "disturbance.enabled",
        False,
        "wind, Dryden gusts and a centre of mass offset act on the vehicle (the values below; the scenario's "
        "'disturbance' section)",
        read_only=True,
    ),
    *ros_params(DisturbanceSettings, "disturbance."),
    Param(
        "command_timeout",
        0.05,
        "realtime: the ESC failsafe applies when the newest rotor command was computed for a state older "
        "than this (sim time since its stamp)",
        "s",
        1e-4,
        10.0,
    ),
    Param(
        "command_recovery",
        0.05,
        "realtime: commands must be fresh this long before the ESC failsafe releases (no chatter on a loaded machine)",
        "s",
        0.0,
        10.0,
    ),
    Param(
        "failsafe",
        "hover",
        "realtime, commands stale (ESC-like, the motors' own behaviour; the controller's failsafe.* is the "
        "autopilot's): hover thrust, zero thrust, or hold the last command",
        choices=("hover", "zero", "hold_last"),
    ),
    Param(
        "start_timeout",
        30.0,
        "wall time to wait for the controller and the fault schedule (and min_recorders) before the trial starts",
        "s",
        0.1,
        600.0,
    ),
    Param(
        "resend_period", 0.5, "lockstep: wall time without a command after which the state is re-sent", "s", 0.01, 60.0
    ),
    Param(
        "stall_timeout",
        10.0,
        "lockstep: wall time without a rotor command after which the trial is 'stalled' (WARN at half "
        "of it, ERROR and trial_status 'stalled' at it); it ends as failed after twice this",
        "s",
        0.1,
        3600.0,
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
    Param(
        "command_source",
        "",
        "the one node whose rotor commands the plant obeys (a name in the plant's namespace, or /ns/name); "
        "'' = the graph's own (controller, or qball_mapper with input pwm). Any other node publishing them "
        "fails the trial",
        read_only=True,
    ),
    *MOTOR,
    *BATTERY,
    Param("frame_id", "world", "odometry frame (ENU)", read_only=True),
    Param("child_frame_id", "base_link", "body frame (FLU)", read_only=True),
]

_ADAPTIVE = CONTROLLERS["adaptive"][1]
CONTROLLER = [
    _exit_after("the plant's trial_status says the trial ended"),
    Param(
        "controller_type",
        "lyapunov",
        "control law: Eq. 3-13 or the adaptive law of Ch. 5",
        choices=CONTROLLER_TYPES,
        read_only=True,
    ),
    *_vehicle("nominal (controller model)", drag=False),
    *ros_params(CONTROLLERS["lyapunov"][1], "lyapunov."),
    *ros_params(_ADAPTIVE, "adaptive.", exclude=("alpha_min", "alpha_max")),
    Param("adaptive.projection", False, "keep alpha_hat inside [alpha_min, alpha_max] (not in the thesis)"),
    Param("adaptive.alpha_min", 0.5, "projection lower bound", "", GAIN_LOW, GAIN_HIGH),
    Param("adaptive.alpha_max", 20.0, "projection upper bound", "", GAIN_LOW, GAIN_HIGH),
    Param(
        "reference_mode",
        "thesis",
        "thesis: z_r = initial + rate t, fixed angles (Ch. 3-6); position: hold and "
        "waypoints (reference.waypoints, position.*; a PoseStamped on /quadftc/reference overrides them); topic: "
        "z and angles from /quadftc/reference",
        choices=("thesis", "position", "topic"),
        read_only=True,
    ),
    Param(
        "time_origin",
        "zero",
        "t of the references: zero = the state's stamp (sim time from 0, so a restarted controller "
        "continues the same ramp); first_state = time since the first state this node received "
        "(for a vehicle whose odometry carries wall-clock stamps)",
        choices=("zero", "first_state"),
        read_only=True,
    ),
    *ros_params(ThesisReference, "reference."),
    Param(
        "reference.waypoints",
        [0.0, 0.0, 0.0, 0.0, 0.0],
        "position mode: t (s), x, y, z (m, from where control "
        "starts), yaw (deg) per waypoint, 5 values each; each holds from its time on, the first at t = 0",
        "",
        -1e4,
        1e4,
        read_only=True,
    ),
    *ros_params(PositionGains, "position."),
    *ros_params(FailsafeSettings, "failsafe."),
    *ros_params(RecoverySettings, "recovery."),
    Param(
        "use_rotor_health",
        True,
        "take /quadftc/rotor_health (an outside fault detector, ESC telemetry) into the allocator's belief: "
        "per rotor the lower of it and fault_source's",
        read_only=True,
    ),
    Param(
        "control_rate",
        1000.0,
        "the rate the plant asks for commands at (the recovery's discrete design)",
        "Hz",
        1.0,
        1e5,
        read_only=True,
    ),
    Param(
        "fault_source",
        "annunciated",
        "what the allocator is told of rotor faults: none; annunciated (the schedule's annunciated faults); "
        "detector (the controller's own fault detector, detector.*, the same as the fault_detector node's)",
        choices=FAULT_SOURCES,
        read_only=True,
    ),
    *DETECTOR_PARAMS,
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
        "wait_for_fault_schedule",
        False,
        "answer no state before /quadftc/fault_schedule has arrived (its "
        "annunciated effectiveness reaches the allocator from the exact step; set by quadftc trial)",
        read_only=True,
    ),
    Param("frame_id", "world", "expected odometry frame (ENU); states in another are refused", read_only=True),
    Param(
        "child_frame_id", "base_link", "expected twist frame (FLU body); states in another are refused", read_only=True
    ),
    Param(
        "state_timeout",
        1.0,
        "wall time without a state message after which the state is reported stale",
        "s",
        1e-3,
        600.0,
    ),
    Param(
        "live_gain_step",
        2.0,
        "a feedback gain set while the controller runs may be scaled by at most this factor per change "
        "(1/x .. x; a jump can destabilise the vehicle)",
        "",
        1.0,
        1e6,
        read_only=True,
    ),
    Param(
        "live_gain_interval",
        0.5,
        "sim time after a gain's change before that gain may change again (with live_gain_step 2: at most 4x a second)",
        "s",
        0.0,
        3600.0,
        read_only=True,
    ),
]

FAULT_INJECTOR = [
    _exit_after("the plant's trial_status says the trial ended"),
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
    Param(
        "max_events",
        10000,
        "fault events the schedule holds; a command beyond it is refused with 'schedule full'",
        "",
        1,
        100000,
        read_only=True,
    ),
    Param(
        "publish_period",
        0.01,
        "the schedule is republished at most this often while commands arrive (a burst becomes one "
        "update; every command is still answered at once)",
        "s",
        0.0,
        1.0,
        read_only=True,
    ),
]

QBALL_MAPPER = [
    _exit_after("the plant's trial_status says the trial ended"),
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

FAULT_DETECTOR = [
    _exit_after("the plant's trial_status says the trial ended"),
    *_vehicle("nominal (detector model)", drag=False),
    *DETECTOR_PARAMS,
    Param(
        "publish_every",
        20,
        "publish the estimates every this many steps (and at each detection)",
        "",
        1,
        1000000,
        read_only=True,
    ),
    Param(
        "min_subscribers",
        0,
        "announce readiness on /quadftc/recorder_ready once /quadftc/odom and /quadftc/rotor_cmd have "
        "publishers and its outputs this many subscribers (a lockstep plant then counts it as a recorder)",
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
    Param(
        "figures",
        False,
        "after the trial, draw the run folder's figures (the folder of metrics_file, whose bag is bag/) from the bag",
        read_only=True,
    ),
    Param(
        "keep_trace",
        False,
        "keep the bytes of every topic the figures read (on quad_x 0.4 kB a step beyond the 0.8 kB of state and "
        "reference kept anyway) and assemble the whole trace from them after the trial, as the bag reader would: "
        "figures drawn in this process (the figures parameter, a composed graph) need not read the bag back",
        read_only=True,
    ),
    Param(
        "views_rate",
        30.0,
        "write /tf (world -> base_link) and /quadftc/markers (rotor thrust arrows, reference, path) into the bag "
        "this many times per simulated second, for rviz2 and Foxglove (0 = none)",
        "Hz",
        0.0,
        1000.0,
        read_only=True,
    ),
]

VIEWER = [
    Param("rate", 5.0, "samples shown per simulated second, per vehicle", "Hz", 0.1, 1000.0, read_only=True),
    Param(
        "wall_rate",
        5.0,
        "at most this many samples per wall second, per vehicle (a trial faster than real time: the browser keeps "
        "up; a software-rendering browser on 2 cores took about 5)",
        "Hz",
        0.1,
        1000.0,
        read_only=True,
    ),
    Param("web_port", 9090, "port of the web viewer (open http://127.0.0.1:PORT)", "", 1024, 65535, read_only=True),
    Param("grpc_port", 9091, "port of the viewer's data stream (gRPC)", "", 1024, 65535, read_only=True),
    Param("save", "", "also write the view to this .rrd file ('' = none)", read_only=True),
    Param(
        "namespaces",
        [""],
        "the vehicles to show: one ROS namespace each ('' = the root: /quadftc/...), e.g. ['uav1', 'uav2']",
        read_only=True,
    ),
]

VIEWS = [
    Param("rate", 30.0, "views (/tf, /quadftc/markers) per simulated second", "Hz", 0.1, 1000.0, read_only=True),
    Param(
        "path_points",
        600,
        "how many of the newest views' positions the path marker shows",
        "",
        2,
        100000,
        read_only=True,
    ),
]

NODES = {
    "plant": PLANT,
    "controller": CONTROLLER,
    "fault_injector": FAULT_INJECTOR,
    "qball_mapper": QBALL_MAPPER,
    "recorder": RECORDER,
    "viewer": VIEWER,
    "views": VIEWS,
}


def group(values, prefix):
    """The parameters under ``prefix`` ('motor.', 'battery.') with it stripped: the keyword
    arguments of the core's parameter classes."""
    return {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}


def gains_from(controller_type, values):
    """The controller's gains from its parameter values (the scenario's constructor validates)."""
    cls = CONTROLLERS[controller_type][1]
    kw = from_ros(cls, values, f"{controller_type}.")
    if controller_type == "adaptive":
        proj = values["adaptive.projection"]
        kw["alpha_min"] = values["adaptive.alpha_min"] if proj else None
        kw["alpha_max"] = values["adaptive.alpha_max"] if proj else None
    return cls(**kw)


def waypoints_from_param(values):
    """A WaypointReference from reference.waypoints (t, x, y, z, yaw_deg per waypoint)."""
    v = list(values)
    if not v or len(v) % 5:
        raise ValueError(f"reference.waypoints: expected 5 values per waypoint (t, x, y, z, yaw_deg), got {len(v)}")
    return WaypointReference([Waypoint(v[i], tuple(v[i + 1 : i + 4]), v[i + 4]) for i in range(0, len(v), 5)])


def detector_parameters(scenario):
    """The fault_detector's parameters for ``scenario``'s vehicle (and its detector settings)."""
    return {
        **vehicle_parameters(scenario.vehicle, drag=False),
        **ros_values(scenario.detector or DetectorSettings(), "detector."),
    }


def scenario_parameters(scenario):
    """Per-node parameter values that make the nodes run ``scenario`` (for --params-file)."""
    plant = {
        **ros_values(scenario.settings, exclude=("duration", "measurement")),
        "mode": "lockstep",
        "duration": scenario.duration,
        **vehicle_parameters(scenario.vehicle),
        **ros_values(scenario.initial, "initial."),
    }
    ctrl = {
        "controller_type": scenario.controller_type,
        **vehicle_parameters(scenario.vehicle, drag=False),
        "reference_mode": scenario.reference_mode,
    }
    if scenario.reference_mode == "position":
        ctrl["reference.waypoints"] = [
            x for w in scenario.reference.waypoints for x in (w.time, *w.position, w.yaw_deg)
        ]
        plant["reference.waypoints"], plant["position_box"] = ctrl["reference.waypoints"], POSITION_BOX
        ctrl.update(ros_values(scenario.position_gains, "position."))
    else:
        ctrl.update(ros_values(scenario.reference, "reference."))
    if scenario.failsafe is not None:
        ctrl.update(ros_values(scenario.failsafe, "failsafe."))
    if scenario.recovery is not None:
        ctrl.update(ros_values(scenario.recovery, "recovery."))
    ctrl["control_rate"] = scenario.control_rate
    ctrl["fault_source"] = scenario.fault_source
    if scenario.detector is not None:
        ctrl.update(ros_values(scenario.detector, "detector."))
    if scenario.sensor is not None:
        plant["sensor.enabled"] = True
        plant.update(ros_values(scenario.sensor, "sensor."))
    if scenario.disturbance is not None:
        plant["disturbance.enabled"] = True
        plant.update(ros_values(scenario.disturbance, "disturbance."))
    g = scenario.gains
    ctrl.update(ros_values(g, f"{scenario.controller_type}.", exclude=("alpha_min", "alpha_max")))
    if scenario.controller_type == "adaptive" and (g.alpha_min is not None or g.alpha_max is not None):
        ctrl["adaptive.projection"] = True
        ctrl["adaptive.alpha_min"] = g.alpha_min if g.alpha_min is not None else GAIN_LOW
        ctrl["adaptive.alpha_max"] = g.alpha_max if g.alpha_max is not None else GAIN_HIGH
    out = {"plant": plant, "controller": ctrl, "fault_injector": {"scenario": scenario.source}}
    if scenario.detector is not None:
        out["fault_detector"] = detector_parameters(scenario)
    if scenario.qball is not None:
        q = scenario.qball
        motor = {f"motor.{k}": float(v) for k, v in vars(q.motor).items()}
        plant["input"] = "pwm"
        plant.update(motor)
        plant.update({f"battery.{k}": v for k, v in vars(q.battery).items()})
        out["qball_mapper"] = {"compensation": q.compensation, **motor}
    return out
