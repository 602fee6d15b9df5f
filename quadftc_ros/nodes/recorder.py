"""recorder: writes the trial's topics into a rosbag2 bag (MCAP by default, via rosbags) and
assembles the in-memory trace the metrics come from.

Messages are received serialized and written as they came, so the bag holds exactly what was
on the wire. The bag is closed cleanly on trial end, SIGINT or shutdown; what arrived until
then is kept. When the plant reports the trial finished it writes the metrics and stops.
"""

import json
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.qos import qos_profile_parameter_events as PARAMETER_EVENTS
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import BatteryState, JointState
from std_msgs.msg import Float64MultiArray, Int64, String

from .. import topics as T
from ..analysis.assemble import TraceAssembler
from ..analysis.bagio import OPTIONAL, REQUIRED, RawFeed, offered_qos, write_checksums
from ..analysis.gaps import StepGaps
from ..core.errors import DivergenceError
from ..core.jsonutil import dumps
from ..core.scenario import load_scenario
from ..core.sim.results import trial_result
from ..topics import rel
from . import wire
from .diagnostics import Diagnostics, Waiting
from .parameters import ParameterTable
from .qos import LATCHED, RECORDING, RELIABLE
from .runtime import second_sources, spin_nodes, steady_timer
from .specs import RECORDER

# Not /quadftc/fault_command: its answers carry each command (a refusal quotes it, bounded), and a
# second subscriber would let `ros2 topic pub --once` publish when matched to the recorder alone.
RECORDED = {
    T.ODOM: Odometry,
    T.GROUND_TRUTH: Odometry,
    T.WIND: Vector3Stamped,
    T.ROTOR_CMD: JointState,
    T.ROTOR_THRUST: JointState,
    T.VEHICLE: String,
    T.CONTROL: WrenchStamped,
    T.REFERENCE_ACTIVE: PoseStamped,
    T.LYAPUNOV: JointState,
    T.ESTIMATES: JointState,
    T.SATURATION: Float64MultiArray,
    T.FAULT_RESULT: String,
    T.FAULT_SCHEDULE: Float64MultiArray,
    T.FAULT_APPLIED: Float64MultiArray,
    T.EFFECTIVENESS: Float64MultiArray,
    T.EFFECTIVENESS_ESTIMATE: Float64MultiArray,
    T.FAULT_DETECTION: String,
    T.TRIAL_STATUS: String,
    T.DIAGNOSTICS: DiagnosticArray,
    T.BATTERY: BatteryState,
    T.ROTOR_PWM: JointState,
    T.EQUIVALENT_EFFECTIVENESS: Float64MultiArray,
    T.ROTOR_HEALTH: JointState,
    T.CONTROLLER_MODE: String,
}
LATCHED_TOPICS = {
    T.FAULT_SCHEDULE, T.FAULT_APPLIED, T.EFFECTIVENESS, T.TRIAL_STATUS, T.VEHICLE, T.FAULT_DETECTION, T.CONTROLLER_MODE,
}  # fmt: skip
PROGRESS_EVERY = 100  # states between two progress reports
# Per-step topics with a header (their newest stamp shows how far each has arrived) and the
# headerless ones, each published right after a stamped partner (so their counts catch up).
HEADERED = {
    T.ODOM,
    T.GROUND_TRUTH,
    T.WIND,
    T.ROTOR_THRUST,
    T.ROTOR_CMD,
    T.CONTROL,
    T.REFERENCE_ACTIVE,
    T.LYAPUNOV,
    T.ESTIMATES,
    T.BATTERY,
    T.ROTOR_PWM,
}
PARTNER = {T.EQUIVALENT_EFFECTIVENESS: T.ROTOR_PWM}
PER_STEP = (T.ODOM, T.ROTOR_THRUST, T.ROTOR_CMD, T.CONTROL, T.REFERENCE_ACTIVE, T.LYAPUNOV)
# The metrics are computed from these. Status and schedule are decoded as they come; state and
# reference are kept serialized and decoded after the trial, off the lockstep loop's critical
# path; of the adaptive estimates only the last is needed. Everything is in the bag, which the
# run folder's figures and `quadftc report` read in full.
# (not the rotor commands: a restarted controller takes over while the killed one's publisher
# lingers in the DDS graph until its lease expires)
SINGLE_SOURCE = (T.ODOM, T.TRIAL_STATUS, T.FAULT_SCHEDULE, T.FAULT_APPLIED)
LIVE = {T.FAULT_SCHEDULE, T.FAULT_APPLIED, T.TRIAL_STATUS}
DEFERRED = {T.ODOM, T.GROUND_TRUTH, T.REFERENCE_ACTIVE}
LAST_ONLY = {T.ESTIMATES, T.EFFECTIVENESS_ESTIMATE, T.FAULT_DETECTION}
# With keep_trace: every topic the bag reader assembles the figures' trace from, kept too
FIGURES = (set(REQUIRED) | set(OPTIONAL)) - LIVE
INTERRUPTED = 130  # the exit code of a recorder stopped before its trial ended (128 + SIGINT)
FINISH_TIMEOUT = 30.0  # s of wall time after the final status before closing with what arrived
STATUS_GRACE = 2.0  # s of wall time with the plant gone, every step arrived and no final status (_status_lost)


