"""A lithium-polymer pack: open-circuit voltage from state of charge, internal resistance,
charge counted from the current drawn, measurement noise and ripple.

Terminal voltage V = n_cells * OCV(soc) - I * R + ripple(t); the measured voltage adds
Gaussian noise (seeded, so trials are repeatable).
"""

import math
import random
from bisect import bisect_left
from dataclasses import dataclass

from ..core.errors import ParameterError
from ..core.params import check_finite

# Open-circuit voltage of one LiPo cell vs state of charge (typical curve of a 1C discharge at
# rest; 3.0 V empty, 4.2 V full).
OCV_SOC = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
OCV_CELL = (3.00, 3.45, 3.68, 3.73, 3.77, 3.80, 3.84, 3.88, 3.93, 3.98, 4.07, 4.20)
CELL_MIN, CELL_MAX = OCV_CELL[0], OCV_CELL[-1]


def cell_ocv(soc):
    soc = min(1.0, max(0.0, soc))
    i = bisect_left(OCV_SOC, soc)
    if i == 0:
        return OCV_CELL[0]
    s0, s1 = OCV_SOC[i - 1], OCV_SOC[i]
    v0, v1 = OCV_CELL[i - 1], OCV_CELL[i]
    return v0 + (v1 - v0) * (soc - s0) / (s1 - s0)


@dataclass(frozen=True)
class BatteryParams:
    """cells            series cells per pack (Qball-X4: 3)
    packs               packs in parallel (Qball-X4: 2 x 2500 mAh)
    capacity_mah        capacity of one pack, mAh
    resistance          internal resistance of the whole battery, ohm
    soc                 initial state of charge, [0, 1]
    noise_std           standard deviation of the voltage measurement noise, V
    ripple_amplitude    amplitude of the terminal-voltage ripple, V (the thesis' full charge)
    ripple_frequency    Hz
    seed                noise seed
    """

    cells: int = 3
    packs: int = 2
    capacity_mah: float = 2500.0
    resistance: float = 0.02
    soc: float = 0.6
    noise_std: float = 0.01
    ripple_amplitude: float = 0.0
    ripple_frequency: float = 2.0
    seed: int = 1

    def __post_init__(self):
        if isinstance(self.cells, bool) or not isinstance(self.cells, int) or not 1 <= self.cells <= 24:
            raise ParameterError(f"battery.cells: must be an integer 1..24, got {self.cells!r}")
        if isinstance(self.packs, bool) or not isinstance(self.packs, int) or not 1 <= self.packs <= 16:
            raise ParameterError(f"battery.packs: must be an integer 1..16, got {self.packs!r}")
        check_finite("battery.capacity_mah", self.capacity_mah, 0.0, 1e6, low_open=True)
        check_finite("battery.resistance", self.resistance, 0.0, 10.0)
        check_finite("battery.soc", self.soc, 0.0, 1.0)
        check_finite("battery.noise_std", self.noise_std, 0.0, 5.0)
        check_finite("battery.ripple_amplitude", self.ripple_amplitude, 0.0, 5.0)
        check_finite("battery.ripple_frequency", self.ripple_frequency, 0.0, 1e4)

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
