"""Helpers shared by the nodes: parameter declaration from specs, QoS, executors, main()."""

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.task import Future
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from .. import topics as T
from ..core.textio import printable

# Reliable keep-last on the publisher side drops samples a slow subscriber has not acknowledged
# once the history is full; 10,000 is 10 s of a 1 kHz loop, so the recorder never loses any.
RELIABLE = QoSProfile(
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
LATCHED = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
LATCHED_MANY = QoSProfile(  # a latched topic with several publishers, each of whose last message counts
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
# Fault commands and their answers: keep all, so a burst is held back by reliable flow control
# instead of dropped, and every command that reaches the wire is answered (a deep keep-last queue
# costs Fast DDS more per message the deeper it is: depth 100,000 took 1.8 ms a command).
EVERY_COMMAND = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_ALL,
)
# A controller's state input: the newest state only. A controller that falls behind a realtime plant
# then answers the state that is current, not a queue of old ones (lockstep has one state in flight).
NEWEST = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
# The recorder must not lose a message even when it falls behind a fast lockstep loop.
RECORDING = QoSProfile(
    depth=100000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)

LEVELS = {
    "ok": DiagnosticStatus.OK,
    "warn": DiagnosticStatus.WARN,
    "error": DiagnosticStatus.ERROR,
    "stale": DiagnosticStatus.STALE,
}


def ns_to_stamp(t_ns, msg_time):
    msg_time.sec, msg_time.nanosec = divmod(int(t_ns), 1_000_000_000)
    return msg_time


def stamp_to_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def descriptor(spec):
    d = ParameterDescriptor(
        description=f"{spec.description}" + (f" [{spec.units}]" if spec.units else ""), read_only=spec.read_only
    )
    if spec.choices:
        d.additional_constraints = "one of: " + ", ".join(spec.choices)
    if spec.low is not None and spec.high is not None:
        if spec.kind == "int":
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)]
        elif spec.kind == "double":
            d.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
            ]
        else:
            d.additional_constraints = f"each value in [{spec.low}, {spec.high}]"
    return d


class ParameterTable:
    """Declares a node's parameters from specs and refuses invalid sets with a reason.

    rclpy enforces the ranges of scalar parameters itself; this adds finiteness, array
    lengths and ranges, choices, and a node-specific cross-check (``extra_check``), all applied
    to the start-up values and to every later set.
    Accepted changes reach ``on_change`` after they are applied (post-set callback).
    """

    def __init__(self, node, specs, on_change=None, extra_check=None):
        self.node = node
        self.specs = {s.name: s for s in specs}
        self.extra_check = extra_check
        for s in specs:
            node.declare_parameter(s.name, s.default, descriptor(s))
        # Validate what the overrides put in at start-up too: refuse to start on bad values.
        for s in specs:
            reason = s.validate(self.get(s.name))
            if reason:
                raise ValueError(f"parameter {reason}")
        reason = extra_check(self.values()) if extra_check is not None else None
        if reason:
            raise ValueError(f"parameter {reason}")
        node.add_on_set_parameters_callback(self._on_set)
        if on_change is not None:
            node.add_post_set_parameters_callback(lambda params: on_change({p.name: p.value for p in params}))

    def get(self, name):
        v = self.node.get_parameter(name).value
        return list(v) if self.specs[name].kind == "double[]" else v

    def values(self):
        return {n: self.get(n) for n in self.specs}

    def _on_set(self, params):
        proposed = {}
        for p in params:
            spec = self.specs.get(p.name)
            if spec is None:
                continue  # use_sim_time and friends
            value = list(p.value) if spec.kind == "double[]" and p.value is not None else p.value
            reason = spec.validate(value)
            if reason:
                self.node.get_logger().warning(f"refused parameter change: {reason}")
                return SetParametersResult(successful=False, reason=reason)
            proposed[p.name] = value
        if self.extra_check is not None and proposed:
            reason = self.extra_check({**self.values(), **proposed})
            if reason:
                self.node.get_logger().warning(f"refused parameter change: {reason}")
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)


def steady_timer(node, period, callback):
    """A timer on the steady clock: watchdogs and status keep running when a node is on
    use_sim_time and /clock stops (a dead plant is exactly when they are needed). One clock per
    node (rclpy warns when one clock carries many timers, as it would in a composed graph)."""
    from rclpy.clock import Clock, ClockType

    clock = getattr(node, "_steady_clock", None)
    if clock is None:
        clock = node._steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
    return node.create_timer(period, callback, clock=clock)


