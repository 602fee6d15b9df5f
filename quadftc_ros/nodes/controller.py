"""controller: the Lyapunov (Eq. 3-13) or adaptive (Ch. 5) law on any nav_msgs/Odometry source.

Each state message yields one rotor command stamped with the state's time, so the plant's
lockstep loop and an external state source (motion capture, another simulator) work alike.
Gains are parameters that can be changed while it runs; invalid values are refused.
"""

import json
import math
import time

from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from .. import topics as T
from ..core.control import build_controller
from ..core.control.allocation import Allocator
from ..core.control.failsafe import FailsafeSettings, FailsafeStep
from ..core.control.live_gains import change_problem, is_gain
from ..core.control.position import PositionController, PositionGains
from ..core.control.recovery import RecoverySettings, RecoveryStep, engagements, flying_pair
from ..core.control.references import Reference, ThesisReference
from ..core.control.step import ControlStep, allocator_belief, rotor_health, tracked, with_health
from ..core.faults.detection import DetectorSettings, FaultDetector
from ..core.faults.timeline import TimelineCursor
from ..core.vehicle.frames import euler_to_quaternion
from ..core.vehicle.state import VehicleState
from ..topics import rel
from . import wire
from .conversions import (
    ESTIMATE_NAMES,
    LYAPUNOV_NAMES,
    reference_from_pose,
    rotor_message,
    saturation_message,
    setpoint_from_pose,
    timeline_from_message,
)
from .diagnostics import Diagnostics, Waiting
from .parameters import ParameterTable
from .qos import LATCHED, LATCHED_RESEND, NEWEST, RELIABLE
from .runtime import EndWithTrial, spin_nodes, steady_timer
from .specs import CONTROLLER, build_vehicle, from_ros, gains_from, waypoints_from_param


def _check(p):
    if p["adaptive.projection"] and p["adaptive.alpha_min"] >= p["adaptive.alpha_max"]:
        return "adaptive.alpha_min must be below adaptive.alpha_max"
    try:
        build_vehicle(p, "controller")
    except ValueError as exc:
        return str(exc)
    return None


