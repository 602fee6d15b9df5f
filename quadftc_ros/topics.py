"""Topic names, message types, QoS and units: the package's ROS interface in one place.

(name, message type, QoS, publisher, rate, units). QoS 'reliable' = reliable, volatile, keep
last 10000; 'latched' = reliable, transient local, keep last 1 (late joiners get the last value).
"""

CLOCK = "/clock"
ODOM = "/quadftc/odom"
GROUND_TRUTH = "/quadftc/ground_truth"
WIND = "/quadftc/wind"
EULER = "/quadftc/euler"
ROTOR_CMD = "/quadftc/rotor_cmd"
ROTOR_THRUST = "/quadftc/rotor_thrust"
CONTROL = "/quadftc/control"
REFERENCE = "/quadftc/reference"
REFERENCE_ACTIVE = "/quadftc/reference_active"
LYAPUNOV = "/quadftc/lyapunov"
ESTIMATES = "/quadftc/adaptive_estimates"
FAULT_COMMAND = "/quadftc/fault_command"
FAULT_RESULT = "/quadftc/fault_command_result"
FAULT_SCHEDULE = "/quadftc/fault_schedule"
FAULT_APPLIED = "/quadftc/fault_applied"
ROTOR_HEALTH = "/quadftc/rotor_health"
CONTROLLER_MODE = "/quadftc/controller_mode"
EFFECTIVENESS = "/quadftc/actuator_effectiveness"
EFFECTIVENESS_ESTIMATE = "/quadftc/effectiveness_estimate"
FAULT_DETECTION = "/quadftc/fault_detection"
TRIAL_STATUS = "/quadftc/trial_status"
RECORDER_READY = "/quadftc/recorder_ready"
RECORDER_PROGRESS = "/quadftc/recorder_progress"
DIAGNOSTICS = "/diagnostics"
BATTERY = "/quadftc/battery"
ROTOR_PWM = "/quadftc/rotor_pwm"
EQUIVALENT_EFFECTIVENESS = "/quadftc/equivalent_effectiveness"

VEHICLE = "/quadftc/vehicle"
TF = "/tf"
MARKERS = "/quadftc/markers"
SATURATION = "/quadftc/saturation"

