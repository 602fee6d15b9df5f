"""`quadftc watch`: a running trial as text, one line per period of sim time and one per event
(viewer/text.py), until the trial ends. The PyPI route has no `ros2 topic echo`; this reads the
same topics, best effort (it never holds the lockstep loop back), the true state where a sensor
model is on."""

import json
import os
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from .. import topics as T
from ..viewer.text import TextView
from .conversions import stamp_to_ns
from .qos import LATCHED, VIEW
from .runtime import TOOL_NODE, make_executor

ENDED, NO_TRIAL, GONE, STOPPED = 0, 1, 2, 130  # exit codes


def _print(line):
    print(line, flush=True)  # a pipe or a file sees each line as it comes


def watch(namespace="", every=1.0, timeout=10.0, out=_print, as_json=False, stop=None, on_ready=None):
    """Print the trial under ``namespace`` on this process's ROS domain until it ends (ENDED),
    none publishes a state within ``timeout`` s of wall time (NO_TRIAL), the state's publishers
    are gone for ``timeout`` s without the end having come (GONE: a trial killed, or its end
    status missed), or ``stop()`` turns true (STOPPED; Ctrl-C also stops). ``on_ready()`` is called
    once the subscriptions exist. Returns (exit code, the end status dict or None, a line saying
    which)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"quadftc_watch_{os.getpid()}", namespace=namespace or "/", context=context, **TOOL_NODE)
    executor = make_executor(context)  # the events executor where there is one: it keeps up with 1 kHz
    executor.add_node(node)
    view = TextView(every)
    seen = {"truth": False, "end": None}

    def say(line):
        if line is not None:
            out(json.dumps(line[0]) if as_json else line[1])

    def on_state(msg, truth):
        if truth:
            seen["truth"] = True
        elif seen["truth"]:
            return
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        say(view.state(stamp_to_ns(msg.header.stamp) * 1e-9, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)))

    def on_json(handle):
        def parse(msg):
            try:
                handle(json.loads(msg.data))
            except ValueError:
                pass  # not JSON: not one of ours

        return parse

    def on_modes(d):
        for line in view.on_modes(d):
            say(line)

    def on_status(d):
        line = view.on_status(d)
        if line is not None and seen["end"] is None:
            seen["end"] = d
            say(line)

    sub = node.create_subscription
    odom = sub(Odometry, T.rel(T.ODOM), lambda m: on_state(m, False), VIEW)
    sub(Odometry, T.rel(T.GROUND_TRUTH), lambda m: on_state(m, True), VIEW)
    sub(JointState, T.rel(T.ROTOR_THRUST), lambda m: view.set_thrust(m.effort), VIEW)
    sub(PoseStamped, T.rel(T.REFERENCE_ACTIVE), lambda m: view.set_reference(_xyz(m.pose.position)), VIEW)
    sub(Float64MultiArray, T.rel(T.EFFECTIVENESS), lambda m: say(view.on_effectiveness(m.data)), LATCHED)
    sub(String, T.rel(T.CONTROLLER_MODE), on_json(on_modes), LATCHED)
    sub(String, T.rel(T.FAULT_DETECTION), lambda m: say(view.on_detection(m.data)), LATCHED)
    sub(String, T.rel(T.TRIAL_STATUS), on_json(on_status), LATCHED)
    if on_ready is not None:
        on_ready()
    try:
        end = time.monotonic() + timeout
        while odom.get_publisher_count() == 0 and seen["end"] is None:
            if time.monotonic() > end:
                domain = os.environ.get("ROS_DOMAIN_ID", "0")
                return (
                    NO_TRIAL,
                    None,
                    f"no trial publishes {odom.topic_name} (ROS_DOMAIN_ID={domain}) within {timeout:g} s",
                )
            executor.spin_once(timeout_sec=0.05)
        gone_since = None  # wall time since which nothing publishes the state
        while seen["end"] is None:
            if stop is not None and stop():
                return STOPPED, None, "stopped"
            executor.spin_once(timeout_sec=0.05)
            if odom.get_publisher_count():
                gone_since = None
            elif gone_since is None:
                gone_since = time.monotonic()
            elif time.monotonic() - gone_since > timeout and seen["end"] is None:
                return GONE, None, f"the trial's {odom.topic_name} publishers left without its end status"
        return ENDED, seen["end"], f"trial {seen['end']['state']}"
    except KeyboardInterrupt:
        return STOPPED, None, "stopped"
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _xyz(p):
    return (p.x, p.y, p.z)
