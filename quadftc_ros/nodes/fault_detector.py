"""fault_detector: each rotor's effectiveness estimated online from /quadftc/odom (what the
controller sees) and /quadftc/rotor_cmd (what it commanded), and a detection when a rotor
stays low (core/faults/detection.py has the method and its assumptions).

Out: /quadftc/effectiveness_estimate (Float64MultiArray b_1..b_N, every ``publish_every``
steps), /quadftc/fault_detection (latched String, the JSON list of detections so far: rotor,
kind, time, estimate) and a 1 Hz /diagnostics status. The state of step k is taken with the
command of step k - 1 (the one the rotors flew between them), in stamp order whatever order
the two topics arrive in, so the estimates are the offline engine's to the last bit. An active
controller (fault_source: detector) runs the same detector inside itself, so lockstep stays
deterministic; this node is the one to watch and record.
"""

import json

from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from .. import topics as T
from ..core.faults.detection import DetectorSettings, FaultDetector
from ..core.vehicle.state import VehicleState
from ..topics import rel
from . import wire
from .conversions import labelled_array
from .diagnostics import Diagnostics
from .parameters import ParameterTable
from .qos import LATCHED, LATCHED_RESEND, RECORDING
from .runtime import EndWithTrial, spin_nodes, steady_timer
from .specs import FAULT_DETECTOR, build_vehicle, from_ros

KEEP = 10000  # states or commands waiting for their partner


class FaultDetectorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("fault_detector", **kwargs)
        self.table = ParameterTable(self, FAULT_DETECTOR)
        p = self.table.values()
        self.vehicle = build_vehicle(p, "fault_detector")
        self.detector = FaultDetector(self.vehicle, DetectorSettings(**from_ros(DetectorSettings, p, "detector.")))
        self.every = p["publish_every"]
        self.names = ",".join(f"b{i + 1}" for i in range(self.vehicle.geometry.count))
        self.pub_est = self.create_publisher(Float64MultiArray, rel(T.EFFECTIVENESS_ESTIMATE), RECORDING)
        self.pub_det = self.create_publisher(String, rel(T.FAULT_DETECTION), LATCHED)
        self.pub_det.publish(String(data="[]"))
        self.diag = Diagnostics(self, "fault_detector")
        self._state_sub = self.create_subscription(Odometry, rel(T.ODOM), self._on_state, RECORDING, raw=True)
        self._cmd_sub = self.create_subscription(JointState, rel(T.ROTOR_CMD), self._on_command, RECORDING, raw=True)
        self._states = {}  # t_ns -> odometry numbers, waiting for the previous step's command
        self._commands = {}  # t_ns -> rotor thrusts commanded for that step's state
        self._last_ns = None  # the newest step taken
        self._steps = 0
        self._said = 0
        self.on_trial_end = None  # set by spin_nodes when the detector is alone in its process
        EndWithTrial(self)
        steady_timer(self, 1.0, self._diagnostics_tick)
        # like a recorder, it must see every step: a lockstep plant with min_recorders counts it
        self._min_subscribers = p["min_subscribers"]
        self._pub_ready = self.create_publisher(String, rel(T.RECORDER_READY), LATCHED)
        self._subs = (self._state_sub, self._cmd_sub)
        self._announced = False
        steady_timer(self, 0.05, self._announce)

    def _on_state(self, data):
        try:
            odom = wire.decode_odometry(data)
        except Exception:  # noqa: BLE001 - forged bytes on the topic must not end the detector
            return
        if self._last_ns is not None and odom[0] <= self._last_ns:
            return  # a re-offered state: taken already
        if len(self._states) < KEEP:
            self._states[odom[0]] = odom
        self._drain()

    def _on_command(self, data):
        try:
            t_ns, _, effort = wire.decode_joint_state(data)
        except Exception:  # noqa: BLE001
            return
        if len(self._commands) < KEEP:
            self._commands[t_ns] = effort
        self._drain()

    def _drain(self):
        """Take the states in stamp order, each once the command before it is known."""
        while self._states:
            t_ns = min(self._states)
            if self._last_ns is None:
                command = None
            elif self._last_ns in self._commands:
                command = self._commands[self._last_ns]
            elif any(c >= t_ns for c in self._commands):
                command = None  # lost (joined late): this step is not used, the next ones are
            else:
                return  # the command of the step before is still on its way
            odom = self._states.pop(t_ns)
            if self._last_ns is not None:
                self._commands.pop(self._last_ns, None)
            self._take(t_ns, odom, command)

    def _take(self, t_ns, odom, command):
        state = VehicleState.from_odometry_values(t_ns * 1e-9, *odom[3:])
        self.detector.update(state.t, state, command)
        self._last_ns = t_ns
        self._steps += 1
        if self._steps % self.every == 0:
            self.pub_est.publish(labelled_array(self.detector.estimate, self.names))
        if self._said and self._steps % LATCHED_RESEND == 0:  # the verdicts again (qos.py says why)
            self._publish_verdicts()
        if len(self.detector.detections) > self._said:
            dets = self.detector.detections
            self._publish_verdicts()
            self.pub_est.publish(labelled_array(self.detector.estimate, self.names))
            for d in dets[self._said :]:
                text = (
                    f"rotor {d.rotor} faulty ({d.kind}, estimated effectiveness {d.estimate:.2f}) at t={d.time:.3f} s"
                )
                self.get_logger().warning(text)
                self.diag.publish("warn", text, stamp_ns=t_ns)
            self._said = len(dets)

    def _publish_verdicts(self):
        self.pub_det.publish(String(data=json.dumps([d.to_dict() for d in self.detector.detections])))

    def _announce(self):
        if self._announced:
            return
        n = self._min_subscribers
        if all(s.get_publisher_count() > 0 for s in self._subs) and all(
            p.get_subscription_count() >= n for p in (self.pub_est, self.pub_det)
        ):
            self._announced = True
            self._pub_ready.publish(String(data=json.dumps([T.ODOM, T.ROTOR_CMD])))

    def _diagnostics_tick(self):
        dets = self.detector.detections
        values = {"steps": self._steps, "estimate": [round(b, 4) for b in self.detector.estimate]}
        if dets:
            faulty = sorted({d.rotor for d in dets})
            self.diag.publish("warn", f"faulty rotor(s) {faulty}", values)
        else:
            self.diag.publish("ok", "no fault detected" if self._steps else "waiting for states and commands", values)


def main(args=None):
    return spin_nodes([FaultDetectorNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
