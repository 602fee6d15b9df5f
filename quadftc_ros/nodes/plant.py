"""plant: the simulated quadrotor and the one /clock source.

lockstep: publishes the state at t_k, waits for the rotor command stamped t_k, advances one
control period, repeats; a trial is then deterministic whatever the machine load.
realtime: once the controller and the schedule are there, a wall-clock timer at the control rate
steps with the newest command; if commands go stale the configured (ESC-like) failsafe applies;
the 1 Hz /diagnostics status carries the loop's jitter, missed deadlines, real-time factor, command
age and the failsafe's history.
"""

import json
import math
import re
import time

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState, JointState
from std_msgs.msg import Float64MultiArray, Int64, String

from .. import topics as T
from ..core.faults.sensors import Sensor, SensorSettings
from ..core.sim.plant import Plant
from ..core.vehicle.disturbance import DisturbanceSettings
from ..core.vehicle.model import TrueState
from ..core.vehicle.state import odometry_values
from ..qball.battery import BatteryParams
from ..qball.motor import MotorParams
from ..qball.powertrain import Powertrain
from ..topics import rel
from . import wire
from .conversions import (
    battery_message,
    euler_message,
    labelled_array,
    rotor_values_of,
    schedule_message,
    timeline_from_message,
    vector_message,
)
from .diagnostics import Diagnostics, LogLimiter, Waiting
from .looptiming import LoopTiming
from .parameters import ParameterTable
from .qos import LATCHED, LATCHED_MANY, RELIABLE
from .runtime import EndWithTrial, OneSource, node_fqn, second_sources, spin_nodes, steady_timer
from .specs import PLANT, build_vehicle, from_ros, group, waypoints_from_param


def _check(values):
    if values["motor.pwm_min"] >= values["motor.pwm_max"]:
        return "motor.pwm_min must be below motor.pwm_max"
    try:
        vehicle = build_vehicle(values, "plant")
    except ValueError as exc:
        return str(exc)
    source = values["command_source"]
    if source and not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)*/?[A-Za-z_][A-Za-z0-9_]*", source):
        return f"command_source must be a ROS node name (letters, digits, '_', '/' between names), got {source!r}"
    if values["input"] == "pwm" and vehicle.geometry.count != 4:
        return f"input 'pwm' drives the Qball-X4's 4 motors; the geometry has {vehicle.geometry.count} rotors"
    return None