QBALL_TOPICS = (T.BATTERY, T.ROTOR_PWM, T.EQUIVALENT_EFFECTIVENESS)


def recorded_topics(scenario):
    """The topics a recorder subscribes to: with a scenario, only those its set-up has (no Qball
    topics in a Ch. 4 graph, no adaptive estimates for a fixed-gain law, no saturation report
    without rotor limits); without one, every topic the package has."""
    if scenario is None:
        return dict(RECORDED)
    skip = set()
    if scenario.qball is None:
        skip.update(QBALL_TOPICS)
    if scenario.controller_type != "adaptive":
        skip.add(T.ESTIMATES)
    if not scenario.vehicle.geometry.limited:
        skip.add(T.SATURATION)
    if scenario.sensor is None:
        skip.add(T.GROUND_TRUTH)
    if scenario.disturbance is None or not scenario.disturbance.windy:
        skip.add(T.WIND)
    if scenario.detector is None:
        skip.update((T.EFFECTIVENESS_ESTIMATE, T.FAULT_DETECTION))
    if not (scenario.failsafe and scenario.failsafe.enabled) and not (scenario.recovery and scenario.recovery.enabled):
        skip.add(T.CONTROLLER_MODE)
    return {t: cls for t, cls in RECORDED.items() if t not in skip}


def ros_type_name(cls):
    module = cls.__module__.split(".")[0]
    return f"{module}/msg/{cls.__name__}"