class Waiting:
    """Says what a node waits for: one INFO line when it starts waiting, a WARN every ``every`` s
    while it still does, and the reason in its 1 Hz status."""

    def __init__(self, node, every=5.0):
        self.node = node
        self.every = every
        self.what = None
        self._since = None
        self._said = None

    def update(self, what):
        """``what``: text of what is missing, or None when nothing is."""
        now = time.monotonic()
        if what is None:
            if self.what is not None:
                self.node.get_logger().info(f"no longer waiting (after {now - self._since:.1f} s)")
            self.what = None
            return
        if self.what is None:
            self._since = self._said = now
            self.node.get_logger().info(f"waiting for {what}")
        elif now - self._said >= self.every:
            self._said = now
            self.node.get_logger().warning(f"still waiting for {what} ({now - self._since:.0f} s)")
        self.what = what


TRIAL_ENDED = ("finished", "diverged", "failed")


class EndWithTrial:
    """A node started alone (``ros2 run``) ends ``exit_after_trial`` s after the trial ends, so a
    trial run by hand exits by itself; 0 keeps it running. The plant calls ``trial_ended`` itself;
    the others learn it from the plant's latched trial status. ``ready``: a further condition (the
    plant waits for its recorders to have caught up, at most 30 s more)."""

    def __init__(self, node, watch_status=True, ready=None):
        self.node, self._ready = node, ready
        self._topic = rel(T.TRIAL_STATUS)
        self._at = None
        self.ended = False  # the trial has ended (a silent plant is then no news)
        if watch_status:
            node.create_subscription(String, self._topic, self._on_status, LATCHED)
        steady_timer(node, 0.1, self._tick)

    def _on_status(self, msg):
        try:
            state = json.loads(msg.data).get("state")
        except (ValueError, AttributeError):
            return
        if state in TRIAL_ENDED:
            n = self.node.count_publishers(self._topic)
            if n != 1:  # a second source (another trial, a forger): not the plant's word; the plant fails it
                self.node.get_logger().warning(f"trial status '{state}' ignored: {n} publishers on it")
                return
            self.trial_ended()

    def trial_ended(self):
        self.ended = True
        delay = self.node.get_parameter("exit_after_trial").value
        if self._at is None and delay > 0:
            self._at = time.monotonic() + delay

    def _tick(self):
        if self._at is None or self.node.on_trial_end is None or time.monotonic() < self._at:
            return
        if self._ready is not None and not self._ready() and time.monotonic() < self._at + 30.0:
            return
        self._at = float("inf")
        self.node.get_logger().info("the trial has ended: exiting (exit_after_trial)")
        self.node.on_trial_end()


def rel(topic):
    """A topic name relative to the node's namespace ('/quadftc/odom' -> 'quadftc/odom'), so
    `--ros-args -r __ns:=/uav1` moves a whole trial graph to /uav1/... and several vehicles share
    one ROS graph. /diagnostics stays global (the aggregator's topic); the topic table, the bags and
    the analysis keep the canonical absolute names."""
    return topic if topic == "/diagnostics" else topic.lstrip("/")


def second_sources(node, topics):
    """'N publishers on TOPIC' for each of ``topics`` that has more than one: a second plant,
    controller or schedule source on the same graph (another trial on this ROS domain, or a
    forger). Each of these topics has exactly one publisher in a trial."""
    out = []
    for topic in topics:
        n = node.count_publishers(rel(topic))
        if n > 1:
            out.append(f"{n} publishers on {node.resolve_topic_name(rel(topic))}")
    return out


class LogLimiter:
    """At most ``per_second`` log lines per second through rclpy's logger (about 6 ms a line: it
    inspects the caller's source each time), the rest counted and reported in the next line, so a
    burst of 10,000 commands costs their parsing, not 60 s of logging. Text is escaped."""

    def __init__(self, node, per_second=10):
        self.logger = node.get_logger()
        self.per_second = per_second
        self._window = 0.0
        self._count = 0
        self.suppressed = 0

    def __call__(self, level, text):
        now = time.monotonic()
        if now - self._window >= 1.0:
            self._window, self._count = now, 0
        if self._count >= self.per_second:
            self.suppressed += 1
            return
        self._count += 1
        if self.suppressed:
            text = f"{text} ({self.suppressed} similar line(s) not logged)"
            self.suppressed = 0
        text = printable(text)
        # one call site per severity: rclpy refuses a second severity from the same line
        if level == "error":
            self.logger.error(text)
        elif level == "warning":
            self.logger.warning(text)
        else:
            self.logger.info(text)


