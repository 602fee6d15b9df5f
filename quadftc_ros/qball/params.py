"""Qball-X4 configuration and the thesis' three battery conditions.

Vehicle: mass 1.4 kg (public description of the Qball-X4, as quoted in thesis-notes); arm
0.2 m and inertias Jx = Jy = 0.03, Jz = 0.04 kg m^2 are the values third-party papers quote from
Quanser's Qball-X4 manual. Motors: K = 120 N, omega = 15 rad/s (same source). Battery: two
3-cell 2500 mAh LiPo packs (thesis, Sec. 6.1); internal resistance and current law are this
package's assumptions. All are defaults, every one configurable.
"""

from dataclasses import replace

from ..core.errors import ParameterError
from ..core.vehicle.geometry import preset
from ..core.vehicle.params import VehicleParams
from .battery import BatteryParams, soc_for_voltage
from .motor import MotorParams

# The thesis' '+' frame with the Qball's 0.2 m arm; the yaw moment arm is taken equal to it, as
# the thesis does for its own vehicle (Eq. 2-15).
QBALL_VEHICLE = VehicleParams(mass=1.4, inertia=(0.03, 0.03, 0.04), geometry=preset("thesis_plus", 0.2, 0.2))

# The thesis' three conditions (Ch. 6): full charge (oscillating output), stable, low (10.9 V,
# under the 11 V warning). Terminal voltages are at hover current.
PRESETS = {
    "full": {"voltage_at_hover": 12.2, "ripple_amplitude": 0.25, "ripple_frequency": 3.0, "noise_std": 0.05},
    "stable": {"voltage_at_hover": 11.3, "ripple_amplitude": 0.02, "ripple_frequency": 3.0, "noise_std": 0.01},
    "low": {"voltage_at_hover": 10.9, "ripple_amplitude": 0.02, "ripple_frequency": 3.0, "noise_std": 0.02},
}
BATTERY_KEYS = {
    "preset",
    "voltage_at_hover",
    "cells",
    "packs",
    "capacity_mah",
    "resistance",
    "soc",
    "noise_std",
    "ripple_amplitude",
    "ripple_frequency",
    "seed",
}
MOTOR_KEYS = set(MotorParams.__dataclass_fields__)


def hover_current(vehicle, motor):
    f = vehicle.mass * vehicle.gravity / 4
    return 4 * motor.current_coeff * f**1.5


def battery_from_spec(spec, vehicle, motor):
    """BatteryParams from a scenario's ``qball.battery`` mapping (a preset and/or fields)."""
    spec = dict(spec or {})
    unknown = sorted(set(spec) - BATTERY_KEYS)
    if unknown:
        raise ParameterError(
            f"battery: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(BATTERY_KEYS))})"
        )
    preset = spec.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise ParameterError(f"battery.preset: must be one of {', '.join(PRESETS)}, got {preset!r}")
        spec = {**PRESETS[preset], **spec}
    v_hover = spec.pop("voltage_at_hover", None)
    params = BatteryParams(**spec)
    if v_hover is not None:
        if "soc" in spec:
            raise ParameterError("battery: give either 'soc' or 'voltage_at_hover', not both")
        params = replace(params, soc=soc_for_voltage(params, float(v_hover), hover_current(vehicle, motor)))
    return params
