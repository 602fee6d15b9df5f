"""Frames and attitude conventions.

World frame: x forward, y left, z up (the thesis' earth frame, REP-103 ENU/FLU alike).
Euler angles (roll phi, pitch theta, yaw psi) in radians, ZYX sequence: R = Rz(psi) Ry(theta) Rx(phi)
maps body vectors to world vectors (L_{B-E} of Eq. 2-5).
Quaternions are (x, y, z, w), the order of geometry_msgs/Quaternion.
"""

import math


def rotation_body_to_world(roll, pitch, yaw):
    """L_{B-E} of Eq. 2-5 as a 3x3 nested tuple."""
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(pitch), math.sin(pitch)
    cp, sp = math.cos(yaw), math.sin(yaw)
    return (
        (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
        (sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
        (-st, ct * sf, ct * cf),
    )


def world_to_body(vec, roll, pitch, yaw):
    r = rotation_body_to_world(roll, pitch, yaw)
    return (
        r[0][0] * vec[0] + r[1][0] * vec[1] + r[2][0] * vec[2],
        r[0][1] * vec[0] + r[1][1] * vec[1] + r[2][1] * vec[2],
        r[0][2] * vec[0] + r[1][2] * vec[1] + r[2][2] * vec[2],
    )


def body_to_world(vec, roll, pitch, yaw):
    r = rotation_body_to_world(roll, pitch, yaw)
    return (
        r[0][0] * vec[0] + r[0][1] * vec[1] + r[0][2] * vec[2],
        r[1][0] * vec[0] + r[1][1] * vec[1] + r[1][2] * vec[2],
        r[2][0] * vec[0] + r[2][1] * vec[1] + r[2][2] * vec[2],
    )


def euler_to_quaternion(roll, pitch, yaw):
    """(x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def quaternion_to_euler(x, y, z, w):
    """ZYX Euler angles (roll, pitch, yaw) in radians; pitch in [-pi/2, pi/2]. ValueError for a
    quaternion with no direction (zero or not finite)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError(f"quaternion has no direction: ({x}, {y}, {z}, {w})")
    return euler_of_quaternion(x, y, z, w)


def euler_of_quaternion(x, y, z, w):
    """quaternion_to_euler without its check: a quaternion with no direction gives NaN angles (a
    plant state that is not finite, which ends the trial as diverged)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    s = 2 * (w * y - z * x)
    s = s if s < 1.0 else 1.0  # max(-1.0, min(1.0, s))
    s = s if s > -1.0 else -1.0
    pitch = math.asin(s)
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def wrap_angle(a):
    """a in (-pi, pi] (returned unchanged, bit for bit, when already there)."""
    if -math.pi < a <= math.pi:
        return a
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def is_canonical(roll, pitch, yaw):
    return abs(pitch) <= math.pi / 2 and -math.pi < roll <= math.pi and -math.pi < yaw <= math.pi


def canonical_euler(roll, pitch, yaw):
    """The ZYX angles a quaternion gives for this attitude: roll, yaw in (-pi, pi], pitch in
    [-pi/2, pi/2]. What any Odometry consumer sees; unchanged when already in range."""
    if is_canonical(roll, pitch, yaw):
        return roll, pitch, yaw
    return quaternion_to_euler(*euler_to_quaternion(roll, pitch, yaw))


def euler_rates_from_body_rates(roll, pitch, p, q, r):
    """Eq. 2-17: (phi_dot, theta_dot, psi_dot) from body rates (P, Q, R)."""
    sf, cf = math.sin(roll), math.cos(roll)
    ct, tt = math.cos(pitch), math.tan(pitch)
    return (p + sf * tt * q + cf * tt * r, cf * q - sf * r, (sf * q + cf * r) / ct)


def body_rates_from_euler_rates(roll, pitch, droll, dpitch, dyaw):
    """Inverse of Eq. 2-17: body rates (P, Q, R) from Euler angle rates."""
    sf, cf = math.sin(roll), math.cos(roll)
    st, ct = math.sin(pitch), math.cos(pitch)
    return (droll - st * dyaw, cf * dpitch + sf * ct * dyaw, -sf * dpitch + cf * ct * dyaw)
