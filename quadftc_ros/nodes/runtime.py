"""How a node runs: executors, spinning until the job or a signal ends it, steady timers, its end
with the trial, and the check for a second source on topics that have one."""

import json
import sys
import time

import rclpy
import rclpy.parameter
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.task import Future
from std_msgs.msg import String

from .. import topics as T
from ..topics import rel
from .qos import LATCHED


def steady_timer(node, period, callback):
    """A timer on the steady clock: watchdogs and status keep running when a node is on
    use_sim_time and /clock stops (a dead plant is exactly when they are needed). One clock per
    node (rclpy warns when one clock carries many timers, as it would in a composed graph)."""
    from rclpy.clock import Clock, ClockType

    clock = getattr(node, "_steady_clock", None)
    if clock is None:
        clock = node._steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
    return node.create_timer(period, callback, clock=clock)


TRIAL_ENDED = ("finished", "diverged", "failed")

# A command-line tool's node serves nothing (no parameter or type description services): nothing
# is asked of it, and the operator's enclave may only call services, not serve them (security.py).
TOOL_NODE = {
    "start_parameter_services": False,
    "parameter_overrides": [rclpy.parameter.Parameter("start_type_description_service", value=False)],
}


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


# What the graph says of an endpoint whose node it cannot name: not discovered yet, a bare DDS
# application, or a killed node's endpoint whose participant info has gone before its lease ends.
UNNAMED = ("_NODE_NAME_UNKNOWN_", "_CREATED_BY_BARE_DDS_APP_")


def node_fqn(namespace, name):
    return f"{namespace.rstrip('/')}/{name}"


class OneSource:
    """The one node whose messages a subscription obeys (the plant's rotor commands come from the
    controller alone). ``foreign()`` names the other nodes publishing on it: a forger, or another
    trial's controller. By node, not by publisher count: a killed controller's publisher stays in
    the DDS graph until its lease expires (20 s), and a restarted controller of the same name must
    be able to take over. Cheap enough for every message: the graph is asked for names only when
    the subscription's matched-publisher count has changed (or ``force``)."""

    def __init__(self, node, subscription, allowed):
        self._node, self._sub, self.allowed = node, subscription, allowed
        self._count = None  # matched publishers when last found all allowed

    def foreign(self, force=False):
        n = self._sub.get_publisher_count()
        if n == self._count and not force:
            return ()
        names = {
            node_fqn(i.node_namespace, i.node_name)
            for i in self._node.get_publishers_info_by_topic(self._sub.topic_name)
        }
        # an endpoint the graph cannot name is not refused (the 1 Hz forced check names it if a
        # name comes): a killed controller's lingers so, and only enforced enclaves stop bare DDS
        unnamed = {x for x in names if x.rsplit("/", 1)[-1] in UNNAMED}
        out = sorted(names - unnamed - {self.allowed})
        if not out:
            self._count = n
        return tuple(out)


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
        for n in nodes:
            closer = getattr(n, "close", None)
            if closer:
                closer()
            executor.remove_node(n)
            n.destroy_node()
        code = max([code] + [getattr(n, "exit_code", 0) for n in nodes])  # (after close: it may set one)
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