TOPICS = [
    # name, type, qos, publisher, rate, units / content
    (CLOCK, "rosgraph_msgs/msg/Clock", "reliable", "plant", "every control step", "sim time; the one clock source"),
    (
        ODOM,
        "nav_msgs/msg/Odometry",
        "reliable",
        "plant",
        "every control step",
        "pose in 'world' (ENU, m, quaternion x-y-z-w), twist in 'base_link' (m/s, body rates rad/s)",
    ),
    (
        EULER,
        "geometry_msgs/msg/Vector3Stamped",
        "reliable",
        "plant",
        "every control step",
        "roll, pitch, yaw (ZYX) in rad, for plotting",
    ),
    (
        ROTOR_THRUST,
        "sensor_msgs/msg/JointState",
        "reliable",
        "plant",
        "every control step",
        "effort = thrust each rotor actually produced over the last step, N; names rotor_1..rotor_N",
    ),
    (
        GROUND_TRUTH,
        "nav_msgs/msg/Odometry",
        "reliable",
        "plant (with a sensor model)",
        "every control step",
        "the true state, as /quadftc/odom carries it, when a sensor model puts noise or sensor faults on "
        "/quadftc/odom (what the controller sees); the metrics are computed from it",
    ),
    (
        WIND,
        "geometry_msgs/msg/Vector3Stamped",
        "reliable",
        "plant (with wind or gusts)",
        "every control step",
        "the air's velocity at the vehicle over the coming step (mean wind plus gusts), world frame, m/s",
    ),
    (
        VEHICLE,
        "std_msgs/msg/String",
        "latched",
        "plant",
        "once",
        "JSON of the plant's rotor geometry (preset, positions, spin directions, k_m/k_f, limits); the "
        "controller refuses to command a plant whose rotor count differs from its own geometry",
    ),
    (
        TF,
        "tf2_msgs/msg/TFMessage",
        "reliable",
        "views (live, where tf2_msgs is installed; the recorder writes it into the bag in any case)",
        "views_rate of sim time (30 Hz)",
        "world -> base_link (REP-105; the frames of /quadftc/odom, the true state where a sensor model is on): "
        "the body's pose for rviz2 and Foxglove",
    ),
    (
        MARKERS,
        "visualization_msgs/msg/MarkerArray",
        "reliable",
        "views (live; the recorder writes it into the bag in any case)",
        "views_rate of sim time (30 Hz)",
        "ids 0..N-1 rotor thrust arrows in base_link (0.05 m/N, coloured by share of the thrust range, grey "
        "once failed), N the arms, N+1 the path flown, N+2 the reference (world)",
    ),
    (
        ROTOR_CMD,
        "sensor_msgs/msg/JointState",
        "reliable",
        "controller",
        "per state message",
        "effort = thrust commanded per rotor (b_i w_i^2 with nominal b_i), N; names rotor_1..rotor_N",
    ),
    (
        CONTROL,
        "geometry_msgs/msg/WrenchStamped",
        "reliable",
        "controller",
        "per state message",
        "the wrench asked for: force.z = total thrust (N), torque = body moments (N m)",
    ),
    (
        REFERENCE,
        "geometry_msgs/msg/PoseStamped",
        "reliable",
        "user",
        "any",
        "reference_mode=position: a setpoint, position (m, from where control started) and the yaw of the "
        "orientation, held until the next; reference_mode=topic: position.z (m) and orientation (ZYX Euler "
        "from the quaternion); derivatives taken as zero",
    ),
    (
        REFERENCE_ACTIVE,
        "geometry_msgs/msg/PoseStamped",
        "reliable",
        "controller",
        "per state message",
        "what the controller tracked: position (m; x, y NaN under the thesis' reference) and orientation "
        "(its roll, pitch and yaw references)",
    ),
    (
        SATURATION,
        "std_msgs/msg/Float64MultiArray",
        "reliable",
        "controller (rotor limits set)",
        "per state message",
        "per rotor 1 = at a limit, 0 = not; then the wrench shortfall u1 (N), u2..u4; then the fraction of "
        "the yaw demand kept",
    ),
    (
        LYAPUNOV,
        "sensor_msgs/msg/JointState",
        "reliable",
        "controller",
        "per state message",
        "name ['V'], position = the controller's Lyapunov function (tracking part for the adaptive law), "
        "stamped with the control step",
    ),
    (
        ESTIMATES,
        "sensor_msgs/msg/JointState",
        "reliable",
        "controller (adaptive)",
        "per state message",
        "names alpha_hat_z, _roll, _pitch, _yaw; position = the estimates of 1/b*, dimensionless, stamped "
        "with the control step",
    ),
    (
        FAULT_COMMAND,
        "std_msgs/msg/String",
        "reliable",
        "user",
        "any",
        "a JSON or YAML fault command (docs/faults.md)",
    ),
    (
        ROTOR_HEALTH,
        "sensor_msgs/msg/JointState",
        "reliable",
        "user",
        "any",
        "rotor effectiveness as an outside fault detector (or ESC telemetry) believes it: name rotor_1..rotor_N "
        "(any subset), position = effectiveness 0..1; header.stamp = the sim time it holds from (0: at once); "
        "the controller's allocator and spin recovery take, per rotor, the lower of it and fault_source's belief",
    ),
    (
        FAULT_RESULT,
        "std_msgs/msg/String",
        "reliable",
        "fault_injector",
        "per command",
        "JSON {accepted, reason, command, time}",
    ),
    (
        FAULT_SCHEDULE,
        "std_msgs/msg/Float64MultiArray",
        "latched",
        "fault_injector",
        "on change",
        "rows [t (integer ns), b1..bN, b*1..b*4, mass_scale, inertia_scale, k1..kN, then per rotor its mode "
        "(0 normal, 1 stuck, 2 float) and 3 parameters (stuck thrust N or -1 = held; float low N, high N, "
        "seed), then per rotor its ramp (start ns, end ns, from b, annunciated; 0 0 1 0 = none)]: the fault "
        "state from time t on (the plant applies b, b*, the scales, modes and ramps); k = the rotor "
        "effectiveness annunciated to the controller (1 where faults are silent), which its allocator uses "
        "from time t on; the layout label names every column",
    ),
    (
        FAULT_APPLIED,
        "std_msgs/msg/Float64MultiArray",
        "latched",
        "plant",
        "on change",
        "the fault schedule as the plant applies it (same rows): the plant is the judge of time, so a "
        "change requested for a step it has already taken is applied at its next step and listed here "
        "at that time; the controller, the recorder and the metrics use this one",
    ),
    (
        EFFECTIVENESS,
        "std_msgs/msg/Float64MultiArray",
        "latched",
        "plant",
        "on change",
        "true rotor effectiveness b1..bN from the step it applies on (at each switch of the fault timeline; a ramp "
        "is listed at its start), dimensionless",
    ),
    (
        TRIAL_STATUS,
        "std_msgs/msg/String",
        "latched",
        "plant",
        "on change",
        "JSON {state: waiting|running|finished|diverged, step, t}",
    ),
    (
        BATTERY,
        "sensor_msgs/msg/BatteryState",
        "reliable",
        "plant (input=pwm)",
        "every control step",
        "Qball battery: measured voltage (V), current (A, negative = discharging), percentage = state of charge",
    ),
    (
        ROTOR_PWM,
        "sensor_msgs/msg/JointState",
        "reliable",
        "qball_mapper",
        "per rotor command",
        "effort = PWM duty per rotor in [pwm_min, pwm_max], dimensionless; the plant's input when input=pwm",
    ),
    (
        EQUIVALENT_EFFECTIVENESS,
        "std_msgs/msg/Float64MultiArray",
        "reliable",
        "qball_mapper",
        "per rotor command",
        "thrust the duties give at the measured voltage / thrust commanded, per rotor (battery sag as partial loss)",
    ),
    (
        EFFECTIVENESS_ESTIMATE,
        "std_msgs/msg/Float64MultiArray",
        "reliable",
        "fault_detector",
        "every publish_every steps and at each detection",
        "estimated rotor effectiveness b1..bN, dimensionless (core/faults/detection.py)",
    ),
    (
        FAULT_DETECTION,
        "std_msgs/msg/String",
        "latched",
        "fault_detector",
        "at start, at each detection, and every 100 control steps after the first",
        "JSON list of the detections so far: rotor (1..N), kind (loss, failure or stuck), time (s), estimate",
    ),
    (
        CONTROLLER_MODE,
        "std_msgs/msg/String",
        "latched",
        "controller",
        "at start, on change, and every 100 control steps while a mode is engaged",
        "JSON of the modes the controller's failsafe and spin recovery have engaged (only those configured): "
        "failsafe {engaged_at s, reason, mode, landed_at s (mode land)}, recovery {engaged_at s, reason, mode}; "
        "null while not engaged; the recorder puts them in the trial JSON",
    ),
    (
        RECORDER_READY,
        "std_msgs/msg/String",
        "latched",
        "recorder, fault_detector",
        "once",
        "JSON list of the per-step topics whose publishers the recorder (or the fault detector) has matched; "
        "a lockstep plant with min_recorders > 0 starts only after that many",
    ),
    (
        RECORDER_PROGRESS,
        "std_msgs/msg/Int64",
        "reliable",
        "recorder",
        "every 100 states",
        "stamp (ns) of the newest state received; a lockstep plant with min_recorders > 0 stays within "
        "recorder_window steps of it",
    ),
    (
        DIAGNOSTICS,
        "diagnostic_msgs/msg/DiagnosticArray",
        "reliable",
        "all nodes",
        "1 Hz and on events",
        "node health: stale state, failsafe, refused commands, saturation",
    ),
]