class ControllerNode(Node):
    def __init__(self, **kwargs):
        super().__init__("controller", **kwargs)
        self._gain_changed_at = {}  # gain -> sim time of its last live change (core/control/live_gains.py)
        self.table = ParameterTable(self, CONTROLLER, on_change=self._on_change, extra_check=_check)
        self.table.change_check = self._live_gain_problem
        p = self.table.values()
        self.controller_type = p["controller_type"]
        self.vehicle = build_vehicle(p, "controller")
        self.geometry = self.vehicle.geometry
        self.law = build_controller(self.controller_type, self.vehicle, gains_from(self.controller_type, p))
        self.reference_mode = p["reference_mode"]
        if self.reference_mode == "position":
            self.law = PositionController(
                self.vehicle, PositionGains(**from_ros(PositionGains, p, "position.")), self.law
            )
        self.step = ControlStep(self.law, self.geometry)
        self.fault_source = p["fault_source"]
        self.detector = None  # active FTC: the allocator is told what this detector believes
        if self.fault_source == "detector":
            self.detector = FaultDetector(self.vehicle, DetectorSettings(**from_ros(DetectorSettings, p, "detector.")))
        self._last_cmd = None
        self._detections_said = 0
        failsafe = FailsafeSettings(**from_ros(FailsafeSettings, p, "failsafe."))
        if failsafe.enabled:  # read-only: the autopilot's failsafe is part of its configuration
            self.step = FailsafeStep(self.step, failsafe)
            steady_timer(self, 0.02, self._blind_tick)
        self._failsafe_said = False
        recovery = RecoverySettings(**from_ros(RecoverySettings, p, "recovery."))
        if recovery.enabled:  # read-only too; the discrete design needs the plant's control period
            self.step = RecoveryStep(self.step, recovery, self.vehicle, 1.0 / p["control_rate"])
        self._recovery_said = False
        self._mismatch = None  # why the plant's vehicle does not fit this controller, if it does not
        self._mismatch_said = 0.0
        self._refused_said = -1e9
        self._hold = None  # topic mode: the hold reference used until one arrives
        self.frame_id, self.child_frame_id = p["frame_id"], p["child_frame_id"]
        self._build_reference(p)
        self.pub_cmd = self.create_publisher(JointState, rel(T.ROTOR_CMD), RELIABLE)
        self.pub_u = self.create_publisher(WrenchStamped, rel(T.CONTROL), RELIABLE)
        self.pub_v = self.create_publisher(JointState, rel(T.LYAPUNOV), RELIABLE)
        self.pub_ref = self.create_publisher(PoseStamped, rel(T.REFERENCE_ACTIVE), RELIABLE)
        self.pub_sat = (
            self.create_publisher(Float64MultiArray, rel(T.SATURATION), RELIABLE) if self.geometry.limited else None
        )
        adaptive = self.controller_type == "adaptive"
        self.pub_est = self.create_publisher(JointState, rel(T.ESTIMATES), RELIABLE) if adaptive else None
        self.diag = Diagnostics(self, "controller")
        # the failsafe's and the spin recovery's engagements, for the trial JSON (when configured)
        self.pub_mode = None
        self._mode_said = None
        self._mode_age = 0  # control steps since /quadftc/controller_mode was last published
        if engagements(self.step):
            self.pub_mode = self.create_publisher(String, rel(T.CONTROLLER_MODE), LATCHED)
            self._publish_mode()
        self.create_subscription(Odometry, rel(T.ODOM), self._on_state, NEWEST, raw=True)
        self.create_subscription(PoseStamped, rel(T.REFERENCE), self._on_reference, RELIABLE)
        self.create_subscription(String, rel(T.VEHICLE), self._on_vehicle, LATCHED)
        self.create_subscription(Float64MultiArray, rel(T.FAULT_APPLIED), self._on_schedule, LATCHED)
        self._health_pending = []  # (stamp ns, {rotor index: effectiveness}) not yet in force, by stamp
        self._health = None  # the rotor health in force (per rotor), None: nothing reported
        if p["use_rotor_health"]:
            self.create_subscription(JointState, rel(T.ROTOR_HEALTH), self._on_rotor_health, RELIABLE)
        self._timeline = None  # cursor on the fault schedule: its annunciated effectiveness reaches the allocator
        self._wait_schedule = p["wait_for_fault_schedule"]
        self._topic_reference = None
        self._t_origin = None
        self._time_origin = p["time_origin"]
        self._last_t_ns = None
        self._last_out = None
        self._last_state_wall = None
        self._last_state = None
        self._stale = False
        self.waiting = Waiting(self)
        self._status_said = 0.0
        self._msgs = {}  # messages reused every step
        # the per-step JointStates packed into fixed layouts (wire.py), not converted field by field
        self._cmd_out = wire.JointStateWriter(self.geometry.names)
        self._v_out = wire.JointStateWriter(LYAPUNOV_NAMES, "position")
        self._u_out = wire.StampedWriter(WrenchStamped, "base_link", 6)  # as wrench_message writes it
        self._ref_out = wire.StampedWriter(PoseStamped, "world", 7)  # as pose_from_reference writes it
        self._est_out = wire.JointStateWriter(ESTIMATE_NAMES, "position")
        self._min_recorders = p["min_recorders"]
        self._outputs_ready = self._min_recorders == 0
        steady_timer(self, 0.2, self._watch)
        self.on_trial_end = None  # set by spin_nodes when the controller is alone in its process
        self.end = EndWithTrial(self)

    def _build_reference(self, p):
        if self.reference_mode == "position":
            self.reference = waypoints_from_param(p["reference.waypoints"])
        else:
            self.reference = ThesisReference(**from_ros(ThesisReference, p, "reference."))

    def _sim_time(self):
        """The sim time of the last state taken, s (None before the first)."""
        return None if self._last_t_ns is None else self._last_t_ns * 1e-9

    def _live_gain_problem(self, proposed):
        """A refused live gain change (too large a jump, or too soon after the last), or None."""
        t = self._sim_time()
        step, interval = self.table.get("live_gain_step"), self.table.get("live_gain_interval")
        for name, new in proposed.items():
            why = change_problem(name, self.table.get(name), new, t, self._gain_changed_at.get(name), step, interval)
            if why:
                return why
        return None

    def _on_change(self, changed):
        t = self._sim_time()
        for name in changed:
            if is_gain(name):
                self._gain_changed_at[name] = t
        p = self.table.values()
        if any(k.startswith("position.") for k in changed) and isinstance(self.law, PositionController):
            self.law.gains = PositionGains(**from_ros(PositionGains, p, "position."))
            self.get_logger().info(f"position gains updated: {', '.join(f'{k}={v}' for k, v in changed.items())}")
        if any(k.startswith(("lyapunov.", "adaptive.")) for k in changed):
            inner = self.law.inner if isinstance(self.law, PositionController) else self.law
            inner.gains = gains_from(self.controller_type, p)
            self.get_logger().info(f"gains updated: {', '.join(f'{k}={v}' for k, v in changed.items())}")
        if any(k.startswith("reference") for k in changed):
            self._build_reference(p)

    def _on_vehicle(self, msg):
        """The plant's geometry: refuse to command one with another rotor count."""
        try:
            n = len(json.loads(msg.data)["rotors"])
        except (ValueError, KeyError, TypeError):
            self.get_logger().warning(f"ignored {T.VEHICLE}: not a geometry description")
            return
        if n != self.geometry.count:
            self._mismatch = (
                f"the plant has {n} rotors, this controller's geometry '{self.geometry.name}' has "
                f"{self.geometry.count}: no commands sent (set vehicle.geometry to match)"
            )
            self.get_logger().error(self._mismatch)
            self.diag.publish("error", self._mismatch)
            self._mismatch_said = time.monotonic()
        else:
            self._mismatch = None

    def _on_schedule(self, msg):
        try:
            self._timeline = TimelineCursor(timeline_from_message(msg, self.geometry.count))
        except ValueError as exc:
            self.get_logger().error(f"ignored fault schedule: {exc}")
            self.diag.publish("error", f"ignored fault schedule: {exc}")

    def _on_reference(self, msg):
        try:
            if self.reference_mode == "position":  # x, y, z from where control started, and yaw
                self._topic_reference = setpoint_from_pose(msg)
                return
            self._topic_reference = reference_from_pose(msg)
        except ValueError as exc:
            self.get_logger().warning(f"ignored reference: {exc}")
            self.diag.publish("warn", f"ignored reference: {exc}")

    def _ready(self):
        """True once every output has its recorders (checked until it first holds)."""
        if not self._outputs_ready:
            n = self._min_recorders
            pubs = [self.pub_u, self.pub_v, self.pub_ref] + ([self.pub_est] if self.pub_est else [])
            self._outputs_ready = self.pub_cmd.get_subscription_count() >= 1 + n and all(
                p.get_subscription_count() >= n for p in pubs
            )
        return self._outputs_ready

    def _on_state(self, data):
        try:
            odom = wire.decode_odometry(data)  # the numbers without building fourteen message objects
        except Exception as exc:  # noqa: BLE001 - forged bytes on the topic must not end the controller
            self._refuse_state(f"malformed odometry message ({type(exc).__name__})")
            return
        t_ns, frame_id, child_frame_id = odom[:3]
        self._last_state_wall = time.monotonic()
        if not self._ready() or self._mismatch or (self._wait_schedule and self._timeline is None):
            return  # the plant re-sends the state; answer once the recorder listens
        if t_ns == self._last_t_ns and self._last_out is not None:
            self._publish(*self._last_out)  # the plant asked again: same answer, no second update
            return
        if frame_id != self.frame_id or child_frame_id != self.child_frame_id:
            # A twist in another frame (a world-frame one, say) would be read as body rates: refuse it.
            self._refuse_state(
                f"odometry in frames ({frame_id!r}, {child_frame_id!r}), expected "
                f"({self.frame_id!r}, {self.child_frame_id!r}): pose in {self.frame_id}, twist in {self.child_frame_id}"
            )
            return
        if self._t_origin is None:
            self._t_origin = t_ns if self._time_origin == "first_state" else 0
        if not all(math.isfinite(v) for part in odom[3:] for v in part):
            self._refuse_state("odometry holds a non-finite value")
            return
        try:
            state = VehicleState.from_odometry_values((t_ns - self._t_origin) * 1e-9, *odom[3:])
        except ValueError as exc:
            self._refuse_state(str(exc))
            return
        if self.reference_mode == "topic":
            if self._topic_reference is None:
                if self._hold is None:  # hold where it is, level, until a reference arrives
                    self._hold = Reference((state.position[2], 0.0, 0.0, state.euler[2]))
                    self.get_logger().info(
                        f"no reference on {T.REFERENCE} yet: holding z = {state.position[2]:.3f} m, level, "
                        f"yaw {math.degrees(state.euler[2]):.1f} deg"
                    )
                ref = self._hold
            else:
                ref = self._topic_reference
        elif self.reference_mode == "position" and self._topic_reference is not None:
            ref = self._topic_reference  # a setpoint from /quadftc/reference overrides the waypoints
        else:
            ref = self.reference(state.t)
        if self.detector is not None:
            self.detector.update(state.t, state, self._last_cmd)
            if len(self.detector.detections) > self._detections_said:
                self._say_detections(t_ns)
        fault = self._timeline.advance(t_ns) if self._timeline else None
        if self._health_pending and self._health_pending[0][0] <= t_ns:
            self._apply_health(t_ns)
        known = with_health(allocator_belief(self.fault_source, fault, self.detector), self._health)
        out, alloc = self.step(state.t, state, ref, known)
        self._last_cmd = alloc.thrust
        self._last_state = state
        if not self._failsafe_said and getattr(self.step, "failsafe", None) is not None and self.step.failsafe.engaged:
            self._say_failsafe()
        self._publish_mode()
        if not self._recovery_said and isinstance(self.step, RecoveryStep) and self.step.engaged:
            self._recovery_said = True
            text = f"recovery '{self.step.settings.mode}' since t={self.step.engaged_at:.3f} s: {self.step.reason}"
            self.get_logger().warning(text)
            self.diag.publish("warn", text, stamp_ns=t_ns)
        self._last_t_ns = t_ns
        self._last_out = (t_ns, out, ref, alloc)
        self._publish(t_ns, out, ref, alloc)

    def _publish_mode(self):
        """/quadftc/controller_mode when an engagement changed (a landing, an engaged mode), and
        again every LATCHED_RESEND steps while one is engaged (qos.py says why)."""
        if self.pub_mode is None:
            return
        self._mode_age += 1
        modes = engagements(self.step)
        key = json.dumps(modes, sort_keys=True)
        engaged = any(v is not None for v in modes.values())
        if key != self._mode_said or (engaged and self._mode_age >= LATCHED_RESEND):
            self._mode_said, self._mode_age = key, 0
            self.pub_mode.publish(String(data=json.dumps(modes)))

    def _on_rotor_health(self, msg):
        """An outside FDI's belief: checked now (a report the allocator could not take is refused
        with the reason), in force from its stamp on (sim time; 0: the next step)."""
        try:
            update = rotor_health(list(msg.name), list(msg.position), self.geometry.names)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            merged = list(self._health or (1.0,) * self.geometry.count)
            for _, pending in self._health_pending:
                for i, v in pending.items():
                    merged[i] = v
            for i, v in update.items():
                merged[i] = v
            self._check_takeable(merged)
        except ValueError as exc:
            self.get_logger().warning(f"refused rotor health: {exc}")
            self.diag.publish("warn", f"refused rotor health: {exc}")
            return
        self._health_pending.append((stamp, update))
        self._health_pending.sort(key=lambda e: e[0])
        when = f"from t={stamp * 1e-9:.3f} s" if stamp else "from the next step"
        said = ", ".join(f"{self.geometry.names[i]} = {v:g}" for i, v in sorted(update.items()))
        self.get_logger().info(f"rotor health received: {said}, in force {when}")

    def _check_takeable(self, health):
        """ValueError when the allocator cannot fly on ``health`` and no spin recovery takes it."""
        try:
            Allocator(self.geometry).set_effectiveness(health)
        except ValueError as exc:
            rec = self.step.settings if isinstance(self.step, RecoveryStep) else None
            if rec is None or flying_pair(self.geometry, health, rec.min_effectiveness) is None:
                raise ValueError(f"{exc} (and no spin recovery takes it)") from None

    def _apply_health(self, t_ns):
        health = list(self._health or (1.0,) * self.geometry.count)
        while self._health_pending and self._health_pending[0][0] <= t_ns:
            for i, v in self._health_pending.pop(0)[1].items():
                health[i] = v
        self._health = tuple(health)
        text = f"rotor health in force from t={t_ns * 1e-9:.3f} s: {list(self._health)}"
        self.get_logger().info(text)
        self.diag.publish("ok", text, stamp_ns=t_ns)

    def _say_detections(self, t_ns):
        for d in self.detector.detections[self._detections_said :]:
            text = (
                f"fault detected: rotor {d.rotor} ({d.kind}, estimated effectiveness {d.estimate:.2f}) at "
                f"t={d.time:.3f} s; the allocator now uses {list(self.detector.believed_effectiveness()[0])}"
            )
            self.get_logger().warning(text)
            self.diag.publish("warn", text, stamp_ns=t_ns)
        self._detections_said = len(self.detector.detections)

    def _failsafe_text(self):
        fs = self.step.failsafe
        s = fs.settings
        return (
            f"failsafe '{s.mode}' since t={fs.engaged_at:.3f} s: {fs.reason}; levelling and descending at "
            f"{s.descent_rate:g} m/s to z = {s.land_altitude:g} m"
        )

    def _say_failsafe(self):
        self._failsafe_said = True
        self.get_logger().warning(self._failsafe_text())
        self.diag.publish("warn", self._failsafe_text(), stamp_ns=self._last_t_ns)

    def _blind_tick(self):
        """Failsafe with a stale state: without a state to close the loop on, command zero moments
        and blind_thrust x hover (a slowed fall rather than a descent at a rate), stamped with the
        last state's time plus the wall time since, until states return."""
        if not self._stale or self._mismatch or self._last_t_ns is None:
            return
        alloc = self.step.blind(self.vehicle.hover_thrust)
        t_ns = self._last_t_ns + int((time.monotonic() - self._last_state_wall) * 1e9)
        self._msgs["blind"] = rotor_message(t_ns, alloc.thrust, self.geometry.names, self._msgs.get("blind"))
        self.pub_cmd.publish(self._msgs["blind"])

    def _refuse_state(self, reason):
        """A refused state: a warning at most every 2 s and an error on /diagnostics."""
        now = time.monotonic()
        if now - self._refused_said >= 2.0:
            self._refused_said = now
            self.get_logger().warning(f"ignored state: {reason}")
            self.diag.publish("error", f"ignored state: {reason}")

    def _publish(self, t_ns, out, ref, alloc):
        m = self._msgs
        self.pub_cmd.publish(self._cmd_out.pack(t_ns, alloc.thrust))
        fz, mx, my, mz = self.geometry.wrench(out.u)
        self.pub_u.publish(self._u_out.pack(t_ns, (0.0, 0.0, fz, mx, my, mz)))
        x, y, z, roll, pitch, yaw = tracked(out, ref)
        self.pub_ref.publish(self._ref_out.pack(t_ns, (x, y, z, *euler_to_quaternion(roll, pitch, yaw))))
        if self.pub_sat is not None:
            m["sat"] = saturation_message(t_ns, alloc, m.get("sat"))
            self.pub_sat.publish(m["sat"])
        self.pub_v.publish(self._v_out.pack(t_ns, (out.lyapunov,)))
        if self.pub_est is not None:
            self.pub_est.publish(self._est_out.pack(t_ns, out.estimates))
        if not all(math.isfinite(u) for u in out.u):
            self.diag.publish("error", "control is not finite", stamp_ns=t_ns)

    def _waiting_for(self):
        if self._last_state_wall is None:
            return f"a state on {T.ODOM} (the plant)"
        if self._wait_schedule and self._timeline is None:
            return f"the fault schedule on {T.FAULT_APPLIED} (the plant)"
        if not self._ready():
            return f"{self._min_recorders} recorder(s) on every output (min_recorders)"
        return None

    def _stale_text(self):
        return f"state stale: no {T.ODOM} for more than {self.get_parameter('state_timeout').value} s"

    def _watch(self):
        now = time.monotonic()
        if self._mismatch and now - self._mismatch_said >= 1.0:  # an error that lasts is repeated at 1 Hz
            self._mismatch_said = now
            self.diag.publish("error", self._mismatch)
        waiting = self._waiting_for()
        self.waiting.update(waiting)
        if now - self._status_said >= 1.0 and not self._mismatch:  # the 1 Hz status
            self._status_said = now
            if waiting:
                self.diag.publish("ok", f"waiting for {waiting}")
            elif self._failsafe_said:
                self.diag.publish("warn", self._failsafe_text(), {"step_stamp_ns": self._last_t_ns})
            elif self._stale:
                self.diag.publish("stale", self._stale_text())
            else:
                self.diag.publish("ok", f"running, reference {self.reference_mode}", {"step_stamp_ns": self._last_t_ns})
        if self._last_state_wall is None:
            return
        stale = (
            time.monotonic() - self._last_state_wall > self.get_parameter("state_timeout").value and not self.end.ended
        )
        if stale != self._stale:
            self._stale = stale
            if stale:
                msg = self._stale_text()
                self.get_logger().warning(msg)
                self.diag.publish("stale", msg)
                fs = getattr(self.step, "failsafe", None)
                if (
                    fs is not None
                    and self._last_state is not None
                    and fs.engage(self._last_state.t, self._last_state, msg)
                ):
                    self._say_failsafe()
            else:
                self.diag.publish("ok", "state resumed")


def main(args=None):
    return spin_nodes([ControllerNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
