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
from ..vehicle.estimator import ComplementaryFilter
from ..vehicle.frames import body_rates_from_euler_rates, euler_to_quaternion, world_to_body
from .state import ODOMETRY_CHANNELS, SENSOR_BIAS, SENSOR_DRIFT, SENSOR_FREEZE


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
    estimator: str = spec(
        "none",
        "none: the controller reads the sources' channels; complementary: the rates come from a gyro (the "
        "rates_* noise is its), the attitude and velocity from an IMU fused with the pose and velocity "
        "source (core/vehicle/estimator.py)",
        choices=("none", "complementary"),
    )
    accel_noise: float = spec(0.0, "estimator: accelerometer white noise, standard deviation", "m/s^2", 0.0, 100.0)
    accel_walk: float = spec(
        0.0, "estimator: accelerometer bias random walk, standard deviation per sqrt(s)", "m/s^2.5", 0.0, 100.0
    )
    gyro_range_dps: float = spec(2000.0, "estimator: the gyro reads at most this per axis", "deg/s", 1.0, 1e5)
    accel_range: float = spec(
        156.9, "estimator: the accelerometer reads at most this per axis (16 g)", "m/s^2", 1.0, 1e5
    )
    attitude_gain: float = spec(2.0, "estimator: pull of the attitude towards the pose source's", "1/s", 0.0, 1000.0)
    gyro_bias_gain: float = spec(1.0, "estimator: gain of the gyro bias estimate", "1/s^2", 0.0, 1000.0)
    velocity_gain: float = spec(
        5.0, "estimator: pull of the velocity towards the velocity source's", "1/s", 0.0, 1000.0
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


def standard_normal(rng):
    """One N(0, 1) draw of ``rng`` (random.Random's gauss: the batch engine compiles a generator
    that gives the same numbers, see batch/compile.py)."""
    return rng.gauss(0.0, 1.0)


def walk_bias(bias, walk, rng):
    """One control step of the bias random walk: each channel with a walk moves by walk * N(0, 1)."""
    for c in range(12):
        if walk[c] != 0.0:
            bias[c] += walk[c] * standard_normal(rng)
    return bias


def true_channels(s, rigid):
    """The channels of the plant vector s: position (world), velocity (body), ZYX angles, body rates."""
    roll, pitch, yaw = s[6], s[7], s[8]
    b0, b1, b2 = world_to_body((s[3], s[4], s[5]), roll, pitch, yaw)
    if rigid:
        p, q, r = s[9], s[10], s[11]
    else:
        p, q, r = body_rates_from_euler_rates(roll, pitch, s[9], s[10], s[11])
    return (s[0], s[1], s[2], b0, b1, b2, roll, pitch, yaw, p, q, r)


def sense(true, bias, white, rng, out):
    """The channels the sensor reports before its faults: true + bias + white noise (drawn channel
    by channel where its sigma is not 0) into out."""
    for c in range(12):
        out[c] = true[c] + bias[c] + (white[c] * standard_normal(rng) if white[c] != 0.0 else 0.0)
    return out


def sensor_faults(out, sensors, first, t_ns, frozen, held, last, have_last):
    """The fault entry's sensor faults on the reported channels ``out`` (the fault channels
    ``first``, ``first`` + 1, ...: 0 for the odometry's 12, ODOMETRY_CHANNELS for the
    accelerometer's 3): per channel (mode, value, start ns) a bias of value, a drift of value per
    second since start, or a frozen output (the channel keeps what it reported the step before it
    froze: ``last``, if ``have_last``, held in ``held`` while ``frozen``)."""
    for c in range(len(out)):
        mode, value, start = sensors[first + c][0], sensors[first + c][1], sensors[first + c][2]
        if mode == SENSOR_BIAS:
            out[c] += value
        elif mode == SENSOR_DRIFT:
            out[c] += value * (t_ns - start) * 1e-9
        elif mode == SENSOR_FREEZE:
            if not frozen[c]:
                frozen[c] = True
                held[c] = last[c] if have_last else out[c]
            out[c] = held[c]
        if mode != SENSOR_FREEZE:
            frozen[c] = False
    return out


def group_faults(out, sensors, faulted, first, t_ns, frozen, held, last, have_last):
    """A group of channels (fault channels ``first`` ..) through one step of its faults: the
    entry's (``faulted``: whether it has any) or none (nothing frozen), then ``out`` kept as what
    the group last reported. Returns have_last (True)."""
    if faulted:
        sensor_faults(out, sensors, first, t_ns, frozen, held, last, have_last)
    else:
        for c in range(len(frozen)):
            frozen[c] = False
    for c in range(len(out)):
        last[c] = out[c]
    return True


def reported(out):
    """The 13 Odometry numbers of the reported channels (the quaternion from the reported angles)."""
    qx, qy, qz, qw = euler_to_quaternion(out[6], out[7], out[8])
    return (out[0], out[1], out[2], qx, qy, qz, qw, out[3], out[4], out[5], out[9], out[10], out[11])


class Sensor:
    """measure(k, t_ns, plant_state, fault_state) -> the Odometry numbers (position, quaternion,
    body velocity, body rates) the sensor reports at control step k.

    With ``estimator: complementary`` the rate channels are a gyro's (saturating at
    gyro_range_dps), an accelerometer reads the step's mean specific force (the true world
    velocity's change over the step, less gravity, in body axes; noise, bias walk and saturation),
    and the report is the filter's estimate. Its draws come after the channels' (the accelerometer's
    walk, then its white noise), so ``none`` draws what it always drew."""

    def __init__(self, settings: SensorSettings, dt, gravity=9.81):
        self.settings = settings
        self._rng = random.Random(settings.seed)
        self._white, self._walk = settings.per_channel(dt)
        self._bias = [0.0] * 12
        self._filter = None
        if settings.estimator == "complementary":
            self._filter = ComplementaryFilter(
                settings.attitude_gain, settings.gyro_bias_gain, settings.velocity_gain, gravity, dt
            )
            self._dt, self._g = dt, gravity
            self._accel_state, self._accel = [0.0] * ACCEL_STATE, [0.0] * 3
            self._accel_faults = _Faulted(ODOMETRY_CHANNELS, 3)
            self._accel_walk = settings.accel_walk * math.sqrt(dt)
            self._gyro_max = math.radians(settings.gyro_range_dps)
        self._k = -1
        self._out = [0.0] * 12
        self._faults = _Faulted(0, 12)
        self.last = None

    def measure(self, k, t_ns, ps, fault):
        if k == self._k:
            return self.last
        for _ in range(self._k + 1, k + 1):  # the walk, step by step (one step but at the start)
            walk_bias(self._bias, self._walk, self._rng)
        self._k = k
        v = ps.to_vector()
        true = true_channels(v, ps.rates_kind == "body")
        out = sense(true, self._bias, self._white, self._rng, self._out)
        accel = self._accelerometer(v) if self._filter is not None else None
        self._faults.apply(out, fault.sensors, t_ns)
        if accel is not None:  # the accelerometer's faults, on what it read
            self._accel_faults.apply(accel, fault.sensors, t_ns)
        if self._filter is not None:
            out = self._filter.update(saturate_gyro(out, self._gyro_max), accel)
        o = reported(out)
        self.last = (o[0:3], o[3:7], o[7:10], o[10:13])
        return self.last

    def _accelerometer(self, v):
        """The accelerometer's reading at this step, from the plant vector ``v`` (None at the
        first: no step behind it)."""
        st = self.settings
        have = accelerometer(
            self._accel_state, v, self._dt, self._g, self._accel_walk, st.accel_noise, st.accel_range, self._rng,
            self._accel,
        )  # fmt: skip
        return list(self._accel) if have else None


class _Faulted:
    """A group of sensor channels (fault channels first ..) under the fault entry's sensor faults,
    with what a frozen channel keeps: what the group last reported."""

    def __init__(self, first, count):
        self.first = first
        self.last, self.have_last = [0.0] * count, False
        self.frozen, self.held = [False] * count, [0.0] * count

    def apply(self, out, sensors, t_ns):
        faulted = sensors is not None
        self.have_last = group_faults(
            out, sensors, faulted, self.first, t_ns, self.frozen, self.held, self.last, self.have_last
        )


# The accelerometer's state (a list here, an array in the batch engine): its bias (3), the true
# world velocity a step ago (3), whether there is one.
ACCEL_BIAS, ACCEL_BEFORE, ACCEL_HAVE = 0, 3, 6
ACCEL_STATE = 7


def accelerometer(ast, v, dt, g, walk, noise, limit, rng, out):
    """One control step of the accelerometer (Sensor): its bias walks, then it reads the step's
    mean specific force (the true world velocity's change over the step, less gravity, in body
    axes) plus bias and white noise, saturating at ``limit``, into ``out``. False at the first
    step (no step behind it: nothing read, no white noise drawn)."""
    for c in range(3):
        if walk != 0.0:
            ast[ACCEL_BIAS + c] += walk * standard_normal(rng)
    b0, b1, b2 = ast[ACCEL_BEFORE], ast[ACCEL_BEFORE + 1], ast[ACCEL_BEFORE + 2]
    have = ast[ACCEL_HAVE] != 0.0
    ast[ACCEL_BEFORE], ast[ACCEL_BEFORE + 1], ast[ACCEL_BEFORE + 2] = v[3], v[4], v[5]
    ast[ACCEL_HAVE] = 1.0
    if not have:
        return False
    a0, a1, a2 = (v[3] - b0) / dt, (v[4] - b1) / dt, (v[5] - b2) / dt
    a2 += g
    f = world_to_body((a0, a1, a2), v[6], v[7], v[8])
    for c in range(3):
        x = f[c] + ast[ACCEL_BIAS + c] + (noise * standard_normal(rng) if noise != 0.0 else 0.0)
        out[c] = _clamp(x, limit)
    return True


def saturate_gyro(out, limit):
    """The gyro's rate channels (p, q, r) saturate at +-limit."""
    for c in (9, 10, 11):
        out[c] = _clamp(out[c], limit)
    return out


def _clamp(x, limit):
    """min(limit, max(-limit, x)) as Python's builtins take it (a NaN reads -limit), spelled out
    so that the compiled loop takes it alike."""
    y = x if x > -limit else -limit
    return y if y < limit else limit