# Who subscribes to what (the publisher is the table's fourth column). With the table, this is the
# graph's access-control policy (quadftc_ros/security.py); a test holds both to what the running
# nodes really create. "recorder" records every topic of the table but the user's inputs' answers.
SUBSCRIBERS = {
    CLOCK: ("fault_injector",),
    ODOM: ("controller", "recorder", "fault_detector", "views"),
    GROUND_TRUTH: ("recorder", "views"),
    WIND: ("recorder",),
    ROTOR_THRUST: ("recorder", "views"),
    VEHICLE: ("controller", "recorder", "views"),
    ROTOR_CMD: ("plant", "qball_mapper", "recorder", "fault_detector"),
    CONTROL: ("recorder",),
    REFERENCE: ("controller",),
    REFERENCE_ACTIVE: ("recorder", "views"),
    SATURATION: ("recorder",),
    LYAPUNOV: ("recorder",),
    ESTIMATES: ("recorder",),
    FAULT_COMMAND: ("fault_injector",),
    FAULT_RESULT: ("recorder",),
    FAULT_SCHEDULE: ("plant", "recorder"),
    FAULT_APPLIED: ("controller", "recorder"),
    ROTOR_HEALTH: ("controller", "recorder"),
    CONTROLLER_MODE: ("recorder",),
    EFFECTIVENESS: ("recorder", "views"),
    EFFECTIVENESS_ESTIMATE: ("recorder",),
    FAULT_DETECTION: ("recorder",),
    TRIAL_STATUS: ("controller", "fault_injector", "qball_mapper", "recorder", "fault_detector"),  # they end with it
    BATTERY: ("qball_mapper", "recorder"),
    ROTOR_PWM: ("plant", "recorder"),
    EQUIVALENT_EFFECTIVENESS: ("recorder",),
    RECORDER_READY: ("plant",),
    RECORDER_PROGRESS: ("plant",),
    DIAGNOSTICS: ("recorder",),
}
NODE_NAMES = ("plant", "controller", "fault_injector", "qball_mapper", "recorder", "fault_detector", "views")


def publishers_of(row):
    """Node names that publish a TOPICS row's topic ('all nodes', 'plant (input=pwm)', 'user')."""
    who = row[3].split(" (")[0]
    return NODE_NAMES if who == "all nodes" else () if who == "user" else tuple(who.split(", "))


def rel(topic):
    """A topic name relative to the node's namespace ('/quadftc/odom' -> 'quadftc/odom'), so
    `--ros-args -r __ns:=/uav1` moves a whole trial graph to /uav1/... and several vehicles share
    one ROS graph. /diagnostics stays global (the aggregator's topic); the topic table, the bags and
    the analysis keep the canonical absolute names."""
    return topic if topic == "/diagnostics" else topic.lstrip("/")
