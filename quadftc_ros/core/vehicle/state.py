"""What a controller sees of the vehicle: the measured state, in SI units and radians."""

import math

from .frames import (
    body_rates_from_euler_rates,
    body_to_world,
    euler_of_quaternion,
    euler_rates_from_body_rates,
    euler_to_quaternion,
    quaternion_to_euler,
    world_to_body,
)

HALF_PI = math.pi / 2


class VehicleState:
    """Measured vehicle state at sim time ``t`` (s).

    position     (x, y, z) world frame, m
    velocity     (vx, vy, vz) world frame, m/s
    euler        (roll, pitch, yaw) ZYX, rad
    euler_rates  (roll_dot, pitch_dot, yaw_dot), rad/s
    values       all twelve in that order: what the control laws take
    """

    __slots__ = ("t", "values")

    def __init__(self, t, position, velocity, euler, euler_rates):
        self.t = t
        self.values = (*position, *velocity, *euler, *euler_rates)

    @classmethod
    def of(cls, t, values):
        """From the twelve values (a step function's measurement)."""
        state = cls.__new__(cls)
        state.t, state.values = t, tuple(values)
        return state

    @property
    def position(self):
        return self.values[0:3]

    @property
    def velocity(self):
        return self.values[3:6]

    @property
    def euler(self):
        return self.values[6:9]

    @property
    def euler_rates(self):
        return self.values[9:12]

    def __eq__(self, other):
        return isinstance(other, VehicleState) and (self.t, self.values) == (other.t, other.values)

    def __repr__(self):
        return f"VehicleState(t={self.t!r}, values={self.values!r})"

    @classmethod
    def measure(cls, t, plant_state):
        """What the controller sees of the true TrueState (``measure``)."""
        return cls.of(t, measure(plant_state.to_vector(), plant_state.rates_kind == "body"))

    @classmethod
    def from_odometry(cls, msg, t_origin_ns=0, require_finite=True):
        """From anything shaped like nav_msgs/Odometry (an rclpy or a rosbags message): pose in
        the world frame, twist in the body frame (REP-105). Only attribute access is used.

        Raises ValueError on a degenerate quaternion, and on any non-finite value when
        ``require_finite`` (a controller must not act on one; a recorded trace keeps it).
        """
        p = msg.pose.pose
        o = p.orientation
        tw = msg.twist.twist
        if require_finite and not all(
            math.isfinite(v)
            for v in (
                p.position.x,
                p.position.y,
                p.position.z,
                o.x,
                o.y,
                o.z,
                o.w,
                tw.linear.x,
                tw.linear.y,
                tw.linear.z,
                tw.angular.x,
                tw.angular.y,
                tw.angular.z,
            )
        ):
            raise ValueError("odometry holds a non-finite value")
        stamp = msg.header.stamp
        t = (stamp.sec * 1_000_000_000 + stamp.nanosec - t_origin_ns) * 1e-9
        return cls.from_odometry_values(
            t,
            (p.position.x, p.position.y, p.position.z),
            (o.x, o.y, o.z, o.w),
            (tw.linear.x, tw.linear.y, tw.linear.z),
            (tw.angular.x, tw.angular.y, tw.angular.z),
        )

    @classmethod
    def from_odometry_values(cls, t, position, quaternion, body_velocity, body_rates):
        """What a controller reads from an Odometry's numbers (``from_odometry``); ValueError for a
        quaternion with no direction."""
        quaternion_to_euler(*quaternion)  # the check
        return cls.of(t, from_odometry((*position, *quaternion, *body_velocity, *body_rates)))

    @classmethod
    def measure_odometry(cls, t, plant_state):
        """The measurement as it travels in the ROS graph: encoded as an Odometry's numbers and
        decoded again, bit for bit what the controller node sees."""
        return cls.of(t, measure_odometry(plant_state.to_vector(), plant_state.rates_kind == "body"))


def odometry_values(ps):
    """(position, quaternion x-y-z-w, body-frame velocity, body rates) of a TrueState: the numbers
    an Odometry carries (REP-105), the one encoding the plant node and the offline engine use."""
    o = odometry_of(ps.to_vector(), ps.rates_kind == "body")
    return o[0:3], o[3:7], o[7:10], o[10:13]


# -- the measurement as step functions (run as Python, compiled by the batch engine) ---------------
# s: the plant vector (12 values, TrueState.to_vector); rigid: it holds body rates, not Euler rates.


def measure(s, rigid):
    """The measurement (12 values: position, velocity, ZYX angles, Euler rates) of a quaternion-based
    source: the angles in their canonical ranges (roll, yaw in (-pi, pi], pitch in [-pi/2, pi/2]),
    the rates re-expressed for them when they had to be changed. The one 'measure' of both engines."""
    roll, pitch, yaw = s[6], s[7], s[8]
    if abs(pitch) <= HALF_PI and -math.pi < roll <= math.pi and -math.pi < yaw <= math.pi:
        if rigid:
            r0, r1, r2 = euler_rates_from_body_rates(roll, pitch, s[9], s[10], s[11])
        else:
            r0, r1, r2 = s[9], s[10], s[11]
        return (s[0], s[1], s[2], s[3], s[4], s[5], roll, pitch, yaw, r0, r1, r2)
    qx, qy, qz, qw = euler_to_quaternion(roll, pitch, yaw)
    a0, a1, a2 = euler_of_quaternion(qx, qy, qz, qw)
    if rigid:
        p, q, r = s[9], s[10], s[11]
    else:
        p, q, r = body_rates_from_euler_rates(roll, pitch, s[9], s[10], s[11])
    r0, r1, r2 = euler_rates_from_body_rates(a0, a1, p, q, r)
    return (s[0], s[1], s[2], s[3], s[4], s[5], a0, a1, a2, r0, r1, r2)


def odometry_of(s, rigid):
    """The 13 numbers an Odometry carries of plant vector s (REP-105): position (world), quaternion
    (x, y, z, w), body-frame velocity, body rates."""
    roll, pitch, yaw = s[6], s[7], s[8]
    qx, qy, qz, qw = euler_to_quaternion(roll, pitch, yaw)
    b0, b1, b2 = world_to_body((s[3], s[4], s[5]), roll, pitch, yaw)
    if rigid:
        p, q, r = s[9], s[10], s[11]
    else:
        p, q, r = body_rates_from_euler_rates(roll, pitch, s[9], s[10], s[11])
    return (s[0], s[1], s[2], qx, qy, qz, qw, b0, b1, b2, p, q, r)


def from_odometry(o):
    """The measurement (12 values) a controller reads from an Odometry's 13 numbers."""
    roll, pitch, yaw = euler_of_quaternion(o[3], o[4], o[5], o[6])
    v0, v1, v2 = body_to_world((o[7], o[8], o[9]), roll, pitch, yaw)
    r0, r1, r2 = euler_rates_from_body_rates(roll, pitch, o[10], o[11], o[12])
    return (o[0], o[1], o[2], v0, v1, v2, roll, pitch, yaw, r0, r1, r2)


def measure_odometry(s, rigid):
    """The measurement as the ROS controller gets it: encoded as an Odometry and decoded again."""
    return from_odometry(odometry_of(s, rigid))
