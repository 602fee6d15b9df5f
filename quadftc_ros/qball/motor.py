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

    @property
    def constants(self):
        """What the step functions take: (gain, bandwidth, nominal voltage, exponent, pwm_min,
        pwm_max, current coefficient)."""
        return (
            self.gain, self.bandwidth, self.nominal_voltage, self.voltage_exponent, self.pwm_min, self.pwm_max,
            self.current_coeff,
        )  # fmt: skip

    def gain_at(self, voltage):
        return gain_at(self.constants, voltage)


def gain_at(motor, voltage):
    """K(V) = K_nom (max(V, 0) / V_nom)^p, N per unit duty. ``motor``: MotorParams.constants."""
    gain, _, nominal, exponent = motor[0], motor[1], motor[2], motor[3]
    v = voltage if not 0.0 > voltage else 0.0  # max(voltage, 0.0)
    return gain * (v / nominal) ** exponent


def duties(motor, thrust, voltage, out):
    """The PWM duty per rotor for thrust commands (N) at ``voltage`` into out; True when any duty
    saturated."""
    pwm_min, pwm_max = motor[4], motor[5]
    k = gain_at(motor, voltage)
    saturated = False
    for i in range(len(thrust)):
        u = thrust[i] / k if k > 0 else pwm_max
        if u < pwm_min:
            u, saturated = pwm_min, True
        elif u > pwm_max:
            u, saturated = pwm_max, True
        out[i] = u
    return saturated


def steady_thrust(motor, duty, voltage, out):
    """Steady-state thrust (N) per rotor for duties at ``voltage``."""
    pwm_min, pwm_max = motor[4], motor[5]
    k = gain_at(motor, voltage)
    for i in range(len(duty)):
        u = pwm_min if pwm_min > duty[i] else duty[i]  # min(max(u, pwm_min), pwm_max)
        u = pwm_max if pwm_max < u else u
        out[i] = k * u
    return out


def rotors_advance(motor, duty, voltage, h, thrust, work):
    """Each rotor's thrust (in place) a physics step of h s on towards K(V) x its duty (the lag
    integrated exactly); work: n."""
    target = steady_thrust(motor, duty, voltage, work)
    a = math.exp(-motor[1] * h)
    for i in range(len(thrust)):
        thrust[i] = target[i] + (thrust[i] - target[i]) * a
    return thrust


def rotors_current(motor, thrust):
    """The current (A) the rotors draw: coeff x thrust^1.5 each."""
    c = motor[6]
    total = 0.0
    for i in range(len(thrust)):
        f = thrust[i] if not 0.0 > thrust[i] else 0.0  # max(f, 0.0)
        total += c * f**1.5
    return total


def thrust_to_pwm(params: MotorParams, thrust, voltage=None):
    """Duty per rotor for thrust commands (N); ``voltage`` None = no compensation (V_nom).

    Returns (duties, saturated)."""
    out = [0.0] * len(thrust)
    sat = duties(params.constants, thrust, params.nominal_voltage if voltage is None else voltage, out)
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
    return tuple(steady_thrust(params.constants, duty, voltage, [0.0] * len(duty)))


class Rotors:
    """The four rotor thrust states under the first-order lag."""

    def __init__(self, params: MotorParams, thrust=(0.0, 0.0, 0.0, 0.0)):
        self.params = params
        self.thrust = list(thrust)
        self._work = [0.0] * len(self.thrust)

    def advance(self, duty, voltage, h):
        return tuple(rotors_advance(self.params.constants, duty, voltage, h, self.thrust, self._work))

    def current(self):
        return rotors_current(self.params.constants, self.thrust)
