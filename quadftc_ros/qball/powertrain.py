"""Battery and four lagged rotors together: the plant's actuators in PWM mode."""

from .battery import Battery
from .motor import Rotors


class Powertrain:
    """Per control step: the rotors follow the duties under the battery's true terminal voltage;
    then the battery is discharged by the current they drew and its voltage measured."""

    def __init__(self, battery_params, motor_params):
        self.motor = motor_params
        self.battery = Battery(battery_params)
        self.rotors = Rotors(motor_params)
        self.battery.step(0.0, 0.0, 0.0)
        self.measured_voltage = self.battery.measure()

    def thrust(self, duty, h):
        return self.rotors.advance(duty, self.battery.voltage, h)

    def end_step(self, t_next, dt):
        self.battery.step(t_next, self.rotors.current(), dt)
        self.measured_voltage = self.battery.measure()
