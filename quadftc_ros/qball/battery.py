"""A lithium-polymer pack: open-circuit voltage from state of charge, internal resistance,
charge counted from the current drawn, measurement noise and ripple.

Terminal voltage V = n_cells * OCV(soc) - I * R + ripple(t); the measured voltage adds
Gaussian noise (seeded, so trials are repeatable).
"""

import math
import random
from dataclasses import dataclass

from ..core.errors import ParameterError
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


class Battery:
    def __init__(self, params: BatteryParams):
        self.params = params
        self.soc = params.soc
        self._rng = random.Random(params.seed)
        self.current = 0.0
        self.voltage = params.cells * cell_ocv(self.soc)

    def step(self, t, current, dt):
        """Draw ``current`` (A) for ``dt`` (s) from time ``t``; return the terminal voltage at t."""
        p = self.params
        self.current = current
        ripple = p.ripple_amplitude * math.sin(2 * math.pi * p.ripple_frequency * t)
        self.voltage = max(0.0, p.cells * cell_ocv(self.soc) - current * p.resistance + ripple)
        self.soc = max(0.0, self.soc - current * dt / p.capacity_as)
        return self.voltage

    def measure(self):
        return self.voltage + (self._rng.gauss(0.0, self.params.noise_std) if self.params.noise_std else 0.0)