class BagWriter:
    """A rosbag2 bag opened with rosbags; connections are added as topics first appear."""

    def __init__(self, path, storage="mcap"):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f"bag folder {self.path} exists already")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=9, storage_plugin=plugin)
        self.writer.open()
        self.connections = {}
        self.count = 0

    def write(self, topic, typename, t_ns, data):
        conn = self.connections.get(topic)
        if conn is None:
            conn = self.connections[topic] = self.writer.add_connection(
                topic, typename, typestore=self.typestore, offered_qos_profiles=[offered_qos(topic in LATCHED_TOPICS)]
            )
        self.writer.write(conn, int(t_ns), bytes(data))
        self.count += 1

    def close(self):
        if self.writer is not None:
            self.writer.close()
            self.writer = None
            # rosbags writes MCAP without CRCs: a checksum of every file, taken as the bag closes,
            # is what lets a reader tell a damaged bag from a good one (sha256sum -c reads it too)
            write_checksums(self.path)


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        self.table = ParameterTable(self, RECORDER)
        p = self.table.values()
        self.scenario = load_scenario(p["scenario"]) if p["scenario"] else None
        self.metrics_file = p["metrics_file"]
        self._figures = p["figures"]
        self._keep_trace = p["keep_trace"] and self.scenario is not None
        self.figure_trace = None  # with keep_trace: the whole trace, once the trial is over
        self.assembler = TraceAssembler(required=TraceAssembler.METRICS)
        self._last = {}  # topic -> (class, bytes) of the newest message, for LAST_ONLY topics
        self.bag = BagWriter(p["output"], p["storage"]) if p["output"] else None
        self.done = False
        self._finishing = False
        self.exit_code = 0
        self.on_done = None  # called once the trial's metrics are written
        self.result = None
        self._last_sim_ns = 0
        self._deferred = []  # (topic, message class, serialized bytes), in arrival order
        self._newest = {}  # headered topic -> newest stamp received (a topic's messages arrive in order)
        # per headered topic its first stamp and the steps it skipped (with a scenario: its control period)
        self._gaps = StepGaps(round(1e9 / self.scenario.control_rate)) if self.scenario is not None else None
        self._count = {}  # topic -> messages received (a re-sent step counted in ``resent`` instead)
        self.resent = {}
        self._final = None
        self._final_wall = None
        self._t0 = time.perf_counter()
        self._subs = {}
        self._mode = None  # the controller's newest /quadftc/controller_mode (serialized)
        self._views = BagViews(self.scenario, p["views_rate"]) if self.bag is not None and p["views_rate"] > 0 else None
        for topic, cls in recorded_topics(self.scenario).items():
            qos = LATCHED if topic in LATCHED_TOPICS else RECORDING
            self._subs[topic] = self.create_subscription(cls, rel(topic), self._callback(topic, cls), qos, raw=True)
        # Per-step topics this trial must have from its first step. The plant's and controller's
        # publishers see the recorder matched; this is the reader side of the same match.
        # (without a scenario every topic is subscribed, but only those every trial has are required)
        optional = (T.ESTIMATES, T.GROUND_TRUTH, *QBALL_TOPICS) if self.scenario is not None else ()
        self._needed = [*PER_STEP, *(t for t in optional if t in self._subs)]
        self._pub_ready = self.create_publisher(String, rel(T.RECORDER_READY), LATCHED)
        self._pub_progress = self.create_publisher(Int64, rel(T.RECORDER_PROGRESS), RELIABLE)
        self._progress = Int64()
        self._states = 0
        self.diag = Diagnostics(self, "recorder")
        self.waiting = Waiting(self)
        self._parameter_changes = []
        self.create_subscription(ParameterEvent, "/parameter_events", self._on_parameter_event, PARAMETER_EVENTS)
        self._next_source_check = 0.0
        steady_timer(self, 1.0, self._status_tick)
        self._announced = False
        self._plant_gone = None  # since when the trial status has had no publisher (_status_lost)
        steady_timer(self, 0.05, self._check_done)

    def _callback(self, topic, cls):
        typename = ros_type_name(cls)
        live, last_only = topic in LIVE, topic in LAST_ONLY
        deferred = topic in DEFERRED or (self._keep_trace and topic in FIGURES)
        stamped = topic == T.ODOM  # bag time: sim time of the newest state (cheap to peek at)
        headered = topic in HEADERED

        def on_message(data):
            stamp = None
            if headered:  # once per message
                stamp = _peek_stamp(data)
                if stamp == self._newest.get(topic):
                    # the same step again: a lockstep plant re-sent its state after a silence (and the
                    # controller its answer); one message per step and topic goes into the bag
                    self.resent[topic] = self.resent.get(topic, 0) + 1
                    return
                if self._gaps is not None:
                    self._gaps.see(topic, stamp)
                self._newest[topic] = max(self._newest.get(topic, -1), stamp)
            self._count[topic] = self._count.get(topic, 0) + 1
            if stamped:
                self._last_sim_ns = stamp
                self._states += 1
                if self._states % PROGRESS_EVERY == 0:  # tell a lockstep plant how far we are
                    self._progress.data = stamp
                    self._pub_progress.publish(self._progress)
            if self.bag is not None:
                self.bag.write(topic, typename, self._last_sim_ns, data)
                if self._views is not None:
                    self._views.feed(topic, data, stamp, self.bag)
            if topic == T.CONTROLLER_MODE:  # the newest says what the trial JSON reports
                self._mode = bytes(data)
            elif deferred:
                self._deferred.append((topic, cls, bytes(data)))
            elif last_only:
                self._last[topic] = (cls, bytes(data))
            elif live:
                self.assembler.feed(topic, deserialize_message(data, cls))
                if topic == T.TRIAL_STATUS:
                    self._on_status()

        return on_message

    def _decode_deferred(self):
        raw = RawFeed(self.assembler)  # the per-step messages read from their bytes, as the bag reader does
        for topic, cls, data in self._deferred:
            if raw.feed(topic, ros_type_name(cls), data):
                continue
            if topic in (T.ODOM, T.GROUND_TRUTH):
                odom = wire.decode_odometry(data)
                self.assembler.feed_odometry(odom[0], *odom[3:], topic=topic)
            else:
                self.assembler.feed(topic, deserialize_message(data, cls))
        self._deferred.clear()
        for topic, (cls, data) in self._last.items():  # belongs to the last step's reference
            self.assembler.feed(topic, deserialize_message(data, cls))

    def _on_status(self):
        st = self.assembler.status or {}
        if st.get("state") in ("finished", "diverged", "failed") and self._final is None:
            problem = self._check_sources() or self._implausible(st)
            if problem:
                st = {"state": "failed", "reason": problem}
            self._final = st
            self._final_wall = time.monotonic()

    def _check_sources(self):
        """A trial has one plant, one controller and one fault injector; two trials sharing a ROS
        domain (or a forged status) make a bag of both, so that fails the trial, loudly."""
        extra = second_sources(self, SINGLE_SOURCE)
        if not extra:
            return None
        problem = f"{'; '.join(extra)}: another trial or a forger shares this ROS graph; the bag mixes them"
        self.get_logger().error(problem)
        self.diag.publish("error", problem)
        return problem

    def _implausible(self, st):
        """A 'finished' status must come at the scenario's last step and after its state arrived."""
        if self.scenario is None or st.get("state") != "finished":
            return None
        steps = round(self.scenario.duration * self.scenario.control_rate)
        if st.get("step") != steps:
            problem = f"trial status 'finished' at step {st.get('step')!r}, but the scenario has {steps} steps: ignored"
            self.get_logger().error(problem)
            self.diag.publish("error", problem)
            return problem
        return None

    def _status_tick(self):
        """The 1 Hz status: what it waits for, or how far the recording has got."""
        missing = [t for t in self._needed if self._subs[t].get_publisher_count() == 0]
        self.waiting.update(f"publishers on {', '.join(missing)}" if missing and not self._announced else None)
        values = {
            "messages": sum(self._count.values()),
            "newest_state_ns": self._last_sim_ns,
            # every per-step topic is in the bag up to this step (topics arrive at their own pace:
            # under load the controller's can be behind the plant's by seconds of sim time)
            "recorded_through_ns": min((self._newest.get(t, -1) for t in PER_STEP), default=-1),
        }
        if self._final is not None:
            self.diag.publish("ok", f"trial {self._final.get('state')}: closing the bag", values)
        elif missing and not self._announced:
            self.diag.publish("ok", f"waiting for publishers on {', '.join(missing)}", values)
        else:
            self.diag.publish("ok", "recording", values)

    def _check_done(self):
        if self._final is None and not self.done and time.monotonic() >= self._next_source_check:
            self._next_source_check = time.monotonic() + 1.0
            problem = self._check_sources()
            if problem:
                self._final = {"state": "failed", "reason": problem}
                self._final_wall = time.monotonic()
        if not self._announced and all(self._subs[t].get_publisher_count() > 0 for t in self._needed):
            self._announced = True
            self._pub_ready.publish(String(data=json.dumps(self._needed)))
        if self._final is None and not self.done:
            self._status_lost(time.monotonic())
        if self._final is None or self.done:
            return
        complete = self._final.get("state") == "failed" or self._all_arrived(self._final.get("t_ns", 0))
        if complete:
            self.finish()
        elif time.monotonic() - self._final_wall > FINISH_TIMEOUT:
            self.get_logger().warning("trial ended but its last step never fully arrived; closing with what did")
            self.finish()

    def _status_lost(self, now):
        """The plant gone (its trial status has no publisher) for STATUS_GRACE without its final
        status arriving, though every per-step topic arrived through the scenario's last step: the
        latched status was lost on the way (seen once, two trial graphs sharing a domain on a busy
        machine), not the trial. It reached its last step, so it finished: the recorder closes as
        such and says why, instead of waiting for a message that will not come."""
        sc = self.scenario
        if sc is None:
            return
        t_end = sc.steps * sc.dt_ns
        arrived = self._newest.get(T.ODOM, -1) >= t_end and self._all_arrived(t_end)  # (until then, no graph query)
        if not (arrived and self._subs[T.TRIAL_STATUS].get_publisher_count() == 0):
            self._plant_gone = None
            return
        if self._plant_gone is None:
            self._plant_gone = now
        if now - self._plant_gone < STATUS_GRACE:
            return
        text = (
            f"the plant has gone without its final trial status reaching the recorder; every step through the "
            f"last ({sc.steps}) arrived: closing the trial as finished"
        )
        self.get_logger().warning(text)
        self.diag.publish("warn", text)
        self._final = {"state": "finished", "step": sc.steps, "t": t_end * 1e-9, "t_ns": t_end}
        self._final_wall = now

    def _all_arrived(self, t_end):
        """Every per-step topic of the trial has arrived through the final step. Each topic is
        reliable and in order, but topics are not in step with each other: the bag must not close
        on the state and reference alone."""
        for topic in self._needed:
            if topic in HEADERED:
                if self._newest.get(topic, -1) < t_end:
                    return False
            elif self._count.get(topic, 0) < self._count.get(PARTNER[topic], 0):
                return False
        return True

    def finish(self):
        """Compute the metrics (when a scenario is known), write them, close the bag."""
        if self.done:
            return
        self._finishing = True
        self._decode_deferred()
        st = self._final or {}
        if self.scenario is not None and st.get("state") != "failed":
            trace = self.assembler.trace(st.get("t_ns"))
            if self._keep_trace:  # the rows read_trace would give from the bag: all the figures need
                self.figure_trace = self.assembler.trace(st.get("t_ns"), TraceAssembler.FULL)
            diverged = st.get("state") == "diverged"
            if len(trace):
                divergence = DivergenceError(st.get("reason")) if diverged else None
                self.result = trial_result(
                    self.scenario,
                    trace,
                    "ros",
                    divergence,
                    time.perf_counter() - self._t0,
                    self.assembler.first_fault_ns,
                    timeline=self.assembler.timeline,
                    parameter_changes=self._parameter_changes,
                    partial=self._partial(trace),
                    gaps=self._gap_list(),
                )
                self.result["loop_wall_time"] = st.get("wall_running")
                if self._mode is not None:  # the failsafe's and the spin recovery's engagements
                    self.result.update(json.loads(deserialize_message(self._mode, String).data))
                if self.assembler.detections is not None:  # the fault_detector node's findings
                    self.result["detection"] = {
                        "detections": self.assembler.detections,
                        "last_estimate": self.assembler.estimate,
                    }
        elif st.get("state") == "failed":
            self.result = {"error": st.get("reason", "trial failed")}
        if self.metrics_file and self.result is not None:
            Path(self.metrics_file).write_text(dumps(self.result))
        self.close()
        if self._figures and self.metrics_file and self.result is not None and "error" not in self.result:
            self._draw_figures()
        self.done = True
        if self.on_done is not None:
            self.on_done()

    def _draw_figures(self):
        """The run folder's figures from its bag (with keep_trace: from the bytes it wrote into the
        bag), as `quadftc trial --out` draws them."""
        from ..analysis.rundir import finish_run_dir

        run_dir = Path(self.metrics_file).parent
        try:
            finish_run_dir(run_dir, self.scenario, self.result, trace=self.figure_trace)
            self.get_logger().info(f"figures and metrics in {run_dir}")
        except Exception as exc:  # noqa: BLE001 - the bag and the metrics are written; say what failed
            self.get_logger().error(f"figures not drawn: {type(exc).__name__}: {exc}")

    def _gap_list(self):
        """ran.gaps: each stretch of steps a per-step topic skipped inside the recording (a
        controller killed and restarted, a realtime controller that fell behind), said once."""
        gaps = self._gaps.gaps()
        if gaps:
            said = "; ".join(f"{g['topic']}: {g['steps']} step(s) from step {g['first_step']}" for g in gaps[:5])
            more = f" (and {len(gaps) - 5} more)" if len(gaps) > 5 else ""
            text = (
                f"gaps in the recording: {said}{more}; the metrics are over the steps with the state and the reference"
            )
            self.get_logger().warning(text)
            self.diag.publish("warn", text)
        return gaps

    def _partial(self, trace):
        """None for a complete recording; else what it misses: the steps before the first one whose
        every topic arrived (a recorder that joined late), and those after the last one when the
        trial ended later (a node that exited before its last messages were delivered)."""
        dt_ns = round(1e9 / self.scenario.control_rate)
        first_ns, last_ns = round(trace["t"][0] * 1e9), round(trace["t"][-1] * 1e9)
        end_ns = (self._final or {}).get("t_ns")
        missing = first_ns // dt_ns
        missing_end = max(0, (end_ns - last_ns) // dt_ns) if isinstance(end_ns, int) else 0
        if not missing and not missing_end:
            return None
        said = []
        first = self._gaps.first
        late = sorted(t for t in self._needed if first.get(t, 0) > 0)
        if missing and first.get(T.ODOM, 0) > 0:
            said.append(
                f"the recording starts at step {missing} (t = {first_ns / 1e9:.3f} s): the recorder "
                "joined after the trial started; start it first and give the plant min_recorders:=1"
            )
        elif missing:  # the recorder had the state from step 0: what came late is another node's
            said.append(
                f"the recording starts at step {missing} (t = {first_ns / 1e9:.3f} s): "
                f"{', '.join(late) or 'a per-step topic'} began only then (the recorder had the state from "
                "step 0): the node publishing it joined after the trial started"
            )
        if missing_end:
            said.append(
                f"the recording ends at step {last_ns // dt_ns} (t = {last_ns / 1e9:.3f} s), {missing_end} "
                f"step(s) before the trial did: a node exited before its last messages arrived; keep the "
                "nodes up until the recorder is done (exit_after_trial:=0.0)"
            )
        text = "; ".join(said)
        self.get_logger().warning(text)
        self.diag.publish("warn", text)
        return {
            "first_step_recorded": missing,
            "steps_missing": missing,
            "last_step_recorded": last_ns // dt_ns,
            "steps_missing_at_end": missing_end,
            "late_topics": late,
            "reason": text,
        }

    def _on_parameter_event(self, msg):
        """Parameter changes made while the trial runs (gains set live, say), for the metrics."""
        from rclpy.parameter import parameter_value_to_python

        for p in msg.changed_parameters:
            change = {
                "node": msg.node,
                "name": p.name,
                "value": parameter_value_to_python(p.value),
                "sim_time": self._last_sim_ns / 1e9,
            }
            self._parameter_changes.append(change)
            # said on /diagnostics too: /parameter_events keeps no history, so whoever made the change
            # can tell it was heard (and make it again if it was not)
            self.diag.publish("ok", "parameter change recorded", change)

    def close(self):
        """Close the bag. Stopped before the trial ended (Ctrl-C, `ros2 launch` shutting down), the
        metrics file then says the trial was interrupted, with the last step the bag holds, and the
        process exits INTERRUPTED: the recording is not a trial's."""
        interrupted = not self.done and not self._finishing and self.bag is not None
        if self.bag is not None:
            if self._views is not None:
                self._views.flush(self.bag)
            self.bag.close()
            again = sum(self.resent.values())
            self.get_logger().info(
                f"bag closed: {self.bag.path} ({self.bag.count} messages"
                + (f"; {again} re-sent step message(s) not written twice" if again else "")
                + ")"
            )
            path, self.bag = self.bag.path, None
            if interrupted and self.metrics_file and self.scenario is not None:
                from ..analysis.rundir import record_interruption

                info = record_interruption(self.metrics_file, path, self.scenario, "interrupted before the trial ended")
                self.get_logger().warning(
                    f"stopped before the trial ended: {self.metrics_file} says so (last step in the bag: "
                    f"{info['last_step']})"
                )
            if interrupted:
                self.exit_code = INTERRUPTED


class BagViews:
    """/tf and /quadftc/markers for the bag, drawn from the recorded topics (viewer/standard.py).
    A view of step k is drawn once that step's delivered thrust and the controller's reference
    for it have arrived too, with the partners stamped k (or, where one never came, the newest
    stamped before k): whatever order the topics come in, the bag is the same each run. The
    inputs stay serialized and are decoded only at the steps the sim-time decimation keeps, so
    the lockstep loop pays next to nothing. The state drawn is the true one
    (/quadftc/ground_truth) where a sensor model is on."""

    PARTNERS = (T.ROTOR_THRUST, T.REFERENCE_ACTIVE)
    WAITING = 16  # views held for their partners before the oldest is drawn with what there is
    HISTORY = 4096  # partner messages kept per topic (steps; covers WAITING decimated views)

    def __init__(self, scenario, rate):
        from collections import deque

        self.rate = rate
        self.scenario = scenario
        sensor = scenario is not None and scenario.sensor is not None
        self.state_topic = T.GROUND_TRUTH if sensor else T.ODOM
        self.views = None  # from the scenario, else once /quadftc/vehicle arrives
        self.history = {t: deque(maxlen=self.HISTORY) for t in self.PARTNERS}  # (stamp, serialized)
        self.effectiveness = None  # the newest serialized effectiveness (changes rarely)
        self.pending = deque()  # (stamp, serialized state) of views waiting for their partners
        self.written = 0
        if scenario is not None:
            # the frame from the scenario the plant flies: /quadftc/vehicle (latched) can be matched
            # after the first states, whose views would then be missing
            from ..viewer.scene import Frame

            self._begin(Frame.of(scenario.vehicle.geometry))

    def feed(self, topic, data, stamp, bag):
        if topic == T.VEHICLE:
            if self.views is None:
                self._start(data)
        elif self.views is None:
            return
        elif topic == self.state_topic:
            if self.views.decimator.due(stamp * 1e-9):
                self.pending.append((stamp, bytes(data)))
                self._drain(bag)
        elif topic in self.history:
            self.history[topic].append((stamp, bytes(data)))
            self._drain(bag)
        elif topic == T.EFFECTIVENESS:
            self.effectiveness = bytes(data)

    def _ready(self, stamp):
        """Whether every partner of the view at ``stamp`` has come (one publisher per topic keeps
        its order, so a later stamp means the step's own is in or lost)."""
        return all(h and h[-1][0] >= stamp for h in self.history.values())

    def _drain(self, bag):
        while self.pending and (self._ready(self.pending[0][0]) or len(self.pending) > self.WAITING):
            self._draw(bag, *self.pending.popleft())

    def flush(self, bag):
        """Draw every view still waiting (at the trial's end)."""
        while self.pending:
            self._draw(bag, *self.pending.popleft())

    def _partner(self, topic, stamp):
        """The serialized partner stamped ``stamp``, else the newest stamped before it, else None."""
        for s, data in reversed(self.history[topic]):
            if s <= stamp:
                return data
        return None

    def _start(self, data):
        from ..viewer.scene import Frame

        try:
            frame = Frame.from_json(deserialize_message(data, String).data)
        except ValueError:
            return  # the controller refuses such a plant too; the bag keeps what it said
        self._begin(frame)

    def _begin(self, frame):
        from ..viewer.standard import StandardViews

        hover = self.scenario.vehicle.hover_thrust / frame.count if self.scenario is not None else 1.5
        self.views = StandardViews(frame, self.rate, hover=hover)

    def _draw(self, bag, stamp, data):
        from ..viewer.encode import marker_array, tf_message
        from ..viewer.standard import MARKERS_TYPE, TF_TYPE

        t_ns, frame_id, child_frame_id, position, quaternion = wire.decode_odometry(data)[:5]
        v = self.views
        v.frame_id, v.child_frame_id = frame_id, child_frame_id
        thrust = self._partner(T.ROTOR_THRUST, stamp)
        if thrust is not None:
            v.set_thrust(wire.decode_joint_state(thrust)[2])
        reference = self._partner(T.REFERENCE_ACTIVE, stamp)
        if reference is not None:
            p = deserialize_message(reference, PoseStamped).pose.position
            v.set_reference((p.x, p.y, p.z))
        if self.effectiveness is not None:
            v.set_effectiveness(deserialize_message(self.effectiveness, Float64MultiArray).data)
        drawn = v.state(t_ns, position, quaternion)
        if drawn is None:
            return
        bag.write(T.TF, TF_TYPE, t_ns, tf_message(drawn[0]))
        bag.write(T.MARKERS, MARKERS_TYPE, t_ns, marker_array(drawn[1]))
        self.written += 1


def _peek_stamp(data):
    """header.stamp of a serialized stamped message without decoding all of it: after the
    4-byte CDR encapsulation header come header.stamp.sec (int32) and .nanosec (uint32)."""
    order = "little" if data[1] & 1 else "big"  # encapsulation kind: 0x0001 = CDR_LE
    sec = int.from_bytes(data[4:8], order, signed=True)
    nanosec = int.from_bytes(data[8:12], order)
    return sec * 1_000_000_000 + nanosec


def main(args=None):
    return spin_nodes([RecorderNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
