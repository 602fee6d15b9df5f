"""The hardened command path through real processes: every command answered, and faults that take
effect on the step the bag says they did."""

import json
import math

import pytest

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.graph import node_parameters, write_params_file, write_resolved_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_ten_thousand_commands_published_as_fast_as_rclpy_can_get_ten_thousand_answers(tmp_path, launch_node, probe):
    from std_msgs.msg import String

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.common import EVERY_COMMAND

    pf = write_params_file({"fault_injector": {"rotors": 4}}, tmp_path / "p.yaml")
    launch_node("fault_injector", pf)
    answers = []
    probe.node.create_subscription(String, T.FAULT_RESULT, lambda m: answers.append(m.data), EVERY_COMMAND)
    pub = probe.node.create_publisher(String, T.FAULT_COMMAND, EVERY_COMMAND)
    assert probe.spin_until(
        lambda: pub.get_subscription_count() > 0 and probe.node.count_publishers(T.FAULT_RESULT), 30
    )
    n = 10_000
    for i in range(n):  # valid, in the future, so every one is accepted: the schedule grows to n events
        pub.publish(
            String(
                data=f'{{"type": "rotor_loss", "rotors": [{1 + i % 4}], "effectiveness": 0.5, '
                f'"time": {100 + i * 0.001:.3f}}}'
            )
        )
        if i % 500 == 0:
            probe.ex.spin_once(timeout_sec=0)
    assert probe.spin_until(lambda: len(answers) >= n, 120), f"{len(answers)} answers of {n}"
    results = [json.loads(a) for a in answers]
    assert len(results) == n and all(r["accepted"] for r in results)
    # one more is beyond max_events: refused, and says why
    pub.publish(String(data='{"type": "clear", "time": 500}'))
    assert probe.spin_until(lambda: len(answers) > n, 60)
    assert "schedule full (10000 events" in json.loads(answers[-1])["reason"]


def test_timed_commands_sent_during_a_trial_act_on_the_steps_the_bag_records(tmp_path, launch_node, probe):
    """Commands for times the plant has already passed, for now, and for later, during a lockstep
    trial: delivered thrust / commanded thrust is, at every step, the effectiveness of the applied
    schedule in the bag (thesis vehicle: no limits, no lag, so F_i = b_i F_cmd,i exactly)."""
    from nav_msgs.msg import Odometry
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import String

    from quadftc_ros import topics as T
    from quadftc_ros.core.faults import state_at, timeline_from_rows
    from quadftc_ros.nodes.common import EVERY_COMMAND, RELIABLE

    sc = load_scenario("ch4_fault_free", {"duration": 4.0})
    resolved = tmp_path / "scenario.yaml"
    write_resolved_scenario(sc, resolved)
    params = node_parameters(sc, resolved, tmp_path / "bag", tmp_path / "metrics.json")
    pf = write_params_file(params, tmp_path / "params.yaml")
    now = [0]
    answers = []
    probe.node.create_subscription(
        Odometry, T.ODOM, lambda m: now.__setitem__(0, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), RELIABLE
    )
    probe.node.create_subscription(String, T.FAULT_RESULT, lambda m: answers.append(json.loads(m.data)), EVERY_COMMAND)
    pub = probe.node.create_publisher(String, T.FAULT_COMMAND, EVERY_COMMAND)
    recorder = launch_node("recorder", pf)
    for node in ("fault_injector", "controller", "plant"):
        launch_node(node, pf)
    sent = 0
    k = 0
    while recorder.poll() is None and now[0] < 3_600_000_000:
        probe.spin_until(lambda: False, 0.02)
        if now[0] > 200_000_000 and sent < 40:
            b = 0.5 + 0.01 * (sent % 40)
            t = now[0] * 1e-9 - 0.002 * (k % 3)  # behind, at, or ahead of the plant: all race the loop
            k += 1
            cmd = {"type": "rotor_loss", "rotors": [1 + sent % 4], "effectiveness": b}
            if sent % 4:
                cmd["time"] = round(t + 0.001 * (sent % 2), 6)
            pub.publish(String(data=json.dumps(cmd)))
            sent += 1
    assert probe.spin_until(lambda: recorder.poll() is not None, 120) and recorder.returncode == 0
    assert sent == 40 and probe.spin_until(lambda: len(answers) >= 40, 5)

    store = get_typestore(Stores.ROS2_JAZZY)
    cmd, thrust, applied = {}, {}, None
    with Reader(tmp_path / "bag") as reader:
        for conn, _, raw in reader.messages():
            if conn.topic in (T.ROTOR_CMD, T.ROTOR_THRUST):
                m = store.deserialize_cdr(raw, conn.msgtype)
                t = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                (cmd if conn.topic == T.ROTOR_CMD else thrust)[t] = m.effort
            elif conn.topic == T.FAULT_APPLIED:
                applied = timeline_from_rows(store.deserialize_cdr(raw, conn.msgtype).data, 4)
    assert applied is not None and len(applied) > 10  # the commands reached the plant
    dt = 1_000_000
    checked = 0
    for t, f_cmd in cmd.items():
        if t + dt not in thrust:
            continue
        b = state_at(applied, t).rotor_effectiveness
        for bi, c, f in zip(b, f_cmd, thrust[t + dt]):
            assert f == pytest.approx(bi * c, rel=1e-12, abs=1e-12), (t, b, f_cmd, thrust[t + dt])
        checked += 1
    assert checked == 4000
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["steps"] == 4000 and not math.isnan(metrics["final_error"]["z"])
