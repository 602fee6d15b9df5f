"""The ``qball`` section of a scenario (Ch. 6): battery and motors of the Qball-X4, and whether
the mapper compensates the battery voltage. Registered with the scenario parser on import of
``quadftc_ros.qball``, so the core never imports this package; the core engine only calls the
``powertrain`` and ``command_map`` it is handed.
"""

from dataclasses import dataclass

from ..core.errors import ParameterError, ScenarioError
from .motor import MotorParams, pwm_command
from .params import battery_from_spec
from .powertrain import Powertrain

QBALL_KEYS = {"battery", "motor", "compensation"}


@dataclass(frozen=True)
class QballConfig:
    """PWM-commanded rotors fed by a battery; the mapper compensates voltage or not."""

    battery: object  # BatteryParams
    motor: MotorParams
    compensation: bool

    def powertrain(self):
        """The plant's actuators: a new battery and motors (they hold state)."""
        return Powertrain(self.battery, self.motor)

    def command_map(self):
        """The qball_mapper's step: (rotor thrust commands N, measured voltage V) ->
        (PWM duties, values for the trace). The same function the mapper node runs."""
        motor, comp = self.motor, self.compensation

        def mapped(thrust, voltage):
            duty, beq, _ = pwm_command(motor, thrust, voltage, comp)
            return duty, {"voltage": voltage, "pwm": duty, "beq": beq}

        return mapped


def parse_qball(source, q, vehicle):
    if not isinstance(q, dict) or set(q) - QBALL_KEYS:
        raise ScenarioError(source, "qball", f"expected a mapping with keys {', '.join(sorted(QBALL_KEYS))}")
    if vehicle.geometry.count != 4:
        raise ScenarioError(
            source, "qball", f"the Qball-X4 has 4 rotors; the vehicle geometry has {vehicle.geometry.count}"
        )
    comp = q.get("compensation", False)
    if not isinstance(comp, bool):
        raise ScenarioError(source, "qball.compensation", f"expected true or false, got {comp!r}")
    try:
        motor = MotorParams(**(q.get("motor") or {}))
    except TypeError as exc:
        raise ScenarioError(source, "qball.motor", f"unknown key ({exc})") from None
    except ParameterError as exc:
        raise ScenarioError(source, "qball.motor", str(exc)) from None
    try:
        battery = battery_from_spec(q.get("battery"), vehicle, motor)
    except (ParameterError, TypeError) as exc:
        raise ScenarioError(source, "qball.battery", str(exc)) from None
    return QballConfig(battery, motor, comp)
