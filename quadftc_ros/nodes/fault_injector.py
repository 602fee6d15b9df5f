"""fault_injector: applies a scenario's fault and uncertainty events on sim time and accepts
faults at run time on /quadftc/fault_command (a JSON or YAML string, see docs/faults.md).

The whole schedule goes to the plant on a latched topic, with each entry's activation time,
so the plant switches faults on exactly the right control step even in lockstep; the plant, which
applies them, publishes the true rotor effectiveness. The injector reads the plant's /clock only
to time commands that give no time, and to refuse a time already past.
"""

import json
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String

from .. import topics as T
from ..core.errors import FaultError, QuadFTCError
from ..core.faults.events import parse_fault_command
from ..core.faults.timeline import FaultSchedule, state_at
from ..core.scenario import SCENARIO_MAX_BYTES, load_scenario
from ..core.textio import TextError, load_yaml, printable
from ..topics import rel
from . import wire
from .conversions import schedule_message
from .diagnostics import Diagnostics, LogLimiter
from .parameters import ParameterTable
from .qos import EVERY_COMMAND, LATCHED, NEWEST
from .runtime import EndWithTrial, spin_nodes, steady_timer
from .specs import FAULT_INJECTOR


class FaultInjectorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("fault_injector", **kwargs)
        self.table = ParameterTable(self, FAULT_INJECTOR)
        p = self.table.values()
        events = []
        n = p["rotors"] or 4
        try:
            if p["scenario"]:
                scenario = load_scenario(p["scenario"])
                n = p["rotors"] or scenario.vehicle.geometry.count
                if n != scenario.vehicle.geometry.count:
                    raise ValueError(
                        f"parameter rotors ({n}) differs from the scenario's geometry "
                        f"({scenario.vehicle.geometry.count} rotors)"
                    )
                events.extend(scenario.schedule.events)
            if p["events"]:
                extra = load_yaml(p["events"], SCENARIO_MAX_BYTES)
                events.extend(FaultSchedule.from_dicts(extra, where="parameter 'events'", n_rotors=n).events)
        except (QuadFTCError, TextError) as exc:
            raise ValueError(f"parameter scenario/events: {exc}") from None
        self.n_rotors = n
        self.schedule = FaultSchedule(sorted(events, key=lambda e: e.time_ns), require_order=False, n_rotors=n)
        self.now_ns = 0  # the plant's clock: the default time of a command, and the earliest allowed
        self.accepted = 0
        self.refused = 0
        self.last_refusal = ""
        self.pub_schedule = self.create_publisher(Float64MultiArray, rel(T.FAULT_SCHEDULE), LATCHED)
        self.pub_result = self.create_publisher(String, rel(T.FAULT_RESULT), EVERY_COMMAND)
        self.diag = Diagnostics(self, "fault_injector")
        self.log = LogLimiter(self)
        # the newest clock only: a queue of 1 kHz clocks behind a busy injector made its 'now' seconds old
        self.create_subscription(Clock, rel(T.CLOCK), self._on_clock, NEWEST, raw=True)
        self.create_subscription(String, rel(T.FAULT_COMMAND), self._on_command, EVERY_COMMAND)
        self.max_events = p["max_events"]
        self._last_accepted = ""
        self._refusals_since = 0
        self._dirty = False  # the schedule changed since it was last published
        self._next_publish = 0.0
        self.pub_schedule.publish(schedule_message(self.schedule.timeline))
        self._batched = p["publish_period"] > 0
        if self._batched:
            steady_timer(self, p["publish_period"], self._publish_schedule)
        steady_timer(self, p["diagnostics_period"], self._diagnostics_tick)
        self.on_trial_end = None  # set by spin_nodes when the injector is alone in its process
        EndWithTrial(self)
        self.get_logger().info(f"{len(self.schedule.events)} scheduled event(s)")

    def _publish_schedule(self, force=False):
        """Publish a changed schedule. A long schedule costs ms to encode (and the plant as much
        to decode): keep that under ~5% of the time, so a burst of commands is answered at the rate
        they can be parsed and the schedule follows in a few updates."""
        now = time.monotonic()
        if self._dirty and (force or now >= self._next_publish):
            self._dirty = False
            self.pub_schedule.publish(schedule_message(self.schedule.timeline))
            self._next_publish = now + 20.0 * (time.monotonic() - now)

    def _on_clock(self, data):
        try:  # raw: a Clock every control step, and only its stamp is needed
            now_ns = wire.decode_clock(data)
        except Exception:  # noqa: BLE001 - forged bytes on /clock must not end the injector
            return
        self.now_ns = now_ns
        self._publish_schedule(force=True)  # a change still waiting goes out before time moves on

    def _state_values(self):
        s = state_at(self.schedule.timeline, self.now_ns)  # (the plant publishes each change as it applies it)
        return {
            "rotor_effectiveness": list(s.rotor_effectiveness),
            "channel_effectiveness": list(s.channel_effectiveness),
            "mass_scale": s.mass_scale,
            "inertia_scale": s.inertia_scale,
        }

    def _on_command(self, msg):
        text = msg.data
        try:
            event = parse_fault_command(text, self.now_ns, self.n_rotors)
        except FaultError as exc:
            self._refuse(text, str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - nothing a user sends may stop the node
            self._refuse(text, f"fault command: {type(exc).__name__}: {exc}")
            return
        if len(self.schedule) + FaultSchedule.size(event) > self.max_events:  # intermittent: its switches count
            self._refuse(text, f"schedule full ({self.max_events} events, parameter max_events)")
            return
        self.schedule.add(event)
        self._dirty = True  # the topic follows in _publish_schedule: O(1) per command
        if not self._batched:
            self._publish_schedule()
        self.accepted += 1
        info = {"accepted": True, "reason": "", "command": event.to_dict(), "time": event.time}
        self.pub_result.publish(String(data=json.dumps(info)))
        self._last_accepted = json.dumps(event.to_dict())  # in the 1 Hz status (not one per command)
        self.log("info", f"fault command accepted: {self._last_accepted}")

    def _refuse(self, text, reason):
        self.refused += 1
        self.last_refusal = reason
        reason = printable(reason.removeprefix("fault command: "))
        self.log("warning", f"refused fault command: {reason}")
        shown = printable(text[:200]) if isinstance(text, str) else ""
        self.pub_result.publish(
            String(data=json.dumps({"accepted": False, "reason": reason, "command": shown, "time": self.now_ns * 1e-9}))
        )
        self._refusals_since += 1  # the 1 Hz status says how many and the last reason

    def _diagnostics_tick(self):
        values = self._state_values()
        values.update(
            {
                "accepted": self.accepted,
                "refused": self.refused,
                "last_refusal": self.last_refusal,
                "last_accepted": self._last_accepted,
                "refused_since_last_status": self._refusals_since,
                "scheduled_events": len(self.schedule.events),
            }
        )
        nominal = state_at(self.schedule.timeline, self.now_ns).nominal
        message = "nominal" if nominal else "fault active"
        if self._refusals_since:
            message += f"; {self._refusals_since} fault command(s) refused, last: {self.last_refusal}"
        self.diag.publish(
            "ok" if nominal and not self._refusals_since else "warn",
            message,
            values,
            stamp_ns=self.now_ns,
        )
        self._refusals_since = 0


def main(args=None):
    return spin_nodes([FaultInjectorNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
