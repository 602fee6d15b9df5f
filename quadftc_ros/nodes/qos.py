"""Quality of service by purpose: reliable for commands and the lockstep loop, transient-local depth 1
for the current fault state and configuration (latched), deeper queues where nothing may be lost."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Reliable keep-last on the publisher side drops samples a slow subscriber has not acknowledged
# once the history is full; 10,000 is 10 s of a 1 kHz loop, so the recorder never loses any.
RELIABLE = QoSProfile(
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
LATCHED = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
LATCHED_MANY = QoSProfile(  # a latched topic with several publishers, each of whose last message counts
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
# Fault commands and their answers: keep all, so a burst is held back by reliable flow control
# instead of dropped, and every command that reaches the wire is answered (a deep keep-last queue
# costs Fast DDS more per message the deeper it is: depth 100,000 took 1.8 ms a command).
EVERY_COMMAND = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_ALL,
)
# A controller's state input: the newest state only. A controller that falls behind a realtime plant
# then answers the state that is current, not a queue of old ones (lockstep has one state in flight).
NEWEST = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
# The recorder must not lose a message even when it falls behind a fast lockstep loop.
RECORDING = QoSProfile(
    depth=100000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
# A viewer: best effort, shallow. It drops what it cannot take rather than holding any publisher
# back (a live view must never slow the lockstep loop); it shows a decimated stream anyway.
VIEW = QoSProfile(
    depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)

# A latched topic published on change (the controller's modes, the detector's verdicts) is sent
# again every this many control steps once it has news: a reliable reader learns of a lost sample
# when a later one arrives, else only at the writer's next heartbeat (3 s), and a trial on a
# loaded machine can end first, the news missing from its metrics.
LATCHED_RESEND = 100
