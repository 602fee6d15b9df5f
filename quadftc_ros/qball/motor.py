"""Qball-X4 rotors: PWM duty -> thrust through a first-order lag with a voltage-dependent gain,
and the inverse map the qball_mapper applies.

    F_i = K(V) * omega / (s + omega) * u_i,   K(V) = K_nom * (V / V_nom)^p
u_i is the PWM duty in [pwm_min, pwm_max]. K_nom = 120 N and omega = 15 rad/s are the figures a
public description of the Qball-X4 gives for F = K w/(s + w) u; the voltage law (rotor speed
proportional to voltage, thrust to speed squared: p = 2) and V_nom = 11.3 V are this package's
assumptions, configurable. V_nom is the voltage K was identified at; it is set to the 'stable'
battery preset's voltage at hover, because the thesis treats that condition as the healthy one
and the full and low batteries as deviations from it. The lag is integrated exactly over each
physics step.
"""

import math
from dataclasses import dataclass

from ..core.errors import ParameterError
from ..core.params import check_finite


@dataclass(frozen=True)
class MotorParams:
    """gain            K_nom: thrust per unit duty at V_nom, N
    bandwidth          omega, rad/s
    nominal_voltage    V_nom, V
    voltage_exponent   p in K(V) = K_nom (V/V_nom)^p
    pwm_min, pwm_max   duty limits
    current_coeff      current per motor = current_coeff * F^1.5, A/N^1.5 (momentum theory: P ~ T^1.5)
    """

    gain: float = 120.0
    bandwidth: float = 15.0
    nominal_voltage: float = 11.3
    voltage_exponent: float = 2.0
    pwm_min: float = 0.0
    pwm_max: float = 1.0
    current_coeff: float = 0.6

    def __post_init__(self):
        check_finite("motor.gain", self.gain, 0.0, 1e5, low_open=True)
        check_finite("motor.bandwidth", self.bandwidth, 0.0, 1e5, low_open=True)
        check_finite("motor.nominal_voltage", self.nominal_voltage, 0.0, 1e3, low_open=True)
        check_finite("motor.voltage_exponent", self.voltage_exponent, 0.0, 4.0)
        check_finite("motor.pwm_min", self.pwm_min, 0.0, 1.0)
        check_finite("motor.pwm_max", self.pwm_max, 0.0, 1.0)
        check_finite("motor.current_coeff", self.current_coeff, 0.0, 100.0)
        if self.pwm_min >= self.pwm_max:
            raise ParameterError(f"motor.pwm_min ({self.pwm_min}) must be below motor.pwm_max ({self.pwm_max})")

    def gain_at(self, voltage):
        return self.gain * (max(voltage, 0.0) / self.nominal_voltage) ** self.voltage_exponent


def thrust_to_pwm(params: MotorParams, thrust, voltage=None):
    """Duty per rotor for thrust commands (N); ``voltage`` None = no compensation (V_nom).

    Returns (duties, saturated)."""
    k = params.gain_at(params.nominal_voltage if voltage is None else voltage)
    out, sat = [], False
    for f in thrust:
        u = f / k if k > 0 else params.pwm_max
        if u < params.pwm_min:
            u, sat = params.pwm_min, True
        elif u > params.pwm_max:
            u, sat = params.pwm_max, True
        out.append(u)
    return tuple(out), sat


def pwm_command(params: MotorParams, thrust, voltage, compensation):
    """The qball_mapper's step, shared by its node and the offline engine: PWM duties for thrust
    commands (N) with the measured ``voltage`` (compensation) or the nominal one, the equivalent
    effectiveness they give at ``voltage``, and whether any duty saturated."""
    duty, sat = thrust_to_pwm(params, thrust, voltage if compensation else None)
    return duty, equivalent_effectiveness(params, thrust, duty, voltage), sat


def equivalent_effectiveness(params: MotorParams, thrust_cmd, duty, voltage):
    """Steady-state thrust the duties give at ``voltage`` over the thrust commanded, per rotor:
    the thesis' view of battery sag as a partial loss of effectiveness (1 = none)."""
    actual = pwm_to_thrust(params, duty, voltage)
    return tuple(a / c if abs(c) > 1e-12 else 1.0 for a, c in zip(actual, thrust_cmd))


def pwm_to_thrust(params: MotorParams, duty, voltage):
    """Steady-state thrust (N) for duties at ``voltage``."""
    k = params.gain_at(voltage)
    return tuple(k * min(max(u, params.pwm_min), params.pwm_max) for u in duty)


class Rotors:
    """The four rotor thrust states under the first-order lag."""

    def __init__(self, params: MotorParams, thrust=(0.0, 0.0, 0.0, 0.0)):
        self.params = params
        self.thrust = list(thrust)

    def advance(self, duty, voltage, h):
        target = pwm_to_thrust(self.params, duty, voltage)
        a = math.exp(-self.params.bandwidth * h)
        self.thrust = [ft + (f - ft) * a for f, ft in zip(self.thrust, target)]
        return tuple(self.thrust)

    def current(self):
        c = self.params.current_coeff
        return sum(c * max(f, 0.0) ** 1.5 for f in self.thrust)
