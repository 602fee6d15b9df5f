"""What the vehicle's state sensor reports: the true state as an Odometry carries it, plus seeded
measurement noise (white noise and a bias random walk) and the sensor faults of the fault state
(bias, drift, frozen output). Off unless a scenario has a ``sensor`` section: then the plant
publishes the measurement on /quadftc/odom (what the controller sees, as /odom is on a real
robot) and the true state on /quadftc/ground_truth (what the bag's metrics use).

Channels, in Odometry's frames (REP-105): x, y, z position (world, m), vx, vy, vz velocity (body,
m/s), roll, pitch, yaw (ZYX, rad; the quaternion is built from the noisy angles), p, q, r body rates
(rad/s). The draws come from one seeded stream taken in a fixed order once per control step
(the walk's increments, then the white noise, channel by channel), so the offline engine and the
ROS plant report the same numbers, and a repeated step (the plant re-offering its state) draws
nothing new.
"""

import math
import random
from dataclasses import dataclass

from ..paramspec import check, spec
from ..vehicle.frames import euler_to_quaternion, world_to_body
from .state import SENSOR_BIAS, SENSOR_DRIFT, SENSOR_FREEZE


@dataclass(frozen=True)
class SensorSettings:
    seed: int = spec(0, "seed of the measurement noise (same seed, same noise)", "", 0, 2**31 - 1, integer=True)
    position_noise: float = spec(0.0, "white noise on position, standard deviation", "m", 0.0, 10.0)
    velocity_noise: float = spec(0.0, "white noise on body velocity, standard deviation", "m/s", 0.0, 10.0)
    attitude_noise_deg: float = spec(0.0, "white noise on roll, pitch, yaw, standard deviation", "deg", 0.0, 30.0)
    rates_noise_dps: float = spec(0.0, "white noise on body rates, standard deviation", "deg/s", 0.0, 300.0)
    position_walk: float = spec(
        0.0, "bias random walk on position, standard deviation per sqrt(s)", "m/s^0.5", 0.0, 10.0
    )
    velocity_walk: float = spec(
        0.0, "bias random walk on body velocity, standard deviation per sqrt(s)", "m/s^1.5", 0.0, 10.0
    )
    attitude_walk_deg: float = spec(
        0.0, "bias random walk on roll, pitch, yaw, standard deviation per sqrt(s)", "deg/s^0.5", 0.0, 30.0
    )
    rates_walk_dps: float = spec(
        0.0, "bias random walk on body rates, standard deviation per sqrt(s)", "deg/s^1.5", 0.0, 300.0
    )

    def __post_init__(self):
        check(SensorSettings, vars(self), "sensor.")

    def per_channel(self, dt):
        """(white noise sigma, walk step sigma) per channel, SI units."""
        white = [self.position_noise] * 3 + [self.velocity_noise] * 3
        white += [math.radians(self.attitude_noise_deg)] * 3 + [math.radians(self.rates_noise_dps)] * 3
        walk = [self.position_walk] * 3 + [self.velocity_walk] * 3
        walk += [math.radians(self.attitude_walk_deg)] * 3 + [math.radians(self.rates_walk_dps)] * 3
        return white, [w * math.sqrt(dt) for w in walk]


class Sensor:
    """measure(k, t_ns, plant_state, fault_state) -> the Odometry numbers (position, quaternion,
    body velocity, body rates) the sensor reports at control step k."""

    def __init__(self, settings: SensorSettings, dt):
        self.settings = settings
        self._rng = random.Random(settings.seed)
        self._white, self._walk = settings.per_channel(dt)
        self._walked = [(c, w) for c, w in enumerate(self._walk) if w]
        self._bias = [0.0] * 12
        self._k = -1
        self._out = None  # the channels last reported (a frozen channel keeps its value)
        self._frozen = {}
        self.last = None

    def measure(self, k, t_ns, ps, fault):
        if k == self._k:
            return self.last
        g = self._rng.gauss
        for _ in range(self._k + 1, k + 1):  # the walk, step by step (one step but at the start)
            for c, w in self._walked:
                self._bias[c] += w * g(0.0, 1.0)
        self._k = k
        true = (*ps.position, *world_to_body(ps.velocity, *ps.euler), *ps.euler, *ps.body_rates())
        out = [v + b + (s * g(0.0, 1.0) if s else 0.0) for v, b, s in zip(true, self._bias, self._white)]
        for c, entry in enumerate(fault.sensors or ()):
            mode, value, start = entry
            if mode == SENSOR_BIAS:
                out[c] += value
            elif mode == SENSOR_DRIFT:
                out[c] += value * (t_ns - start) * 1e-9
            elif mode == SENSOR_FREEZE:
                if c not in self._frozen:
                    self._frozen[c] = self._out[c] if self._out is not None else out[c]
                out[c] = self._frozen[c]
            if mode != SENSOR_FREEZE:
                self._frozen.pop(c, None)
        if fault.sensors is None:
            self._frozen.clear()
        self._out = out
        self.last = (tuple(out[0:3]), euler_to_quaternion(*out[6:9]), tuple(out[3:6]), tuple(out[9:12]))
        return self.last
