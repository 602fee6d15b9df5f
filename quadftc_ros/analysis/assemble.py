"""Build a Trace from the trial's messages, in arrival order.

Only attribute access is used, so the same code reads rclpy messages (live, in the recorder)
and rosbags messages (from a bag file): metrics from a bag equal those of the live trial.
Rows are keyed by the control step's stamp; the wrench is recorded as the controller computed it
(thrust N, moments N m), with no conversion; the headerless controller topics (Lyapunov value,
adaptive estimates) belong to the last /quadftc/control or /quadftc/reference_active message
before them (the controller publishes them together, in that order, over reliable connections).
"""

import json
import math
import re

from .. import topics as T
from ..core.errors import FaultError
from ..core.faults.state import FaultState
from ..core.faults.timeline import state_at, timeline_from_rows
from ..core.sim.trace import Trace
from ..core.vehicle.frames import quaternion_to_euler
from ..core.vehicle.state import VehicleState

NAN4 = (math.nan,) * 4
JOINT_STATES = (T.ROTOR_THRUST, T.ROTOR_PWM, T.LYAPUNOV, T.ESTIMATES)  # the stamped sensor_msgs/JointState topics
ARRAYS = (T.SATURATION, T.EQUIVALENT_EFFECTIVENESS)  # the per-step std_msgs/Float64MultiArray topics


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class TraceAssembler:
    """Feed (topic, message) pairs; ``trace()`` returns the rows complete so far, in time order."""

    # The headerless values (Lyapunov, estimates) are not required: topics are not in step with
    # each other at the receiver, so under load one can land a step off; a row is not dropped
    # for that.
    FULL = ("state", "u", "ref", "f")
    METRICS = ("state", "ref")  # all the metrics need: the recorder decodes only these live

    def __init__(self, required=FULL):
        self.required = tuple(required)
        self.rows = {}
        self.n_rotors = None  # from the first rotor thrust message or schedule
        self.timeline = None
        self.applied = False  # the timeline came from the plant (fault_applied), not the request
        self.status = None
        self.detections = None  # the fault_detector's list, when it ran
        self.estimate = None  # its last published effectiveness estimate
        self.counts = {}
        self._last_control_ns = None
        self._last_pwm_ns = None

    def _row(self, t_ns):
        r = self.rows.get(t_ns)
        if r is None:
            r = self.rows[t_ns] = {}
        return r

    def feed_odometry(self, t_ns, position, quaternion, linear, angular, topic=T.ODOM):
        """An Odometry's numbers, read without building the message (the recorder's fast path);
        the same row as ``feed(topic, msg)`` gives."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        state = VehicleState.from_odometry_values(t_ns * 1e-9, position, quaternion, linear, angular)
        self._row(t_ns)["state" if topic == T.ODOM else "truth"] = state

    def feed_stamped(self, topic, t_ns, values):
        """A WrenchStamped's (force, torque) or a PoseStamped's (position, orientation x-y-z-w)
        numbers, read without building the message; the same row as ``feed(topic, msg)`` gives."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic == T.CONTROL:
            self._row(t_ns)["u"] = (values[2], values[3], values[4], values[5])
        else:  # the reference, published with /quadftc/control, same stamp
            self._row(t_ns)["ref"] = (*values[:3], *quaternion_to_euler(*values[3:7]))
        self._last_control_ns = t_ns

    def feed_joint_state(self, topic, t_ns, position, effort):
        """A stamped JointState's numbers (rotor thrusts or PWM in effort; the Lyapunov value and the
        adaptive estimates in position), read without building the message; the same row as
        ``feed(topic, msg)`` gives."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic == T.ROTOR_THRUST:
            self._row(t_ns)["f"] = tuple(effort)
            self.n_rotors = self.n_rotors or len(effort)
        elif topic == T.LYAPUNOV:  # stamped: its own step
            self._row(t_ns)["v"] = position[0]
        elif topic == T.ESTIMATES:
            self._row(t_ns)["est"] = tuple(position)
        elif topic == T.ROTOR_PWM:
            self._row(t_ns)["pwm"] = tuple(effort)
            self._last_pwm_ns = t_ns

    def feed_array(self, topic, data):
        """A per-step Float64MultiArray's data (the saturation report, the Qball's equivalent
        effectiveness), read without building the message; the same row as ``feed(topic, msg)``
        gives."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic == T.SATURATION and self._last_control_ns is not None:
            n = len(data) - 5  # per rotor, then the shortfall (4) and the yaw scale
            self._row(self._last_control_ns)["nsat"] = sum(data[:n])
        elif topic == T.EQUIVALENT_EFFECTIVENESS and self._last_pwm_ns is not None:
            self._row(self._last_pwm_ns)["beq"] = tuple(data)

    def feed(self, topic, msg):
        if topic == T.CONTROL:
            w = msg.wrench
            f, m = w.force, w.torque
            return self.feed_stamped(topic, _ns(msg.header.stamp), (f.x, f.y, f.z, m.x, m.y, m.z))
        if topic == T.REFERENCE_ACTIVE:
            pos, o = msg.pose.position, msg.pose.orientation
            return self.feed_stamped(topic, _ns(msg.header.stamp), (pos.x, pos.y, pos.z, o.x, o.y, o.z, o.w))
        if topic in JOINT_STATES and hasattr(msg, "header"):  # (headerless in bags of earlier versions)
            return self.feed_joint_state(topic, _ns(msg.header.stamp), msg.position, msg.effort)
        if topic in ARRAYS:
            return self.feed_array(topic, msg.data)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic in (T.ODOM, T.GROUND_TRUTH):
            # a diverging state is kept; t is not used (rows are keyed by the stamp). With a sensor
            # model /quadftc/odom is the measurement and the ground truth is the state of the trace.
            state = VehicleState.from_odometry(msg, require_finite=False)
            self._row(_ns(msg.header.stamp))["state" if topic == T.ODOM else "truth"] = state
        elif topic == T.LYAPUNOV and self._last_control_ns is not None:  # bags of earlier versions
            self._row(self._last_control_ns)["v"] = msg.data
        elif topic == T.ESTIMATES and self._last_control_ns is not None:
            self._row(self._last_control_ns)["est"] = tuple(msg.data)
        elif topic == T.BATTERY:
            self._row(_ns(msg.header.stamp))["voltage"] = msg.voltage
        elif topic in (T.FAULT_SCHEDULE, T.FAULT_APPLIED):
            if topic == T.FAULT_SCHEDULE and self.applied:
                return  # what the plant applied is the truth; the request only for bags without it
            try:
                cols = msg.layout.dim[1].size
                n = sum(1 for name in msg.layout.dim[1].label.split(",") if re.fullmatch(r"k\d+", name))
                self.timeline = timeline_from_rows(msg.data, n, cols)
                self.n_rotors = self.n_rotors or n
                self.applied = self.applied or topic == T.FAULT_APPLIED
            except (FaultError, IndexError):
                pass  # a malformed schedule (the plant ignored it too)
        elif topic == T.FAULT_DETECTION:
            try:
                self.detections = json.loads(msg.data)
            except ValueError:
                pass
        elif topic == T.EFFECTIVENESS_ESTIMATE:
            self.estimate = list(msg.data)
        elif topic == T.TRIAL_STATUS:
            try:
                self.status = json.loads(msg.data)
            except ValueError:
                pass

    @property
    def first_fault_ns(self):
        """Time of the first change of the fault state the plant was sent, or None."""
        return self.timeline[1][0] if self.timeline and len(self.timeline) > 1 else None

    def trace(self, until_ns=None, required=None):
        """The rows complete in ``required`` (default: this assembler's), up to ``until_ns``."""
        required = self.required if required is None else tuple(required)
        n = self.n_rotors or 4
        timeline = self.timeline or [(0, FaultState.healthy(n))]
        tr = Trace(n)
        for t_ns in sorted(self.rows):
            if until_ns is not None and t_ns > until_ns:
                break
            r = self.rows[t_ns]
            if not all(k in r for k in required):
                continue
            tr.append(
                t_ns * 1e-9,
                r.get("truth", r["state"]),
                r["ref"],
                r.get("u", NAN4),
                r.get("f", (math.nan,) * n),
                state_at(timeline, t_ns).rotor_effectiveness,
                r.get("v", math.nan),
                r.get("est"),
                r.get("voltage", math.nan),
                r.get("pwm"),
                r.get("beq"),
                n_saturated=r.get("nsat", 0),
            )
        return tr
