"""Core values <-> ROS messages. Message classes are imported, rclpy.init is not needed."""

import math

from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..core.control.references import Reference
from ..core.faults.timeline import timeline_columns, timeline_from_rows, timeline_labels, timeline_to_rows
from ..core.vehicle.frames import euler_to_quaternion, quaternion_to_euler
from ..core.vehicle.state import odometry_values


def ns_to_stamp(t_ns, msg_time):
    msg_time.sec, msg_time.nanosec = divmod(int(t_ns), 1_000_000_000)
    return msg_time


def stamp_to_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def odometry_from_state(t_ns, ps, frame_id="world", child_frame_id="base_link", msg=None):
    """Odometry of a TrueState per REP-105: pose in ``frame_id``, twist in the body frame
    ``child_frame_id``.

    ``msg``: a message to fill in place (building a new Odometry costs more than the physics).
    """
    msg = msg or Odometry()
    ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    position, quaternion, velocity, rates = odometry_values(ps)
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = position
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = quaternion
    tw = msg.twist.twist
    tw.linear.x, tw.linear.y, tw.linear.z = velocity
    tw.angular.x, tw.angular.y, tw.angular.z = rates
    return msg


def euler_message(t_ns, ps, frame_id="world", msg=None):
    msg = msg or Vector3Stamped()
    ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.vector.x, msg.vector.y, msg.vector.z = ps.euler
    return msg


def vector_message(t_ns, v, frame_id="world", msg=None):
    """A Vector3Stamped of the 3 numbers ``v`` (e.g. the air's velocity, world frame)."""
    msg = msg or Vector3Stamped()
    ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.vector.x, msg.vector.y, msg.vector.z = v
    return msg


def _joint_state(t_ns, names, msg):
    """``msg`` (reused every step) or a new JointState named ``names``, stamped ``t_ns``."""
    if msg is None:
        msg = JointState()
        msg.name = list(names)
    ns_to_stamp(t_ns, msg.header.stamp)
    return msg


def rotor_message(t_ns, thrust, names, msg=None):
    """JointState with one effort per rotor; ``names`` from the geometry (rotor_1..rotor_N)."""
    msg = _joint_state(t_ns, names, msg)
    msg.effort = [float(f) for f in thrust]
    return msg


def stamped_values(t_ns, values, names, msg=None):
    """A stamped, named vector (JointState positions): the Lyapunov value and the adaptive
    estimates carry the control step's stamp, so a bag's rows align by stamp, not by arrival."""
    msg = _joint_state(t_ns, names, msg)
    msg.position = [float(v) for v in values]
    return msg


LYAPUNOV_NAMES = ("V",)
ESTIMATE_NAMES = ("alpha_hat_z", "alpha_hat_roll", "alpha_hat_pitch", "alpha_hat_yaw")


def rotor_values(msg, names):
    """Thrust values (N) of a rotor JointState for rotors ``names``; ValueError when malformed."""
    return rotor_values_of(msg.effort, msg.name, names)


def rotor_values_of(effort, given_names, names):
    """rotor_values from a JointState's effort and names (decoded either way)."""
    if len(effort) != len(names):
        raise ValueError(f"rotor command needs {len(names)} effort values (one per rotor), got {len(effort)}")
    if given_names and list(given_names) != list(names):
        raise ValueError(f"rotor command names must be {list(names)}, got {list(given_names)}")
    values = tuple(float(v) for v in effort)
    if not all(math.isfinite(v) for v in values):
        raise ValueError("rotor command holds a non-finite value")
    return values


def wrench_message(t_ns, wrench, frame_id="base_link", msg=None):
    """WrenchStamped of (thrust N, mx, my, mz N m) in the body frame, as the controller computed it."""
    msg = msg or WrenchStamped()
    ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.wrench.force.z, msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = wrench
    return msg


def pose_from_reference(t_ns, ref, frame_id="world", msg=None):
    """PoseStamped of what was tracked: a 6-tuple (x, y, z, roll, pitch, yaw), or a thesis
    Reference (z and angles; x and y are NaN: the thesis' reference has none)."""
    msg = msg or PoseStamped()
    ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    x, y, z, roll, pitch, yaw = (math.nan, math.nan, *ref.value) if isinstance(ref, Reference) else ref
    p = msg.pose.position
    p.x, p.y, p.z = x, y, z
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = euler_to_quaternion(roll, pitch, yaw)
    return msg


def reference_from_pose(msg):
    o = msg.pose.orientation
    vals = (msg.pose.position.z, o.x, o.y, o.z, o.w)
    if not all(math.isfinite(v) for v in vals):
        raise ValueError("reference pose holds a non-finite value")
    return Reference((msg.pose.position.z, *quaternion_to_euler(o.x, o.y, o.z, o.w)))


def setpoint_from_pose(msg):
    """A position Setpoint from a PoseStamped: position (m, from where control started) and the
    yaw of its orientation; ValueError on non-finite values."""
    from ..core.control.position import Setpoint

    p, o = msg.pose.position, msg.pose.orientation
    if not all(math.isfinite(v) for v in (p.x, p.y, p.z, o.x, o.y, o.z, o.w)):
        raise ValueError("setpoint pose holds a non-finite value")
    return Setpoint((p.x, p.y, p.z), quaternion_to_euler(o.x, o.y, o.z, o.w)[2])


def saturation_message(t_ns, alloc, msg=None):
    """/quadftc/saturation: per rotor 1 (at a limit) or 0, then the wrench shortfall (u1 N, u2..u4)
    and the fraction of the yaw demand kept."""
    msg = msg or Float64MultiArray()
    n = len(alloc.saturated)
    if not msg.layout.dim:
        msg.layout.dim = [
            MultiArrayDimension(
                label=f"saturated rotor_1..rotor_{n}, shortfall u1..u4, yaw_scale", size=n + 5, stride=n + 5
            )
        ]
    msg.data = [float(s) for s in alloc.saturated] + [float(x) for x in alloc.shortfall] + [float(alloc.yaw_scale)]
    return msg


def battery_message(t_ns, powertrain, msg=None):
    """sensor_msgs/BatteryState of the Qball battery: measured voltage (V), current (A), charge."""
    from sensor_msgs.msg import BatteryState

    msg = msg or BatteryState()
    b = powertrain.battery
    p = b.params
    ns_to_stamp(t_ns, msg.header.stamp)
    msg.voltage = float(powertrain.measured_voltage)
    msg.current = -float(b.current)  # negative: discharging (REP / BatteryState convention)
    msg.percentage = float(b.soc)
    msg.capacity = float(p.capacity_mah * p.packs / 1000.0)
    msg.design_capacity = msg.capacity
    msg.charge = float(b.soc * msg.capacity)
    msg.power_supply_status = BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    msg.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO
    msg.present = True
    return msg


def labelled_array(values, label):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(values), stride=len(values))]
    msg.data = [float(v) for v in values]
    return msg


def schedule_message(timeline):
    n = len(timeline[0][1].rotor_effectiveness)
    cols = timeline_columns(n)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="entries", size=len(timeline), stride=len(timeline) * cols),
        MultiArrayDimension(label=",".join(timeline_labels(n)), size=cols, stride=cols),
    ]
    msg.data = timeline_to_rows(timeline)
    return msg


def schedule_columns(msg):
    """The row length a schedule message's layout states, or None."""
    return msg.layout.dim[1].size if len(msg.layout.dim) > 1 else None


def timeline_from_message(msg, n_rotors):
    return timeline_from_rows(msg.data, n_rotors, schedule_columns(msg))
