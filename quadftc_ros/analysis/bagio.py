"""Read trial bags (rosbag2, MCAP or sqlite3) with the rosbags library.

Any rosbag2 bag with the documented topic names and types is accepted, including one written
by `ros2 bag record`; what is missing is named in a BagError.
"""

from pathlib import Path

from ..core.errors import QuadFTCError
from .. import topics as T
from .assemble import TraceAssembler

REQUIRED = {
    T.ODOM: "nav_msgs/msg/Odometry",
    T.CONTROL: "geometry_msgs/msg/WrenchStamped",
    T.REFERENCE_ACTIVE: "geometry_msgs/msg/PoseStamped",
    T.ROTOR_THRUST: "sensor_msgs/msg/JointState",
    T.LYAPUNOV: "std_msgs/msg/Float64",
}
OPTIONAL = {
    T.ESTIMATES: "std_msgs/msg/Float64MultiArray",
    T.SATURATION: "std_msgs/msg/Float64MultiArray",
    T.FAULT_SCHEDULE: "std_msgs/msg/Float64MultiArray",
    T.FAULT_APPLIED: "std_msgs/msg/Float64MultiArray",
    T.TRIAL_STATUS: "std_msgs/msg/String",
    T.BATTERY: "sensor_msgs/msg/BatteryState",
    T.ROTOR_PWM: "sensor_msgs/msg/JointState",
    T.EQUIVALENT_EFFECTIVENESS: "std_msgs/msg/Float64MultiArray",
}


class BagError(QuadFTCError):
    """A bag cannot be analysed; the message says why."""


def find_bag(path):
    """A bag folder from a bag folder or a run folder."""
    p = Path(path)
    for cand in (p, p / "bag"):
        if (cand / "metadata.yaml").is_file():
            return cand
    raise BagError(f"{path}: no rosbag2 bag here (no metadata.yaml in it or in {p / 'bag'})")


def topic_counts(path):
    from rosbags.rosbag2 import Reader

    with Reader(find_bag(path)) as reader:
        return {c.topic: c.msgcount for c in reader.connections}, {c.topic: c.msgtype for c in reader.connections}


def read_trace(path):
    """(Trace, assembler) from a bag; BagError names a missing topic or a wrong type."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag = find_bag(path)
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several types for unreadable bags
        raise BagError(f"{bag}: cannot open the bag: {exc}") from None
    try:
        types = {c.topic: c.msgtype for c in reader.connections}
        missing = [f"{t} ({ty})" for t, ty in REQUIRED.items() if t not in types]
        if missing:
            raise BagError(f"{bag}: missing topic(s) needed for metrics: {', '.join(missing)}")
        wrong = [
            f"{t} is {types[t]}, expected {ty}"
            for t, ty in {**REQUIRED, **OPTIONAL}.items()
            if t in types and types[t] != ty
        ]
        if wrong:
            raise BagError(f"{bag}: wrong message type: {'; '.join(wrong)}")
        typestore = get_typestore(Stores.ROS2_JAZZY)
        asm = TraceAssembler()
        wanted = [c for c in reader.connections if c.topic in REQUIRED or c.topic in OPTIONAL]
        for conn, _, raw in reader.messages(connections=wanted):
            asm.feed(conn.topic, typestore.deserialize_cdr(raw, conn.msgtype))
    finally:
        reader.close()
    status = asm.status or {}
    final = status.get("state") in ("finished", "diverged")  # an interrupted trial has no final status
    trace = asm.trace(status.get("t_ns") if final else None)
    if not len(trace):
        raise BagError(f"{bag}: no complete control step in the bag")
    return trace, asm
