"""Build a Trace from the trial's messages, in arrival order.

Only attribute access is used, so the same code reads rclpy messages (live, in the recorder)
and rosbags messages (from a bag file): metrics from a bag equal those of the live trial.
Rows are keyed by the control step's stamp; the headerless controller topics (Lyapunov value,
adaptive estimates) belong to the last /quadftc/control or /quadftc/reference_active message
before them (the controller publishes them together, in that order, over reliable connections).
"""

import json
import math

from ..core.errors import FaultError
from ..core.faults import FaultState, timeline_from_rows
from ..core.frames import quaternion_to_euler
from ..core.state import VehicleState
from ..core.trace import Trace
from .. import topics as T

NAN4 = (math.nan,) * 4


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class TraceAssembler:
    """Feed (topic, message) pairs; ``trace()`` returns the rows complete so far, in time order."""

    # The headerless values (Lyapunov, estimates) are not required: topics are not in step with
    # each other at the receiver, so under load one can land a step off; a row is not dropped
    # for that.
    FULL = ("state", "u", "ref", "f")
    METRICS = ("state", "ref")  # all the metrics need: the recorder decodes only these live

    def __init__(self, arm_length=0.305, yaw_moment_arm=0.305, required=FULL):
        self.required = tuple(required)
        self.l, self.ly = arm_length, yaw_moment_arm
        self.rows = {}
        self.timeline = [(0, FaultState())]
        self.status = None
        self.counts = {}
        self._last_control_ns = None
        self._last_pwm_ns = None

    def _row(self, t_ns):
        r = self.rows.get(t_ns)
        if r is None:
            r = self.rows[t_ns] = {}
        return r

    def feed(self, topic, msg):
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic == T.ODOM:
            st = VehicleState.from_odometry(msg, require_finite=False)  # a diverging state is kept
            self._row(_ns(msg.header.stamp))["state"] = ((*st.position, *st.velocity, *st.euler), st.euler_rates)
        elif topic == T.CONTROL:
            t = _ns(msg.header.stamp)
            w = msg.wrench
            self._row(t)["u"] = (w.force.z, w.torque.x / self.l, w.torque.y / self.l, w.torque.z / self.ly)
            self._last_control_ns = t
        elif topic == T.REFERENCE_ACTIVE:
            t = _ns(msg.header.stamp)
            o = msg.pose.orientation
            self._row(t)["ref"] = (msg.pose.position.z, *quaternion_to_euler(o.x, o.y, o.z, o.w))
            self._last_control_ns = t  # published with /quadftc/control, same stamp
        elif topic == T.ROTOR_THRUST:
            self._row(_ns(msg.header.stamp))["f"] = tuple(msg.effort)
        elif topic == T.LYAPUNOV and self._last_control_ns is not None:
            self._row(self._last_control_ns)["v"] = msg.data
        elif topic == T.ESTIMATES and self._last_control_ns is not None:
            self._row(self._last_control_ns)["est"] = tuple(msg.data)
        elif topic == T.BATTERY:
            self._row(_ns(msg.header.stamp))["voltage"] = msg.voltage
        elif topic == T.ROTOR_PWM:
            t = _ns(msg.header.stamp)
            self._row(t)["pwm"] = tuple(msg.effort)
            self._last_pwm_ns = t
        elif topic == T.EQUIVALENT_EFFECTIVENESS and self._last_pwm_ns is not None:
            self._row(self._last_pwm_ns)["beq"] = tuple(msg.data)
        elif topic == T.FAULT_SCHEDULE:
            try:
                self.timeline = timeline_from_rows(msg.data)
            except FaultError:
                pass  # a malformed schedule (the plant ignored it too)
        elif topic == T.TRIAL_STATUS:
            try:
                self.status = json.loads(msg.data)
            except ValueError:
                pass

    def _complete(self, r):
        return all(k in r for k in self.required)

    @property
    def first_fault_ns(self):
        """Time of the first change of the fault state the plant was sent, or None."""
        return self.timeline[1][0] if len(self.timeline) > 1 else None

    def fault_at(self, t_ns):
        state = self.timeline[0][1]
        for t, s in self.timeline:
            if t <= t_ns:
                state = s
        return state

    def trace(self, until_ns=None):
        tr = Trace()
        for t_ns in sorted(self.rows):
            if until_ns is not None and t_ns > until_ns:
                break
            r = self.rows[t_ns]
            if not self._complete(r):
                continue
            state, rates = r["state"]
            tr.append(t_ns * 1e-9, state, rates, r["ref"], r.get("u", NAN4), r.get("f", NAN4),
                      self.fault_at(t_ns).rotor_effectiveness, r.get("v", math.nan), r.get("est"),
                      r.get("voltage", math.nan), r.get("pwm", NAN4), r.get("beq", NAN4))
        return tr
