"""`quadftc fault`: one fault command to a running trial's fault injector, and its answer. The
PyPI route has no `ros2 topic pub`; this is the same message on the same topic, and it waits for
the injector's verdict on /quadftc/fault_command_result instead of leaving the user to watch it."""

import json
import os
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from .. import topics as T
from .qos import EVERY_COMMAND
from .runtime import TOOL_NODE

NO_INJECTOR, ACCEPTED, REFUSED = 1, 0, 2  # exit codes


def send(text, namespace="", timeout=10.0):
    """Send ``text`` (a JSON or YAML fault command, docs/faults.md) to the fault injector under
    ``namespace`` on this process's ROS domain. Returns (exit code, the answer dict or None, a line
    to print): ACCEPTED, REFUSED (the injector's reason), or NO_INJECTOR when none subscribes or
    answers within ``timeout`` seconds (wall clock: a user waiting at a prompt). The first answer
    after the command is taken as its own: the injector answers every command in the order they
    arrive."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"quadftc_fault_{os.getpid()}", namespace=namespace or "/", context=context, **TOOL_NODE)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    answers = []
    try:
        node.create_subscription(String, T.rel(T.FAULT_RESULT), lambda m: answers.append(m.data), EVERY_COMMAND)
        pub = node.create_publisher(String, T.rel(T.FAULT_COMMAND), EVERY_COMMAND)
        topic = pub.topic_name
        end = time.monotonic() + timeout
        # both ends matched: the injector's subscription to the command and its result publisher to us
        while time.monotonic() < end and (pub.get_subscription_count() == 0 or not node.count_publishers(
            node.resolve_topic_name(T.rel(T.FAULT_RESULT))
        )):  # fmt: skip
            executor.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() == 0:
            domain = os.environ.get("ROS_DOMAIN_ID", "0")
            return NO_INJECTOR, None, f"no fault injector on {topic} (ROS_DOMAIN_ID={domain}) within {timeout:g} s"
        pub.publish(String(data=text))
        while time.monotonic() < end and not answers:
            executor.spin_once(timeout_sec=0.05)
        if not answers:
            return NO_INJECTOR, None, f"the fault injector on {topic} did not answer within {timeout:g} s"
        answer = json.loads(answers[0])
        if answer.get("accepted"):
            return ACCEPTED, answer, f"accepted: {json.dumps(answer['command'])} at t={answer['time']:g} s"
        return REFUSED, answer, f"refused: {answer.get('reason', '')}"
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
