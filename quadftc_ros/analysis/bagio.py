"""Read trial bags (rosbag2, MCAP or sqlite3) with the rosbags library.

Any rosbag2 bag with the documented topic names and types is accepted, including one written
by `ros2 bag record`; what is missing is named in a BagError.
"""

from pathlib import Path

from .. import cdr
from .. import topics as T
from ..core.errors import QuadFTCError
from .assemble import ARRAYS, TraceAssembler

REQUIRED = {
    T.ODOM: "nav_msgs/msg/Odometry",
    T.CONTROL: "geometry_msgs/msg/WrenchStamped",
    T.REFERENCE_ACTIVE: "geometry_msgs/msg/PoseStamped",
    T.ROTOR_THRUST: "sensor_msgs/msg/JointState",
    T.LYAPUNOV: "sensor_msgs/msg/JointState",
}
OPTIONAL = {
    T.GROUND_TRUTH: "nav_msgs/msg/Odometry",  # with a sensor model: the true state (odom is the measurement)
    T.ESTIMATES: "sensor_msgs/msg/JointState",
    T.SATURATION: "std_msgs/msg/Float64MultiArray",
    T.FAULT_SCHEDULE: "std_msgs/msg/Float64MultiArray",
    T.FAULT_APPLIED: "std_msgs/msg/Float64MultiArray",
    T.TRIAL_STATUS: "std_msgs/msg/String",
    T.BATTERY: "sensor_msgs/msg/BatteryState",
    T.ROTOR_PWM: "sensor_msgs/msg/JointState",
    T.EQUIVALENT_EFFECTIVENESS: "std_msgs/msg/Float64MultiArray",
}


STAMPED_DOUBLES = {"geometry_msgs/msg/WrenchStamped": 6, "geometry_msgs/msg/PoseStamped": 7}  # doubles after the header

# Types these topics had in bags of earlier versions (headerless; aligned by arrival), still read.
EARLIER = {T.LYAPUNOV: "std_msgs/msg/Float64", T.ESTIMATES: "std_msgs/msg/Float64MultiArray"}


class BagError(QuadFTCError):
    """A bag cannot be analysed; the message says why."""


