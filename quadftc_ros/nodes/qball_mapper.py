"""qball_mapper: per-rotor thrust commands -> PWM duty for the Qball-X4 motors, using the
measured battery voltage (compensation on) or the nominal one (off).

It sits between controller and plant: /quadftc/rotor_cmd + /quadftc/battery in,
/quadftc/rotor_pwm out, stamped with the command's time so the lockstep loop stays exact. It
reports saturation on /diagnostics and publishes the equivalent effectiveness (thrust the duties
give at the measured voltage over the thrust commanded): the thesis' view of battery sag as a
partial actuator loss, read off directly.
"""

import math

from rclpy.node import Node
from sensor_msgs.msg import BatteryState, JointState
from std_msgs.msg import Float64MultiArray

from .. import topics as T
from ..core.vehicle.geometry import preset
from ..qball.motor import MotorParams, pwm_command
from ..topics import rel
from .conversions import labelled_array, rotor_message, rotor_values, stamp_to_ns
from .diagnostics import Diagnostics
from .parameters import ParameterTable
from .qos import RELIABLE
from .runtime import EndWithTrial, spin_nodes
from .specs import QBALL_MAPPER, group

KEEP = 1000  # battery readings kept to pair with late commands
ROTORS = preset("thesis_plus").names  # the Qball-X4 is a '+' quadrotor


def _check(p):
    if p["motor.pwm_min"] >= p["motor.pwm_max"]:
        return "motor.pwm_min must be below motor.pwm_max"
    return None


VOLTAGE_MAX = 30.0  # V: far above any Qball pack, below anything absurd


class QballMapperNode(Node):
    def __init__(self, **kwargs):
        super().__init__("qball_mapper", **kwargs)
        self.table = ParameterTable(self, QBALL_MAPPER, extra_check=_check, on_change=self._on_change)
        p = self.table.values()
        self.compensation = p["compensation"]  # kept here: it is read on every command
        self.motor = MotorParams(**group(p, "motor."))
        self.pub_pwm = self.create_publisher(JointState, rel(T.ROTOR_PWM), RELIABLE)
        self.pub_eq = self.create_publisher(Float64MultiArray, rel(T.EQUIVALENT_EFFECTIVENESS), RELIABLE)
        self.diag = Diagnostics(self, "qball_mapper")
        self.on_trial_end = None  # set by spin_nodes when the mapper is alone in its process
        EndWithTrial(self)
        self.create_subscription(JointState, rel(T.ROTOR_CMD), self._on_command, RELIABLE)
        self.create_subscription(BatteryState, rel(T.BATTERY), self._on_battery, RELIABLE)
        self._voltage = {}  # t_ns -> measured voltage
        self._pending = {}  # t_ns -> thrust command waiting for its battery reading
        self._saturated = False
        self._min_recorders = p["min_recorders"]
        self._ready = self._min_recorders == 0
        self._msg = rotor_message(0, (0.0,) * 4, ROTORS)

    def _on_change(self, changed):
        if "compensation" in changed:
            self.compensation = changed["compensation"]

    def _on_battery(self, msg):
        t = stamp_to_ns(msg.header.stamp)
        if not (math.isfinite(msg.voltage) and 0.0 < msg.voltage <= VOLTAGE_MAX):
            # a reading no 3-cell pack gives (NaN, negative, a forger's): refused, not mapped with
            reason = f"ignored battery reading: voltage must be in (0, {VOLTAGE_MAX}] V, got {msg.voltage!r}"
            self.get_logger().warning(reason)
            self.diag.publish("error", reason, stamp_ns=t)
            return
        self._voltage[t] = msg.voltage
        if len(self._voltage) > KEEP:
            for old in sorted(self._voltage)[:-KEEP]:
                del self._voltage[old]
        if t in self._pending:
            self._map(t, self._pending.pop(t))

    def _on_command(self, msg):
        t = stamp_to_ns(msg.header.stamp)
        try:
            thrust = rotor_values(msg, ROTORS)
        except ValueError as exc:
            self.get_logger().warning(f"ignored rotor command: {exc}")
            self.diag.publish("warn", f"ignored rotor command: {exc}", stamp_ns=t)
            return
        if t in self._voltage:
            self._map(t, thrust)
        else:
            self._pending[t] = thrust  # the battery reading of this step is still on its way

    def _outputs_ready(self):
        if not self._ready:
            n = self._min_recorders
            self._ready = self.pub_pwm.get_subscription_count() >= 1 + n and self.pub_eq.get_subscription_count() >= n
        return self._ready

    def _map(self, t_ns, thrust):
        if not self._outputs_ready():
            return  # the plant re-sends its state; the command comes again
        v = self._voltage[t_ns]
        duty, beq, sat = pwm_command(self.motor, thrust, v, self.compensation)
        self.pub_pwm.publish(rotor_message(t_ns, duty, ROTORS, self._msg))
        self.pub_eq.publish(labelled_array(beq, "b_eq 1..4"))
        if sat != self._saturated:
            self._saturated = sat
            if sat:
                msg = f"PWM saturated at [{self.motor.pwm_min}, {self.motor.pwm_max}] for thrust {list(thrust)} N"
                self.get_logger().warning(msg)
                self.diag.publish("warn", msg, {"voltage": v}, stamp_ns=t_ns)
            else:
                self.diag.publish("ok", "PWM back inside its limits", {"voltage": v}, stamp_ns=t_ns)


def main(args=None):
    return spin_nodes([QballMapperNode], args)


if __name__ == "__main__":
    raise SystemExit(main())