class Diagnostics:
    """Publishes diagnostic_msgs/DiagnosticArray for one node."""

    def __init__(self, node, name):
        self.node = node
        self.name = name
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        ns = node.get_namespace()
        # several vehicles share the one /diagnostics topic: their statuses carry the namespace
        self.status_name = f"quadftc: {name}" if ns == "/" else f"quadftc: {ns.strip('/')}/{name}"

    def publish(self, level, message, values=None, stamp_ns=None):
        arr = DiagnosticArray()
        if stamp_ns is not None:
            ns_to_stamp(stamp_ns, arr.header.stamp)
        else:
            arr.header.stamp = self.node.get_clock().now().to_msg()
        st = DiagnosticStatus(level=LEVELS[level], name=self.status_name, message=message, hardware_id="quadftc_sim")
        st.values = [KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()]
        arr.status = [st]
        self.pub.publish(arr)


def make_executor(context=None):
    """rclpy.experimental.EventsExecutor when available (several times faster), else the default."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except Exception:  # noqa: BLE001 - older rclpy or a build without it
        return SingleThreadedExecutor(context=context)


def spin_nodes(node_factories, args=None, context=None, timeout=None, nodes=None, domain_id=None):
    """Init rclpy (in ``context``, default the global one), build the nodes, spin until shutdown,
    a node has finished its job (the recorder) or ``timeout`` s; clean up either way.

    ``nodes``, if given, collects the nodes built, for a caller that reads them afterwards.
    Returns the exit code: 0, 2 when a start-up parameter was refused, or a node's own
    ``exit_code`` (the plant's start timeout: 1).
    """
    stop = Future()  # completed by a node that has finished its job (the recorder), or by SIGINT / SIGTERM
    restore = _stop_on_signals(stop) if context is None else None
    if restore is not None:
        # rclpy's own handler raises KeyboardInterrupt wherever the main thread is, often inside a
        # timer callback (a FATAL "Exception in 'timers' callback" on Ctrl-C); ours only ends the spin.
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=args, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    else:
        rclpy.init(args=args, context=context, domain_id=domain_id)
    nodes = [] if nodes is None else nodes
    executor = make_executor(context)
    extra = {} if context is None else {"context": context}
    deadline = None if timeout is None else time.monotonic() + timeout
    code = 0
    try:
        for factory in node_factories:
            node = factory(**extra)
            if node is None:  # a factory may decline (an optional node)
                continue
            nodes.append(node)
            executor.add_node(node)
            if hasattr(node, "on_done"):
                node.on_done = lambda: stop.done() or stop.set_result(True)
            if hasattr(node, "on_trial_end") and len(node_factories) == 1:
                # alone in its process (ros2 run): the process ends with the trial. Composed, the
                # recorder's end is the process's end.
                node.on_trial_end = lambda: stop.done() or stop.set_result(True)
        # EventsExecutor's spin_until_future_complete never returned here without a timeout.
        while rclpy.ok(context=context) and not stop.done() and (deadline is None or time.monotonic() < deadline):
            executor.spin_until_future_complete(stop, timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:  # a refused start-up parameter: say which, exit 2
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        code = max([code] + [getattr(n, "exit_code", 0) for n in nodes])
        for n in nodes:
            closer = getattr(n, "close", None)
            if closer:
                closer()
            executor.remove_node(n)
            n.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
        if restore is not None:
            restore()
    return code


def _stop_on_signals(stop):
    """SIGINT / SIGTERM complete ``stop`` (the spin ends and every node closes cleanly); a second
    SIGINT raises KeyboardInterrupt as usual. Returns a function restoring the previous handlers,
    or None off the main thread (signals can only be handled there)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    previous = {}

    def handler(signum, frame):
        if stop.done():
            raise KeyboardInterrupt
        stop.set_result(signal.Signals(signum).name)

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)

    def restore():
        for sig, h in previous.items():
            signal.signal(sig, h)

    return restore