class PlantNode(Node):
    def __init__(self, **kwargs):
        super().__init__("plant", **kwargs)
        if self.get_parameter("use_sim_time").value:
            raise ValueError(
                "parameter use_sim_time: the plant is the clock (it publishes /clock); it cannot run on sim time"
            )
        self.table = ParameterTable(self, PLANT, extra_check=_check)
        p = self.table.values()
        self.model = p["model"]
        vehicle = self.vehicle = build_vehicle(p, "plant")
        self.rotor_names = vehicle.geometry.names
        att = [math.radians(a) for a in p["initial.attitude_deg"]]
        rates = [math.radians(a) for a in p["initial.rates_deg"]]
        s = TrueState.initial(p["initial.position"], p["initial.velocity"], att, rates, self.model)
        self.input = p["input"]
        powertrain = None
        if self.input == "pwm":
            powertrain = Powertrain(BatteryParams(**group(p, "battery.")), MotorParams(**group(p, "motor.")))
        dt_ns = int(round(1e9 / p["control_rate"]))
        self.sim = Plant(
            vehicle,
            self.model,
            p["physics_substeps"],
            p["uncertainty_reading"],
            state=s,
            ground=p["ground"],
            ground_friction=p["ground_friction"],
            powertrain=powertrain,
            dt_ns=dt_ns,
            setpoints=waypoints_from_param(p["reference.waypoints"]) if p["position_box"] > 0 else None,
            position_box=p["position_box"],
            disturbance=(
                DisturbanceSettings(**from_ros(DisturbanceSettings, p, "disturbance."))
                if p["disturbance.enabled"]
                else None
            ),
        )
        self.steps = int(round(p["duration"] * 1e9 / dt_ns)) if p["duration"] > 0 else None
        self.mode = p["mode"]
        self.frame_id, self.child_frame_id = p["frame_id"], p["child_frame_id"]
        self.have_schedule = not p["wait_for_fault_schedule"]

        self.pub_clock = self.create_publisher(Clock, rel(T.CLOCK), RELIABLE)
        self.pub_odom = self.create_publisher(Odometry, rel(T.ODOM), RELIABLE)
        self.pub_euler = self.create_publisher(Vector3Stamped, rel(T.EULER), RELIABLE)
        self.pub_thrust = self.create_publisher(JointState, rel(T.ROTOR_THRUST), RELIABLE)
        self.pub_status = self.create_publisher(String, rel(T.TRIAL_STATUS), LATCHED)
        self.pub_vehicle = self.create_publisher(String, rel(T.VEHICLE), LATCHED)
        self.pub_vehicle.publish(String(data=json.dumps(vehicle.geometry.describe())))
        self.pub_applied = self.create_publisher(Float64MultiArray, rel(T.FAULT_APPLIED), LATCHED)
        self.pub_applied.publish(schedule_message(self.sim.timeline))
        # the true rotor effectiveness, from the fault state the plant applies (the one that knows)
        self.pub_eff = self.create_publisher(Float64MultiArray, rel(T.EFFECTIVENESS), LATCHED)
        self.diag = Diagnostics(self, "plant")
        self.log = LogLimiter(self)
        self._publish_effectiveness(self.sim.fault_now())
        self.pub_battery = (
            self.create_publisher(BatteryState, rel(T.BATTERY), RELIABLE) if self.input == "pwm" else None
        )
        self._cmd_topic = T.ROTOR_PWM if self.input == "pwm" else T.ROTOR_CMD
        self._cmd_sub = self.create_subscription(JointState, rel(self._cmd_topic), self._on_command, RELIABLE, raw=True)
        source = p["command_source"] or ("qball_mapper" if self.input == "pwm" else "controller")
        self._cmd_forged = False
        self._cmd_source = OneSource(
            self, self._cmd_sub, source if source.startswith("/") else node_fqn(self.get_namespace(), source)
        )
        self.create_subscription(Float64MultiArray, rel(T.FAULT_SCHEDULE), self._on_schedule, LATCHED)
        self._recorders_ready = 0
        self._recorder_ns = 0  # newest state stamp the recorder reports having received
        # Read-only, so read once: this check runs every step (get_parameter is not cheap).
        self._window_ns = p["recorder_window"] * dt_ns if self.mode == "lockstep" and p["min_recorders"] > 0 else None
        self._held = False
        self._detector_waited = 1 if p["wait_for_detector"] else 0  # read-only: it must see every step too
        # several announce (the recorder, the fault detector): a reader keeping one would lose all but the last
        self.create_subscription(String, rel(T.RECORDER_READY), self._on_recorder_ready, LATCHED_MANY)
        self.create_subscription(Int64, rel(T.RECORDER_PROGRESS), self._on_recorder_progress, RELIABLE)

        self.phase = "waiting"
        self.waiting = Waiting(self)
        self.exit_code = 0
        self.on_done = None  # set by spin_nodes: ends the process (start timeout)
        self.on_trial_end = None  # set by spin_nodes when the plant is alone in its process
        self.end = EndWithTrial(self, watch_status=False, ready=self._recorders_caught_up)
        self._running_wall = None
        self.done = False
        self._last_progress = time.monotonic()
        self._last_resend = 0.0
        self._stall_warned = False
        self._started_wall = time.monotonic()
        self._latest_cmd = None
        self._latest_cmd_ns = None  # stamp of the newest command: the state time it was computed for
        self._fresh_since_ns = None  # sim time since which commands have been fresh (failsafe release)
        self._arming = 0  # realtime ticks before the first command
        self._failsafe_log = []  # [start s, end s or None, reason] of each engagement
        self.timing = LoopTiming(dt_ns * 1e-9)
        # Per-step messages packed into fixed layouts (wire.py): rclpy's conversion of an Odometry
        # costs more than the step's physics.
        self._odom_out = wire.OdometryWriter(self.frame_id, self.child_frame_id)
        # with a sensor model /quadftc/odom carries the measurement (as /odom on a robot) and the
        # true state goes out on /quadftc/ground_truth
        self.sensor = None
        if p["sensor.enabled"]:
            settings = SensorSettings(**from_ros(SensorSettings, p, "sensor."))
            self.sensor = Sensor(settings, dt_ns * 1e-9, vehicle.gravity)
            self.pub_truth = self.create_publisher(Odometry, rel(T.GROUND_TRUTH), RELIABLE)
            self._truth_out = wire.OdometryWriter(self.frame_id, self.child_frame_id)
        # with wind, the air's velocity each step (the gusts are seeded draws: the bag keeps them)
        self.pub_wind = self.create_publisher(Vector3Stamped, rel(T.WIND), RELIABLE) if self.sim.air else None
        self._wind_msg = Vector3Stamped()
        self._sensor_fault_said = False
        self._thrust_out = wire.JointStateWriter(self.rotor_names)
        self._clock_out = wire.ClockWriter()
        self._euler_msg = Vector3Stamped()
        self._euler_wanted = False  # /quadftc/euler is for plotting: published while someone listens
        self._battery_msg = BatteryState()
        self._status("waiting")
        steady_timer(self, 0.05, self._watch)
        if self.mode == "realtime":
            steady_timer(self, dt_ns * 1e-9, self._realtime_tick)
        steady_timer(self, 1.0, self._diagnostics_tick)

    # -- publishing -------------------------------------------------------------------------
    def _status(self, phase, reason=None):
        self.phase = phase
        info = {"state": phase, "step": self.sim.step_index, "t": self.sim.t_ns / 1e9, "t_ns": self.sim.t_ns}
        if phase == "running":
            self._running_wall = self._running_wall or time.monotonic()
        elif self._running_wall is not None:
            info["wall_running"] = time.monotonic() - self._running_wall  # s of wall time spent stepping
        if reason:
            info["reason"] = reason
        self.pub_status.publish(String(data=json.dumps(info)))

    def _publish_effectiveness(self, fault, changed=False):
        b = fault.rotor_effectiveness
        self.pub_eff.publish(labelled_array(b, ",".join(f"b{i + 1}" for i in range(len(b)))))
        if changed:
            values = {"rotor_effectiveness": list(b), "channel_effectiveness": list(fault.channel_effectiveness)}
            values.update(mass_scale=fault.mass_scale, inertia_scale=fault.inertia_scale)
            self.diag.publish("ok" if fault.nominal else "warn", "fault state changed", values, stamp_ns=self.sim.t_ns)

    def _publish_state(self):
        t_ns = self.sim.t_ns
        s = self.sim.state
        fault = self.sim.fault_now()
        if self.sim.cursor.changed:  # a switch of the timeline at this step (not every step of a ramp)
            self._publish_effectiveness(fault, changed=True)
        # the state first: the controller computes while the rest goes out (the Qball mapper pairs
        # the battery reading with the command by stamp, so its order does not matter)
        if self.sensor is None:
            self.pub_odom.publish(self._odom_out.pack(t_ns, *odometry_values(s)))
            if not self._sensor_fault_said and fault.sensors is not None:
                self._sensor_fault_said = True
                self.log("error", "sensor faults ignored: this plant has no sensor model (parameter sensor.enabled)")
        else:
            measured = self.sensor.measure(self.sim.step_index, t_ns, s, fault)
            self.pub_odom.publish(self._odom_out.pack(t_ns, *measured))
            self.pub_truth.publish(self._truth_out.pack(t_ns, *odometry_values(s)))
        self.pub_clock.publish(self._clock_out.pack(t_ns))
        self.pub_thrust.publish(self._thrust_out.pack(t_ns, self.sim.last_thrust))
        if self.pub_battery is not None:
            self.pub_battery.publish(battery_message(t_ns, self.sim.powertrain, self._battery_msg))
        if self._euler_wanted:
            self.pub_euler.publish(euler_message(t_ns, s, self.frame_id, self._euler_msg))
        if self.pub_wind is not None:
            self.pub_wind.publish(vector_message(t_ns, self.sim.air.velocity, self.frame_id, self._wind_msg))

    # -- inputs -----------------------------------------------------------------------------
    def _on_schedule(self, msg):
        try:
            timeline = timeline_from_message(msg, len(self.rotor_names))
        except ValueError as exc:
            self.get_logger().error(f"ignored fault schedule: {exc}")
            self.diag.publish("error", f"ignored fault schedule: {exc}", stamp_ns=self.sim.t_ns)
            return
        late = self.sim.set_timeline(timeline)
        self.pub_applied.publish(schedule_message(self.sim.timeline))
        self._publish_effectiveness(self.sim.fault_now())
        self.have_schedule = True
        for requested_ns, applied_ns in late:
            steps = -(-(applied_ns - requested_ns) // self.sim.dt_ns)
            msg = (
                f"fault change requested for t={requested_ns * 1e-9:.6f} s arrived after that step; "
                f"applied at t={applied_ns * 1e-9:.6f} s ({steps} step(s) late, recorded so on {T.FAULT_APPLIED})"
            )
            self.log("warning", msg)
            self.diag.publish("warn", msg, stamp_ns=self.sim.t_ns)

    def _on_recorder_ready(self, msg):
        self._recorders_ready += 1

    def _on_command(self, data):
        if self._forged_commands():
            return
        try:
            t_ns, names, effort = wire.decode_joint_state(data)  # the numbers without building message objects
        except Exception as exc:  # noqa: BLE001 - forged bytes on the topic must not end the plant
            self.log("warning", f"ignored rotor command: malformed message ({type(exc).__name__})")
            return
        try:
            values = rotor_values_of(effort, names, self.rotor_names)
        except ValueError as exc:
            if (
                self.mode == "lockstep"
                and self.phase == "running"
                and t_ns == self.sim.t_ns
                and len(effort) == len(self.rotor_names)
                and not all(map(math.isfinite, effort))
            ):
                self._finish("diverged", "non-finite control")
                return
            self.get_logger().warning(f"ignored rotor command: {exc}")
            self.diag.publish("warn", f"ignored rotor command: {exc}", stamp_ns=self.sim.t_ns)
            return
        if self.mode == "realtime":
            if self._latest_cmd_ns is None or t_ns >= self._latest_cmd_ns:  # the newest state's answer wins
                self._latest_cmd, self._latest_cmd_ns = values, t_ns
            return
        if self.phase not in ("running", "stalled") or t_ns != self.sim.t_ns:
            return  # a late duplicate of an earlier step
        if self.phase == "stalled":
            self._status("running", "commands resumed")
            self.log("info", "rotor commands resumed: trial running again")
            self.diag.publish("ok", "rotor commands resumed", stamp_ns=self.sim.t_ns)
        self._stall_warned = False
        self._advance(values)
        self._last_progress = time.monotonic()

    def _forged_commands(self, force=False):
        """True (and the trial failed) when a node other than the command source publishes rotor
        commands: its messages cannot be told from the controller's, so none is obeyed any more."""
        if self.phase not in ("waiting", "running", "stalled"):
            return self.phase == "failed" and self._cmd_forged
        foreign = self._cmd_source.foreign(force)
        if not foreign:
            return False
        self._cmd_forged = True
        why = (
            f"{', '.join(foreign)} publishes {self._cmd_sub.topic_name}, which only {self._cmd_source.allowed} may "
            "(a forger, or another trial's controller, on this ROS graph)"
        )
        self.get_logger().error(why)
        self._finish("failed", why)
        return True

    def _advance(self, values):
        self.sim.advance(values)
        divergence = self.sim.divergence()
        if divergence:
            self._publish_state()
            self._finish("diverged", divergence.reason)
        elif self.steps is not None and self.sim.step_index >= self.steps:
            self._publish_state()
            self._finish("finished")
        elif self._ahead_of_recorder():
            self._held = True  # the next state waits until the recorder has caught up
        else:
            self._publish_state()

    def _ahead_of_recorder(self):
        """Lockstep with recorders: True when the plant is more than recorder_window steps ahead
        of what the recorder has taken in. Publishers keep 10,000 samples per topic; a recorder
        further behind than that would lose messages, so the loop waits for it instead."""
        if self._window_ns is None:
            return False
        return self.sim.t_ns - self._recorder_ns > self._window_ns

    def _on_recorder_progress(self, msg):
        if not 0 <= msg.data <= self.sim.t_ns:
            return  # a progress report from the future (or negative) is not one a recorder can make
        self._recorder_ns = msg.data
        if self._held and not self._ahead_of_recorder():
            self._held = False
            self._publish_state()
            self._last_progress = time.monotonic()

    def _recorders_caught_up(self):
        """The recorders have reported (every 100 states) progress up to the last hundred steps."""
        rec = self.get_parameter("min_recorders").value
        return rec == 0 or self.sim.t_ns - self._recorder_ns <= 100 * self.sim.dt_ns

    def _finish(self, phase, reason=None):
        self.end.trial_ended()
        self._status(phase, reason)
        level = "ok" if phase == "finished" else "error"
        self.diag.publish(level, f"trial {phase}" + (f": {reason}" if reason else ""), stamp_ns=self.sim.t_ns)
        self.get_logger().info(f"trial {phase} at t={self.sim.t_ns * 1e-9:.3f} s" + (f" ({reason})" if reason else ""))

    # -- timers -----------------------------------------------------------------------------
    def _watch(self):
        now = time.monotonic()
        if self.phase == "waiting":
            self._wait_to_start(now)
        elif self.mode == "lockstep" and self.phase in ("running", "stalled") and not self._held:
            silent = now - self._last_progress
            if (
                silent > self.get_parameter("resend_period").value
                and now - self._last_resend > self.get_parameter("resend_period").value
            ):
                self._publish_state()  # a command went missing (or the controller restarted): ask again
                self._last_resend = now
            self._watch_stall(silent)

    def _wait_to_start(self, now):
        """Both modes start once the controller listens and the schedule is there (and the recorders)."""
        rec = self.get_parameter("min_recorders").value
        det = self._detector_waited
        ready = (
            self.have_schedule
            and self._cmd_sub.get_publisher_count() >= 1  # the first answers are not lost to matching
            and self._recorders_ready >= rec + det
            and self.pub_odom.get_subscription_count() >= 1 + rec + det
            and self.pub_thrust.get_subscription_count() >= rec
            and self.pub_status.get_subscription_count() >= rec
            and (self.pub_battery is None or self.pub_battery.get_subscription_count() >= 1 + rec)
        )
        if ready:
            self.waiting.update(None)
            self._status("running")
            self.log("info", f"trial running ({self.steps or 'no limit'} steps, {self.mode})")
            self._publish_state()
            self._last_progress = now
        elif now - self._started_wall > self.get_parameter("start_timeout").value:
            what = self._missing(rec)
            self.get_logger().error(f"start timeout: still waiting for {what}")
            self._finish("failed", f"start timeout: waiting for {what}")
            self.exit_code = 1
            if self.on_done is not None:
                self.on_done()  # a node that cannot start ends, non-zero
        else:
            self.waiting.update(self._missing(rec))

    def _missing(self, rec):
        """What a waiting plant still needs, in words."""
        out = []
        if self.pub_odom.get_subscription_count() < 1 + rec:
            out.append(f"a controller on {T.ODOM}")
        elif self._cmd_sub.get_publisher_count() < 1:
            out.append(f"a publisher on {self._cmd_topic}")
        if not self.have_schedule:
            out.append(f"the fault schedule on {T.FAULT_SCHEDULE} (fault_injector)")
        det = self._detector_waited
        if self._recorders_ready < rec + det:
            out.append(f"{rec} recorder(s) ready (min_recorders)" + (" and the fault_detector" if det else ""))
        return ", ".join(out) or "subscribers on every output"

    def _watch_stall(self, silent):
        """A controller that went silent: WARN at half the stall timeout, then trial_status
        'stalled' (ERROR), then the trial ends as failed; a command in between resumes it."""
        limit = self.get_parameter("stall_timeout").value
        if silent > 2 * limit:
            self._finish("failed", f"stalled: no rotor command for {silent:.1f} s at step {self.sim.step_index}")
        elif silent > limit and self.phase == "running":
            reason = f"no rotor command for {silent:.1f} s at step {self.sim.step_index} (controller gone?)"
            self._status("stalled", reason)
            self.log("error", f"trial stalled: {reason}")
            self.diag.publish("error", f"stalled: {reason}", stamp_ns=self.sim.t_ns)
        elif silent > limit / 2 and not self._stall_warned:
            self._stall_warned = True
            msg = f"no rotor command for {silent:.1f} s at step {self.sim.step_index}; waiting for the controller"
            self.log("warning", msg)
            self.diag.publish("warn", msg, stamp_ns=self.sim.t_ns)

    def _realtime_tick(self):
        if self.phase != "running":
            return
        if self._latest_cmd is None:
            # armed but not flying: the clock starts with the controller's first answer (its first
            # state can take a while on a loaded machine); the state is offered again meanwhile
            self._arming += 1
            if self._arming % 10 == 0:
                self._publish_state()
            return
        now = time.monotonic()
        timeout_ns = self.get_parameter("command_timeout").value * 1e9
        age_ns = self.sim.t_ns - self._latest_cmd_ns
        self.timing.tick(now, age_ns * 1e-9)
        mode = self.get_parameter("failsafe").value
        if age_ns > timeout_ns:
            self._fresh_since_ns = None
            if not self._failsafe_active:
                why = f"newest rotor command is {age_ns * 1e-9:.3f} s old (command_timeout {timeout_ns * 1e-9:g} s)"
                self._failsafe_log.append([self.sim.t_ns * 1e-9, None, why])
                msg = f"ESC failsafe '{mode}' applied at t={self.sim.t_ns * 1e-9:.3f} s: {why}"
                self.log("warning", msg)
                self.diag.publish("warn", msg, stamp_ns=self.sim.t_ns)
        elif self._failsafe_active:
            # release only after commands have been fresh for command_recovery (no chatter)
            if self._fresh_since_ns is None:
                self._fresh_since_ns = self.sim.t_ns
            if self.sim.t_ns - self._fresh_since_ns >= self.get_parameter("command_recovery").value * 1e9:
                self._failsafe_log[-1][1] = self.sim.t_ns * 1e-9
                start = self._failsafe_log[-1][0]
                msg = f"rotor commands fresh again: ESC failsafe released (engaged at t={start:.3f} s)"
                self.log("info", msg)
                self.diag.publish("ok", msg, stamp_ns=self.sim.t_ns)
        if not self._failsafe_active or mode == "hold_last":
            cmd = self._latest_cmd
        elif mode == "zero":
            cmd = (0.0,) * len(self.rotor_names)
        else:
            cmd = self.vehicle.geometry.allocate((self.vehicle.hover_thrust, 0.0, 0.0, 0.0))
        self._advance(cmd)

    @property
    def _failsafe_active(self):
        """The ESC failsafe is on: its last engagement has no end yet."""
        return bool(self._failsafe_log) and self._failsafe_log[-1][1] is None

    def _failsafe_text(self):
        """The ESC failsafe's state for the status: active and why, or the last engagement."""
        if not self._failsafe_log:
            return ""
        start, end, why = self._failsafe_log[-1]
        mode = self.get_parameter("failsafe").value
        n = len(self._failsafe_log)
        if self._failsafe_active:
            return f"; ESC failsafe '{mode}' since t={start:.3f} s: {why} ({n} engagement(s))"
        return f"; last ESC failsafe t={start:.3f}..{end:.3f} s: {why} ({n} engagement(s))"

    def _diagnostics_tick(self):
        self._euler_wanted = self.pub_euler.get_subscription_count() > 0  # checked at 1 Hz, not every step
        if self.phase in ("waiting", "running", "stalled"):
            # The rotor commands are checked by node, not by count (OneSource): a restarted controller
            # takes over from its killed predecessor, whose publisher lingers in the graph.
            extra = second_sources(self, (T.CLOCK, T.ODOM, T.TRIAL_STATUS, T.FAULT_SCHEDULE))
            if not extra:
                self._forged_commands(force=True)  # (names a forger the per-message check missed)
            else:
                self.get_logger().error(f"{'; '.join(extra)}: another trial or a forger shares this ROS graph")
                self._finish("failed", f"{'; '.join(extra)} (another trial or a forger shares this ROS graph)")
        values = {
            "step": self.sim.step_index,
            "sim_time": self.sim.t_ns / 1e9,
            "saturated": self.sim.saturated,
            "rotor_effectiveness": list(self.sim.fault.rotor_effectiveness),
        }
        level = "ok"
        reason = f"; waiting for {self.waiting.what}" if self.phase == "waiting" and self.waiting.what else ""
        if self.mode == "lockstep" and self.phase in ("running", "stalled") and not self._held:
            # the status holds a silent controller for as long as it lasts, not only the one-off WARN
            silent = time.monotonic() - self._last_progress
            if silent > self.get_parameter("stall_timeout").value / 2:
                level = "error" if self.phase == "stalled" else "warn"
                reason += f"; no rotor command for {silent:.1f} s at step {self.sim.step_index}"
        if self.mode == "realtime" and self.phase != "waiting":
            t = self.timing.window(time.monotonic())
            values.update({k: (round(v, 4) if isinstance(v, float) else v) for k, v in t.items()})
            values["failsafe_engagements"] = len(self._failsafe_log)
            if (
                self.phase == "running"
                and t["ticks"]
                and t["missed_deadlines"] > 0.1 * (t["ticks"] + t["missed_deadlines"])
            ):
                level = "warn"
                reason += (
                    f"; the loop missed {t['missed_deadlines']} of {t['ticks'] + t['missed_deadlines']} deadlines in "
                    f"the last second (real-time factor {t['real_time_factor']:.2f})"
                )
            reason += self._failsafe_text()
            if self._failsafe_active:
                level = "warn"
        self.diag.publish(level, f"{self.phase}, mode {self.mode}{reason}", values, stamp_ns=self.sim.t_ns)


def main(args=None):
    return spin_nodes([PlantNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
