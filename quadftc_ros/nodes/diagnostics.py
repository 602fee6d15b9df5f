"""What a node says: its /diagnostics status, rate-limited log lines, and what it waits for."""

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ..core.textio import printable
from .conversions import ns_to_stamp
from .qos import RELIABLE

LEVELS = {
    "ok": DiagnosticStatus.OK,
    "warn": DiagnosticStatus.WARN,
    "error": DiagnosticStatus.ERROR,
    "stale": DiagnosticStatus.STALE,
}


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
