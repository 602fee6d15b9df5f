"""A lithium-polymer pack: open-circuit voltage from state of charge, internal resistance,
charge counted from the current drawn, measurement noise and ripple.

Terminal voltage V = n_cells * OCV(soc) - I * R + ripple(t); the measured voltage adds
Gaussian noise (seeded, so trials are repeatable).
"""

import math
import random
from dataclasses import dataclass

from ..core.errors import ParameterError
from ..core.faults.sensors import standard_normal
from ..core.paramspec import check, spec
from .lipo import OCV_CELL, cell_ocv  # (the cell's curve, shared with the batch engine)

CELL_MIN, CELL_MAX = OCV_CELL[0], OCV_CELL[-1]


@dataclass(frozen=True)
class BatteryParams:
    """The Qball-X4's battery (two 3-cell 2500 mAh LiPo packs, thesis Sec. 6.1); resistance, noise,
    ripple and the OCV curve are this package's assumptions."""

    cells: int = spec(3, "LiPo cells in series per pack", "", 1, 24, integer=True)
    packs: int = spec(2, "packs in parallel", "", 1, 16, integer=True)
    capacity_mah: float = spec(2500.0, "capacity of one pack", "mAh", 1e-3, 1e6)
    resistance: float = spec(0.02, "internal resistance of the whole battery", "ohm", 0.0, 10.0)
    soc: float = spec(0.6, "initial state of charge", "", 0.0, 1.0)
    noise_std: float = spec(0.01, "voltage measurement noise (standard deviation)", "V", 0.0, 5.0)
    ripple_amplitude: float = spec(0.0, "terminal-voltage ripple amplitude (the thesis' full charge)", "V", 0.0, 5.0)
    ripple_frequency: float = spec(2.0, "terminal-voltage ripple frequency", "Hz", 0.0, 1e4)
    seed: int = spec(1, "measurement noise seed", "", 0, 2**31 - 1, integer=True)

    def __post_init__(self):
        check(BatteryParams, vars(self), "battery.")
        for name in ("cells", "packs", "seed"):
            object.__setattr__(self, name, int(getattr(self, name)))

    @property
    def voltage_range(self):
        return self.cells * CELL_MIN, self.cells * CELL_MAX

    @property
    def capacity_as(self):
        """Capacity of the whole battery in ampere-seconds."""
        return self.capacity_mah * 3.6 * self.packs

    @property
    def pack(self):
        """What battery_step takes: (cells, resistance, capacity A s, ripple amplitude, frequency)."""
        return (self.cells, self.resistance, self.capacity_as, self.ripple_amplitude, self.ripple_frequency)


def soc_for_voltage(params, voltage, current):
    """State of charge at which the terminal voltage is ``voltage`` under ``current`` (A)."""
    lo, hi = params.voltage_range
    target = voltage + current * params.resistance
    if not lo <= target <= hi:
        raise ParameterError(
            f"battery voltage {voltage} V under {current:.1f} A is outside the pack's "
            f"range [{lo:.2f}, {hi:.2f}] V (open circuit)"
        )
    a, b = 0.0, 1.0
    for _ in range(60):
        m = 0.5 * (a + b)
        if params.cells * cell_ocv(m) < target:
            a = m
        else:
            b = m
    return 0.5 * (a + b)


def battery_step(pack, charge, t, current, dt):
    """The terminal voltage at t under ``current`` (A), then the charge drawn over dt s: ``charge`` =
    [state of charge, terminal voltage V] in place. ``pack``: BatteryParams.pack."""
    cells, resistance, capacity_as, ripple_amplitude, ripple_frequency = pack
    ripple = ripple_amplitude * math.sin(2 * math.pi * ripple_frequency * t)
    v = cells * cell_ocv(charge[0]) - current * resistance + ripple
    charge[1] = v if v > 0.0 else 0.0  # max(0.0, v)
    soc = charge[0] - current * dt / capacity_as
    charge[0] = soc if soc > 0.0 else 0.0
    return charge


def measured_voltage(voltage, noise_std, rng):
    """The voltage as measured: with seeded Gaussian noise (random.Random's gauss(0, noise_std))."""
    return voltage + (0.0 + standard_normal(rng) * noise_std if noise_std != 0.0 else 0.0)


class Battery:
    def __init__(self, params: BatteryParams):
        self.params = params
        self._rng = random.Random(params.seed)
        self.current = 0.0
        self._charge = [params.soc, params.cells * cell_ocv(params.soc)]

    @property
    def soc(self):
        return self._charge[0]

    @property
    def voltage(self):
        return self._charge[1]

    def step(self, t, current, dt):
        """Draw ``current`` (A) for ``dt`` (s) from time ``t``; return the terminal voltage at t."""
        self.current = current
        return battery_step(self.params.pack, self._charge, t, current, dt)[1]

    def measure(self):
        return measured_voltage(self.voltage, self.params.noise_std, self._rng)
