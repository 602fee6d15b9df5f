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


class ComplementaryFilter:
    def __init__(self, attitude_gain, gyro_bias_gain, velocity_gain, gravity, dt):
        self.ka, self.kb, self.kv, self.g, self.dt = attitude_gain, gyro_bias_gain, velocity_gain, gravity, dt
        self.q = None  # (w, x, y, z), body to world
        self.v = [0.0, 0.0, 0.0]  # world velocity
        self.bias = [0.0, 0.0, 0.0]  # gyro bias estimate, rad/s

    def update(self, m, accel):
        """One control step. ``m``: the 12 channels as the sources report them (x y z from the
        pose source, body velocity from the velocity source, roll pitch yaw from the pose source,
        p q r from the gyro); ``accel``: the accelerometer's specific force (body, m/s^2) over
        the step, or None at the first. Returns the 12 channels of the estimate."""
        rm = rotation_body_to_world(m[6], m[7], m[8])
        vm = [rm[i][0] * m[3] + rm[i][1] * m[4] + rm[i][2] * m[5] for i in range(3)]
        if self.q is None or accel is None:  # start from the sources
            x, y, z, w = euler_to_quaternion(m[6], m[7], m[8])
            self.q, self.v = (w, x, y, z), vm
        else:
            dt = self.dt
            r = _quat_matrix(*self.q)
            # e: the small rotation (body axes) from the estimate to the pose source's attitude,
            # the skew part of R_hat^T R_m
            e = [0.0, 0.0, 0.0]
            for a, (i, j) in enumerate(((2, 1), (0, 2), (1, 0))):
                rij = sum(r[k][i] * rm[k][j] for k in range(3))
                rji = sum(r[k][j] * rm[k][i] for k in range(3))
                e[a] = 0.5 * (rij - rji)
            w_ = [m[9 + a] - self.bias[a] + self.ka * e[a] for a in range(3)]
            for a in range(3):
                self.bias[a] -= self.kb * e[a] * dt
            # velocity from the step's specific force on the attitude it was flown at
            aw = [sum(r[i][k] * accel[k] for k in range(3)) for i in range(3)]
            aw[2] -= self.g
            self.v = [self.v[i] + (aw[i] + self.kv * (vm[i] - self.v[i])) * dt for i in range(3)]
            # q <- q (x) exp(w dt / 2)
            n = math.sqrt(w_[0] * w_[0] + w_[1] * w_[1] + w_[2] * w_[2])
            qw, qx, qy, qz = self.q
            if n > 0.0:
                h = 0.5 * n * dt
                c, s = math.cos(h), math.sin(h) / n
                dx, dy, dz = w_[0] * s, w_[1] * s, w_[2] * s
                qw, qx, qy, qz = (
                    qw * c - qx * dx - qy * dy - qz * dz,
                    qw * dx + qx * c + qy * dz - qz * dy,
                    qw * dy - qx * dz + qy * c + qz * dx,
                    qw * dz + qx * dy - qy * dx + qz * c,
                )
                k = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
                qw, qx, qy, qz = qw * k, qx * k, qy * k, qz * k
            self.q = (qw, qx, qy, qz)
        r = _quat_matrix(*self.q)
        vb = [r[0][i] * self.v[0] + r[1][i] * self.v[1] + r[2][i] * self.v[2] for i in range(3)]
        roll, pitch, yaw = euler_of_quaternion(self.q[1], self.q[2], self.q[3], self.q[0])
        rates = [m[9 + a] - self.bias[a] for a in range(3)]
        return [m[0], m[1], m[2], *vb, roll, pitch, yaw, *rates]
