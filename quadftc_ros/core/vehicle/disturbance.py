"""What the air and the vehicle's balance do to it (flight profile): wind, Dryden gusts, and a
centre of mass away from the rotors' centre. The scenario's ``disturbance`` section.

* Wind: the air moves at a mean velocity (world frame) plus gusts. The airframe's linear drag
  (the vehicle's kd1..kd3, N s/m) acts on the velocity relative to the air (core/vehicle/model.py),
  so a vehicle holding position must lean into the wind until its thrust's horizontal part
  balances kd w, and a vehicle that does not hold position drifts until it moves with the air.
  The thesis' simplified model has no drag, so wind would do nothing there: refused.
* Gusts: per world axis a first-order Gauss-Markov process with the Dryden longitudinal spectrum
  Phi(Omega) = sigma^2 (2 L / pi) / (1 + (L Omega)^2), taken from space to time by the speed at
  which the turbulence passes the vehicle (Taylor's frozen field: for a vehicle holding position
  that is the mean wind speed; at least ``gust_speed_min``). Exact over each control period:
  g(k+1) = a g(k) + sigma sqrt(1 - a^2) n(k), a = exp(-V dt / L), n(k) seeded N(0, 1) draws taken
  x, y, z once per step, g(0) drawn from the stationary distribution. MIL-F-8785C's lateral and
  vertical forms are second order; using the first-order form on all three axes is our
  simplification. Its low-altitude figures give the defaults and the shipped values: at 10 m,
  L_u = L_v = h / (0.177 + 0.000823 h)^1.2 = 67 m and L_w = h = 10 m (h in ft in the formula);
  sigma_w = 0.1 W20 and sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, so a 5 m/s wind
  gives 0.5 and 0.95 m/s.
* Centre of mass offset c (body frame, from the rotors' centre): the rotors' force F then acts
  with arms r_i - c, so the moments about the centre of mass are M - c x F. To hover the vehicle
  needs M = c x F: a steady moment its controller has to find.
"""

import math
import random
from dataclasses import dataclass

from ..faults.sensors import standard_normal
from ..paramspec import check, spec


@dataclass(frozen=True)
class DisturbanceSettings:
    """The scenario's 'disturbance' section."""

    wind: tuple = spec((0.0, 0.0, 0.0), "mean wind: the air's velocity (world x, y, z)", "m/s", -50.0, 50.0, length=3)
    gust_intensity: tuple = spec(
        (0.0, 0.0, 0.0), "gusts: standard deviation per world axis x, y, z (0: none)", "m/s", 0.0, 20.0, length=3
    )
    gust_length: tuple = spec(
        (67.0, 67.0, 10.0),
        "gusts: Dryden scale length per world axis (default: MIL-F-8785C low altitude at 10 m)",
        "m",
        0.1,
        1e4,
        length=3,
    )
    gust_speed_min: float = spec(
        1.0, "the slowest the turbulence passes the vehicle (used when the mean wind is slower)", "m/s", 0.01, 100.0
    )
    seed: int = spec(0, "seed of the gusts (same seed, same gusts)", "", 0, 2**31 - 1, integer=True)
    cog_offset: tuple = spec(
        (0.0, 0.0, 0.0), "centre of mass offset from the rotors' centre (body x, y, z)", "m", -1.0, 1.0, length=3
    )

    def __post_init__(self):
        check(DisturbanceSettings, vars(self), "disturbance.")

    @property
    def gusty(self):
        return any(s > 0.0 for s in self.gust_intensity)

    @property
    def windy(self):
        return self.gusty or any(w != 0.0 for w in self.wind)

    @property
    def offset(self):
        return any(c != 0.0 for c in self.cog_offset)


def gust_coefficients(settings, dt):
    """Per axis (a, b): g(k+1) = a g(k) + b n(k) over a control period dt (module docstring)."""
    w = settings.wind
    speed = max(math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), settings.gust_speed_min)
    out = []
    for sigma, length in zip(settings.gust_intensity, settings.gust_length):
        a = math.exp(-speed * dt / length)
        out.append((a, sigma * math.sqrt(1.0 - a * a)))
    return tuple(out)


def gust_start(gust, sigma, rng):
    """g(0) from the stationary distribution: sigma N(0, 1) per world axis, x, y, z in turn."""
    for k in range(3):
        gust[k] = sigma[k] * standard_normal(rng)


def gust_step(gust, coef, rng):
    """g(k+1) = a g(k) + b n(k) per axis, x, y, z in turn (coef: gust_coefficients)."""
    for k in range(3):
        gust[k] = coef[k][0] * gust[k] + coef[k][1] * standard_normal(rng)


def air_velocity(mean, gust):
    """The air's velocity at the vehicle (world): the mean wind plus the gust."""
    return (mean[0] + gust[0], mean[1] + gust[1], mean[2] + gust[2])


class Air:
    """The air's velocity at the vehicle, control period by control period: ``velocity`` holds
    over the current period, ``advance()`` moves to the next. The arithmetic is gust_start's,
    gust_step's and air_velocity's (step functions the batch engine compiles)."""

    def __init__(self, settings: DisturbanceSettings, dt):
        self.settings = settings
        self.mean = tuple(float(x) for x in settings.wind)
        self._coef = gust_coefficients(settings, dt)
        self._rng = random.Random(settings.seed) if settings.gusty else None
        self.gust = [0.0, 0.0, 0.0]
        if self._rng is not None:
            gust_start(self.gust, settings.gust_intensity, self._rng)
        self.velocity = air_velocity(self.mean, self.gust)

    def advance(self):
        if self._rng is None:
            return
        gust_step(self.gust, self._coef, self._rng)
        self.velocity = air_velocity(self.mean, self.gust)


def about_mass_centre(w, c):
    """The wrench w = (thrust, mx, my, mz, bx, by) of the rotors (moments about their centre) as
    moments about a centre of mass at c (body, m): M - c x F with F = (bx, by, thrust)."""
    thrust, mx, my, mz, bx, by = w
    cx, cy, cz = c
    return (
        thrust,
        mx - (cy * thrust - cz * by),
        my - (cz * bx - cx * thrust),
        mz - (cx * by - cy * bx),
        bx,
        by,
    )
