"""The onboard state estimate of a vehicle whose sensors are an IMU (gyro, accelerometer) and a
pose and velocity source (motion capture, as on the Qball-X4's test bed), fused by a
complementary filter: what /quadftc/odom carries when ``sensor.estimator`` is ``complementary``.

Attitude: the gyro's rates, less the estimated gyro bias, are integrated (the quaternion's exact
exponential over one control period) and pulled towards the pose source's attitude with gain
``attitude_gain``; the bias estimate follows the same error with gain ``gyro_bias_gain`` (Mahony,
Hamel and Pflimlin, "Nonlinear complementary filters on the special orthogonal group", IEEE TAC
2008, with the pose source's attitude as the reference). For a level, still vehicle and a gyro bias
b the estimate's error e obeys e'' + ka e' + kb e = 0 after the step in b: with the defaults
(ka = 2/s, kb = 1/s^2, critically damped) it peaks at b/e rad after 1 s and vanishes; with kb = 0
it settles at b/ka. So a gyro fault corrupts the attitude the controller flies on, as it does on
a vehicle that integrates its gyro.

Velocity (world): the accelerometer's specific force, rotated by the estimated attitude, plus
gravity, integrated and pulled towards the velocity source with gain ``velocity_gain``.
Position: the pose source's. Rates reported: the gyro's less the bias estimate. No rclpy, no
randomness here: the sensor model (core/faults/sensors.py) draws the noise.
"""

import math

from .frames import euler_of_quaternion, euler_to_quaternion, rotation_body_to_world


def _quat_matrix(w, x, y, z):
    """Body-to-world rotation of the unit quaternion (w, x, y, z)."""
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


# The filter's state (a list here, an array in the batch engine): whether it has started, the
# attitude quaternion (w, x, y, z, body to world), the world velocity, the gyro bias estimate (rad/s).
STARTED, QW, V0, BIAS0 = 0, 1, 5, 8
FILTER_STATE = 11


def filter_step(st, m, accel, have_accel, ka, kb, kv, g, dt, out):
    """One control step of the filter (module docstring) on its state ``st``. ``m``: the 12
    channels as the sources report them (x y z from the pose source, body velocity from the
    velocity source, roll pitch yaw from the pose source, p q r from the gyro); ``accel``: the
    accelerometer's specific force (body, m/s^2) over the step, if ``have_accel`` (not at the
    first step). The 12 channels of the estimate into ``out``."""
    rm = rotation_body_to_world(m[6], m[7], m[8])
    vm0 = rm[0][0] * m[3] + rm[0][1] * m[4] + rm[0][2] * m[5]
    vm1 = rm[1][0] * m[3] + rm[1][1] * m[4] + rm[1][2] * m[5]
    vm2 = rm[2][0] * m[3] + rm[2][1] * m[4] + rm[2][2] * m[5]
    if st[STARTED] == 0.0 or not have_accel:  # start from the sources
        x, y, z, w = euler_to_quaternion(m[6], m[7], m[8])
        st[QW], st[QW + 1], st[QW + 2], st[QW + 3] = w, x, y, z
        st[V0], st[V0 + 1], st[V0 + 2] = vm0, vm1, vm2
        st[STARTED] = 1.0
    else:
        r = _quat_matrix(st[QW], st[QW + 1], st[QW + 2], st[QW + 3])
        # e: the small rotation (body axes) from the estimate to the pose source's attitude, the
        # skew part of R_hat^T R_m; for axis a the pair (i, j) is (2, 1), (0, 2), (1, 0)
        e0 = 0.5 * (_col_dot(r, rm, 2, 1) - _col_dot(r, rm, 1, 2))
        e1 = 0.5 * (_col_dot(r, rm, 0, 2) - _col_dot(r, rm, 2, 0))
        e2 = 0.5 * (_col_dot(r, rm, 1, 0) - _col_dot(r, rm, 0, 1))
        w0 = m[9] - st[BIAS0] + ka * e0
        w1 = m[10] - st[BIAS0 + 1] + ka * e1
        w2 = m[11] - st[BIAS0 + 2] + ka * e2
        st[BIAS0] -= kb * e0 * dt
        st[BIAS0 + 1] -= kb * e1 * dt
        st[BIAS0 + 2] -= kb * e2 * dt
        # velocity from the step's specific force on the attitude it was flown at
        vm = (vm0, vm1, vm2)
        for i in range(3):
            aw = r[i][0] * accel[0] + r[i][1] * accel[1] + r[i][2] * accel[2]
            if i == 2:
                aw -= g
            st[V0 + i] = st[V0 + i] + (aw + kv * (vm[i] - st[V0 + i])) * dt
        # q <- q (x) exp(w dt / 2)
        n = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        qw, qx, qy, qz = st[QW], st[QW + 1], st[QW + 2], st[QW + 3]
        if n > 0.0:
            h = 0.5 * n * dt
            c, s = math.cos(h), math.sin(h) / n
            dx, dy, dz = w0 * s, w1 * s, w2 * s
            qw, qx, qy, qz = (
                qw * c - qx * dx - qy * dy - qz * dz,
                qw * dx + qx * c + qy * dz - qz * dy,
                qw * dy - qx * dz + qy * c + qz * dx,
                qw * dz + qx * dy - qy * dx + qz * c,
            )
            k = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            qw, qx, qy, qz = qw * k, qx * k, qy * k, qz * k
        st[QW], st[QW + 1], st[QW + 2], st[QW + 3] = qw, qx, qy, qz
    r = _quat_matrix(st[QW], st[QW + 1], st[QW + 2], st[QW + 3])
    roll, pitch, yaw = euler_of_quaternion(st[QW + 1], st[QW + 2], st[QW + 3], st[QW])
    out[0], out[1], out[2] = m[0], m[1], m[2]
    for i in range(3):
        out[3 + i] = r[0][i] * st[V0] + r[1][i] * st[V0 + 1] + r[2][i] * st[V0 + 2]
        out[9 + i] = m[9 + i] - st[BIAS0 + i]
    out[6], out[7], out[8] = roll, pitch, yaw
    return out


def _col_dot(r, rm, i, j):
    """sum over k of r[k][i] rm[k][j]: an entry of R_hat^T R_m."""
    return r[0][i] * rm[0][j] + r[1][i] * rm[1][j] + r[2][i] * rm[2][j]


class ComplementaryFilter:
    """The filter's holder: its gains and state around filter_step."""

    def __init__(self, attitude_gain, gyro_bias_gain, velocity_gain, gravity, dt):
        self.ka, self.kb, self.kv, self.g, self.dt = attitude_gain, gyro_bias_gain, velocity_gain, gravity, dt
        self.state = [0.0] * FILTER_STATE
        self._out = [0.0] * 12

    @property
    def bias(self):
        """The gyro bias estimate, rad/s."""
        return self.state[BIAS0 : BIAS0 + 3]

    @property
    def q(self):
        """The attitude estimate (w, x, y, z), body to world (None before the first step)."""
        return tuple(self.state[QW : QW + 4]) if self.state[STARTED] else None

    @property
    def v(self):
        """The world velocity estimate."""
        return self.state[V0 : V0 + 3]

    def update(self, m, accel):
        """One control step: ``accel`` None at the first (no step behind it). Returns the 12
        channels of the estimate (filter_step)."""
        have = accel is not None
        a = accel if have else (0.0, 0.0, 0.0)
        return list(filter_step(self.state, m, a, have, self.ka, self.kb, self.kv, self.g, self.dt, self._out))
