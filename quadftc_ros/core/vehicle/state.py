"""What a controller sees of the vehicle: the measured state, in SI units and radians."""

import math
from dataclasses import dataclass

from .frames import (
    body_to_world,
    canonical_euler,
    euler_rates_from_body_rates,
    euler_to_quaternion,
    is_canonical,
    quaternion_to_euler,
    world_to_body,
)


@dataclass(frozen=True)
class VehicleState:
    """Measured vehicle state at sim time ``t`` (s).

    position     (x, y, z) world frame, m
    velocity     (vx, vy, vz) world frame, m/s
    euler        (roll, pitch, yaw) ZYX, rad
    euler_rates  (roll_dot, pitch_dot, yaw_dot), rad/s
    """

    t: float
    position: tuple
    velocity: tuple
    euler: tuple
    euler_rates: tuple

    @classmethod
    def measure(cls, t, plant_state):
        """What the controller sees of the true PlantState, as a quaternion-based source
        (Odometry) reports it: Euler angles in their canonical ranges, rates re-expressed for them
        when they had to be changed. The one 'measure' step of both engines."""
        ps = plant_state
        if is_canonical(*ps.euler):
            return cls(t, ps.position, ps.velocity, ps.euler, tuple(ps.euler_rates()))
        angles = canonical_euler(*ps.euler)
        p, q, r = ps.body_rates()
        return cls(t, ps.position, ps.velocity, angles, euler_rates_from_body_rates(angles[0], angles[1], p, q, r))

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
        """What a controller reads from an Odometry's numbers: the one decoding both the ROS
        controller and the offline engine's 'odometry' measurement use."""
        roll, pitch, yaw = quaternion_to_euler(*quaternion)
        vel = body_to_world(body_velocity, roll, pitch, yaw)
        rates = euler_rates_from_body_rates(roll, pitch, *body_rates)
        return cls(t, tuple(position), vel, (roll, pitch, yaw), rates)

    @classmethod
    def measure_odometry(cls, t, plant_state):
        """The measurement as it travels in the ROS graph: encoded as an Odometry's numbers
        (``odometry_values``) and decoded again, bit for bit what the controller node sees."""
        return cls.from_odometry_values(t, *odometry_values(plant_state))


def odometry_values(ps):
    """(position, quaternion x-y-z-w, body-frame velocity, body rates) of a PlantState: the numbers
    an Odometry carries (REP-105), the one encoding the plant node and the offline engine use."""
    return ps.position, euler_to_quaternion(*ps.euler), world_to_body(ps.velocity, *ps.euler), ps.body_rates()