def offered_qos(latched):
    """The QoS a topic is published with, so `ros2 bag play` offers the same (latched stays latched)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)  # unspecified deadline, lifespan and lease: the rmw defaults
    return Qos(
        QosHistory.KEEP_LAST,
        1 if latched else 10000,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        zero,
        zero,
        QosLiveliness.AUTOMATIC,
        zero,
        False,
    )


def find_bag(path, recover=True):
    """A bag folder from a bag folder or a run folder. A folder with an MCAP file but no
    metadata.yaml (its recorder was killed) is rebuilt first when ``recover``."""
    p = Path(path)
    for cand in (p, p / "bag"):
        if (cand / "metadata.yaml").is_file():
            return cand
    for cand in (p, p / "bag"):
        if recover and cand.is_dir() and list(cand.glob("*.mcap")):
            reindex(cand)
            return cand
    raise BagError(f"{path}: no rosbag2 bag here (no metadata.yaml in it or in {p / 'bag'})")


def reindex(path):
    """Rebuild a bag whose recorder died before writing metadata.yaml (and the MCAP's summary),
    as `ros2 bag reindex` does: the MCAP's records are streamed (the mcap library reads a file
    without its footer) into a complete bag in the same folder; the original file is kept beside
    it as ``*.mcap.unindexed``. Returns (folder, messages recovered)."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    folder = Path(path)
    if (folder / "bag").is_dir() and not list(folder.glob("*.mcap")):
        folder = folder / "bag"
    if (folder / "metadata.yaml").is_file():
        raise BagError(f"{folder}: has a metadata.yaml already; nothing to rebuild")
    sources = sorted(folder.glob("*.mcap"))
    if not sources:
        raise BagError(f"{folder}: no .mcap file to rebuild a bag from")
    latched = {name for name, _, qos, *_ in T.TOPICS if qos == "latched"}
    typestore = get_typestore(Stores.ROS2_JAZZY)
    staging = folder.with_name(folder.name + ".reindexing")
    if staging.exists():
        raise BagError(f"{staging} exists (an earlier rebuild stopped halfway?); remove it and retry")
    writer = Writer(staging, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    schemas, channels, count = {}, {}, 0
    try:
        for src in sources:
            with open(src, "rb") as f:
                try:
                    for record in StreamReader(f, skip_magic=False).records:
                        if isinstance(record, Schema):
                            schemas[record.id] = record.name
                        elif isinstance(record, Channel):
                            msgtype = schemas.get(record.schema_id)
                            if msgtype is None:
                                continue
                            channels[record.id] = writer.add_connection(
                                record.topic,
                                msgtype,
                                typestore=typestore,
                                offered_qos_profiles=[offered_qos(record.topic in latched)],
                            )
                        elif isinstance(record, Message) and record.channel_id in channels:
                            writer.write(channels[record.channel_id], record.log_time, record.data)
                            count += 1
                except (McapError, EOFError, ValueError, OSError, KeyError) as exc:
                    _ = exc  # the cut-off end of a killed recorder's file: keep what came before it
    finally:
        writer.close()
    for src in sources:
        src.rename(src.with_name(src.name + ".unindexed"))
    for f in staging.iterdir():
        f.rename(folder / f.name)
    staging.rmdir()
    write_checksums(folder)  # a closed bag now, as a recorder leaves one
    return folder, count


CHECKSUMS = "SHA256SUMS"  # in the bag folder, written by the recorder as it closes the bag


def _sha256(path):
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_checksums(bag):
    """SHA256SUMS for every file of the bag folder ``bag`` (sha256sum's format)."""
    bag = Path(bag)
    lines = [f"{_sha256(f)}  {f.name}" for f in sorted(bag.iterdir()) if f.is_file() and f.name != CHECKSUMS]
    tmp = bag / (CHECKSUMS + ".part")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(bag / CHECKSUMS)


def damaged_files(bag):
    """The bag's files whose bytes differ from SHA256SUMS (missing ones included); None when the
    bag has no checksums (its recorder was killed, or it came from elsewhere)."""
    sums = Path(bag) / CHECKSUMS
    if not sums.is_file():
        return None
    bad = []
    for line in sums.read_text().splitlines():
        digest, _, name = line.partition("  ")
        f = Path(bag) / name
        if not f.is_file() or _sha256(f) != digest:
            bad.append(name)
    return bad


def topic_counts(path):
    from rosbags.rosbag2 import Reader

    with Reader(find_bag(path)) as reader:
        return {c.topic: c.msgcount for c in reader.connections}, {c.topic: c.msgtype for c in reader.connections}


class RawFeed:
    """Feeds the per-step messages straight from their CDR bytes (quadftc_ros/cdr.py, a reader per
    topic): the numbers the assembler keeps, bit for bit those of the deserialized message, at a
    fraction of the cost. ``feed`` returns False for other types, and for a message not in classic
    CDR (the caller deserializes it)."""

    def __init__(self, asm):
        self.asm = asm
        self.readers = {}

    def feed(self, topic, msgtype, raw):
        how = self.readers.get(topic)
        if how is None:  # the topic's first message: its reader and where its numbers go
            asm = self.asm
            if msgtype == "nav_msgs/msg/Odometry":
                how = cdr.odometry_reader(), lambda o: asm.feed_odometry(o[0], *o[1:], topic=topic)
            elif msgtype == "sensor_msgs/msg/JointState":
                how = cdr.joint_state_reader(), lambda o: asm.feed_joint_state(topic, *o)
            elif msgtype in STAMPED_DOUBLES:
                how = cdr.stamped_reader(STAMPED_DOUBLES[msgtype]), lambda o: asm.feed_stamped(topic, *o)
            elif msgtype == "std_msgs/msg/Float64MultiArray" and topic in ARRAYS:
                how = cdr.array_reader(), lambda d: asm.feed_array(topic, d)
            else:
                how = False
            self.readers[topic] = how
        if how is False:
            return False
        o = how[0].read(raw)
        if o is None:
            return False
        how[1](o)
        return True


def read_trace(path, fast=True):
    """(Trace, assembler) from a bag; BagError names a missing topic or a wrong type. ``fast``:
    the per-step messages read from their bytes (False: every message deserialized in full)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag = find_bag(path)
    damaged = damaged_files(bag)
    if damaged:
        raise BagError(
            f"{bag}: the bag is damaged: {', '.join(damaged)} differ(s) from the checksums its recorder wrote "
            f"when it closed the bag ({CHECKSUMS})"
        )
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
            if t in types and types[t] != ty and types[t] != EARLIER.get(t)
        ]
        if wrong:
            raise BagError(f"{bag}: wrong message type: {'; '.join(wrong)}")
        typestore = get_typestore(Stores.ROS2_JAZZY)
        asm = TraceAssembler()
        raw_feed = RawFeed(asm) if fast else None
        wanted = [c for c in reader.connections if c.topic in REQUIRED or c.topic in OPTIONAL]
        try:
            for conn, _, raw in reader.messages(connections=wanted):
                if not (raw_feed is not None and raw_feed.feed(conn.topic, conn.msgtype, raw)):
                    asm.feed(conn.topic, typestore.deserialize_cdr(raw, conn.msgtype))
        except Exception as exc:  # noqa: BLE001 - a corrupted chunk surfaces as any of several errors
            raise BagError(f"{bag}: the bag is damaged ({type(exc).__name__}: {str(exc)[:200]})") from None
    finally:
        reader.close()
    status = asm.status or {}
    final = status.get("state") in ("finished", "diverged")  # an interrupted trial has no final status
    trace = asm.trace(status.get("t_ns") if final else None)
    if not len(trace):
        raise BagError(f"{bag}: no complete control step in the bag")
    return trace, asm
