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
from ..core.paramspec import check, spec


@dataclass(frozen=True)
class MotorParams:
    """The Qball-X4's rotors: F = K(V) omega/(s + omega) u."""

    gain: float = spec(120.0, "K_nom: thrust per unit PWM duty at the nominal voltage", "N", 1e-6, 1e5)
    bandwidth: float = spec(15.0, "omega, the first-order rotor lag in K omega/(s + omega)", "rad/s", 1e-6, 1e5)
    nominal_voltage: float = spec(
        11.3, "battery voltage K was identified at (this package's assumption)", "V", 1e-6, 1e3
    )
    voltage_exponent: float = spec(2.0, "p in K(V) = K_nom (V / V_nom)^p (this package's assumption)", "", 0.0, 4.0)
    pwm_min: float = spec(0.0, "lowest PWM duty", "", 0.0, 1.0)
    pwm_max: float = spec(1.0, "highest PWM duty", "", 0.0, 1.0)
    current_coeff: float = spec(
        0.6,
        "current per motor = coeff * thrust^1.5 (momentum theory; this package's assumption)",
        "A/N^1.5",
        0.0,
        100.0,
    )

    def __post_init__(self):
        check(MotorParams, vars(self), "motor.")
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
