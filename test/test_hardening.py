"""The hardened command path through real processes: every command answered, and faults that take
effect on the step the bag says they did."""

import json
import math

import pytest

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.nodes.graph import node_parameters, write_params_file, write_resolved_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
_LEASES = []  # held to the session's end (see _own_domain)


@pytest.fixture(autouse=True)
def _own_domain(monkeypatch):
    """Each test here on a ROS domain of its own. They kill nodes, and a killed node's endpoints
    stay in the DDS graph for their 20 s lease: a test after it on the same domain counts them as a
    second plant ("2 publishers on /quadftc/trial_status"). The leases are held until the session
    ends, so no later trial picks a domain where such endpoints may linger."""
    from quadftc_ros.nodes.graph import DomainLease

    lease = DomainLease()
    _LEASES.append(lease)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(lease.domain_id))


def command_channel(probe, timeout):
    """(publisher on the fault command topic, list the raw answers arrive in), both keep-all as
    the injector's, once the injector is matched both ways: our publisher to its subscription, and
    its answer publisher to our subscription (the answers are volatile: the graph knowing of the
    publisher is not enough, an answer sent before the match is lost)."""
    from std_msgs.msg import String

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.qos import EVERY_COMMAND

    answers = []
    sub = probe.node.create_subscription(String, T.FAULT_RESULT, lambda m: answers.append(m.data), EVERY_COMMAND)
    pub = probe.node.create_publisher(String, T.FAULT_COMMAND, EVERY_COMMAND)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0, timeout)
    return pub, answers


def publish_held_back(probe, pub, msg):
    """Publish on a keep-all topic; when Fast DDS's flow control holds the writer back longer than
    its blocking time (a publisher far ahead of the injector), spin and try again. Returns the
    number of retries."""
    from rclpy._rclpy_pybind11 import RCLError

    retries = 0
    while True:
        try:
            pub.publish(msg)
            return retries
        except RCLError:
            retries += 1
            probe.ex.spin_once(timeout_sec=0.05)


def test_ten_thousand_commands_published_as_fast_as_rclpy_can_get_ten_thousand_answers(tmp_path, launch_node, probe):
    from std_msgs.msg import String

    pf = write_params_file({"fault_injector": {"rotors": 4}}, tmp_path / "p.yaml")
    launch_node("fault_injector", pf)
    pub, answers = command_channel(probe, 30)
    n = 10_000
    retries = 0
    for i in range(n):  # valid, in the future, so every one is accepted: the schedule grows to n events
        text = f'{{"type": "rotor_loss", "rotors": [{1 + i % 4}], "effectiveness": 0.5, "time": {100 + i * 0.001:.3f}}}'
        retries += publish_held_back(probe, pub, String(data=text))
        if i % 500 == 0:
            probe.ex.spin_once(timeout_sec=0)
    print(f"publish held back {retries} time(s)")
    assert probe.spin_until(lambda: len(answers) >= n, 120), f"{len(answers)} answers of {n}"
    results = [json.loads(a) for a in answers]
    assert len(results) == n and all(r["accepted"] for r in results)
    # one more is beyond max_events: refused, and says why
    pub.publish(String(data='{"type": "clear", "time": 500}'))
    assert probe.spin_until(lambda: len(answers) > n, 60)
    assert "schedule full (10000 events" in json.loads(answers[-1])["reason"]


def commands_thrust_applied(bag):
    """From a trial's bag: rotor commands and delivered thrusts by stamp (ns), and the fault
    timeline the plant applied (None if it published none)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from quadftc_ros import topics as T
    from quadftc_ros.core.faults.timeline import timeline_from_rows

    store = get_typestore(Stores.ROS2_JAZZY)
    cmd, thrust, applied = {}, {}, None
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic in (T.ROTOR_CMD, T.ROTOR_THRUST):
                m = store.deserialize_cdr(raw, conn.msgtype)
                t = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                (cmd if conn.topic == T.ROTOR_CMD else thrust)[t] = m.effort
            elif conn.topic == T.FAULT_APPLIED:
                applied = timeline_from_rows(store.deserialize_cdr(raw, conn.msgtype).data, 4)
    return cmd, thrust, applied


def test_timed_commands_sent_during_a_trial_act_on_the_steps_the_bag_records(tmp_path, launch_node, probe):
    """Commands for times the plant has already passed, for now, and for later, during a lockstep
    trial: delivered thrust / commanded thrust is, at every step, the effectiveness of the applied
    schedule in the bag (thesis vehicle: no limits, no lag, so F_i = b_i F_cmd,i exactly)."""
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    from quadftc_ros import topics as T
    from quadftc_ros.core.faults.timeline import state_at
    from quadftc_ros.nodes.qos import RELIABLE

    # long enough that the probe, matched after the graph started, still sends 40 at one per 20 ms
    sc = load_scenario("ch4_fault_free", {"duration": 20.0})
    resolved = tmp_path / "scenario.yaml"
    write_resolved_scenario(sc, resolved)
    params = node_parameters(sc, resolved, tmp_path / "bag", tmp_path / "metrics.json")
    pf = write_params_file(params, tmp_path / "params.yaml")
    now = [0]
    probe.node.create_subscription(
        Odometry, T.ODOM, lambda m: now.__setitem__(0, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), RELIABLE
    )
    recorder = launch_node("recorder", pf)
    for node in ("fault_injector", "controller", "plant"):
        launch_node(node, pf)
    pub, answers = command_channel(probe, 60)  # matched first: a command sent before is lost unanswered
    sent = 0
    k = 0
    while recorder.poll() is None and now[0] < 19_600_000_000 and sent < 40:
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

    cmd, thrust, applied = commands_thrust_applied(tmp_path / "bag")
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
    assert checked == 20000
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["steps"] == 20000 and not math.isnan(metrics["final_error"]["z"])


def test_commands_of_the_new_fault_kinds_act_in_the_plant_as_the_applied_schedule_says(tmp_path, launch_node, probe):
    """A stuck rotor, a ramp, an intermittent loss and a clear of one rotor sent during a lockstep trial: at
    every step the bag records, a stuck rotor delivers one thrust and the others b(t_k) x their
    command, with b(t_k) from the applied schedule (ramps evaluated), the thesis vehicle having
    no limits and no lag."""
    from std_msgs.msg import String

    from quadftc_ros.core.faults.state import STUCK
    from quadftc_ros.core.faults.timeline import entry_at, state_at

    # Without a controller the lockstep plant holds at its first step, so the commands' times are
    # ahead of it however loaded the machine is; the controller starts once all are answered.
    nodes, pf = _graph(tmp_path, launch_node, duration=12.0, nodes=("recorder", "fault_injector", "plant"))
    pub, answers = command_channel(probe, 60)
    t = 3.0  # after the initial transient (the thesis vehicle starts tilted 30 deg)
    commands = [
        {"type": "rotor_stuck", "rotors": [2], "time": t},  # at the thrust it had then
        {"type": "rotor_degradation", "rotors": [4], "effectiveness": 0.5, "duration": 1.0, "time": t + 0.2},
        {
            "type": "intermittent",
            "fault": {"type": "rotor_loss", "rotors": [1], "effectiveness": 0.6},
            "period": 0.5,
            "duty": 0.4,
            "until": t + 3.0,
            "time": t + 0.1,
        },
        {"type": "clear", "rotors": [2], "time": t + 4.0},  # rotor 2 only: rotor 4 stays degraded
    ]
    for c in commands:
        publish_held_back(probe, pub, String(data=json.dumps(c)))
    assert probe.spin_until(lambda: len(answers) >= 4, 30)
    assert all(json.loads(a)["accepted"] for a in answers), answers
    launch_node("controller", pf)
    assert probe.spin_until(lambda: nodes["recorder"].poll() is not None, 120)

    cmd, thrust, applied = commands_thrust_applied(tmp_path / "bag")
    assert applied is not None and len(applied) > 8  # stuck, ramp, 6 intermittent switches, clear
    dt, stuck, ramp_steps, checked = 1_000_000, [], 0, 0
    for t_ns, f_cmd in cmd.items():
        if t_ns + dt not in thrust:
            continue
        entry, state = entry_at(applied, t_ns), state_at(applied, t_ns)
        for i, (c, f) in enumerate(zip(f_cmd, thrust[t_ns + dt])):
            if entry.modes and entry.modes[i][0] == STUCK:
                stuck.append(f)
            else:
                assert f == pytest.approx(state.rotor_effectiveness[i] * c, rel=1e-12, abs=1e-12), (t_ns, i)
        ramp_steps += 0.5 < state.rotor_effectiveness[3] < 1.0
        checked += 1
    assert checked == 12000
    assert len(stuck) == 4000 and len(set(stuck)) == 1 and stuck[0] > 1.0  # 4 s at the thrust it had
    assert ramp_steps == 999  # the ramp's 1 s, its last step at 0.5
    assert state_at(applied, 11 * 10**9).rotor_effectiveness == (1.0, 1.0, 1.0, 0.5)


def _cli(*args, timeout=300, **kw):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "quadftc_ros.cli", *args], capture_output=True, text=True, timeout=timeout, **kw
    )


def _graph(tmp_path, launch_node, name="ch4_fault_free", duration=4.0, nodes=None, **plant):
    sc = load_scenario(name, {"duration": duration})
    resolved = write_resolved_scenario(sc, tmp_path / "scenario.yaml")
    params = node_parameters(sc, resolved, tmp_path / "bag", tmp_path / "metrics.json")
    params["plant"].update(plant)
    params["fault_injector"]["exit_after_trial"] = 0.0  # kept alive: tests look at it after the trial
    pf = write_params_file(params, tmp_path / "params.yaml")
    nodes = nodes or ("recorder", "fault_injector", "controller", "plant")
    return {n: launch_node(n, pf) for n in nodes}, pf


def test_sigint_on_a_ros_trial_leaves_a_run_folder_that_says_it_was_interrupted(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "quadftc_ros.cli",
            "trial",
            "ch4_fault_free",
            "--engine",
            "ros",
            "--out",
            str(tmp_path),
            "--duration",
            "30",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # (run from a shell's background job, the suite inherits SIGINT ignored, and so would the
        # trial, which then never hears the SIGINT this test sends)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    end = time.monotonic() + 120
    while time.monotonic() < end and not list(tmp_path.glob("*/bag/*.mcap")):
        time.sleep(0.2)
    # Some of the trial flown, judged by the bag, not by wall time: its file grows once the
    # recorder writes its first chunk of steps (a loaded machine may take many seconds to start).
    (mcap,) = tmp_path.glob("*/bag/*.mcap")
    start = mcap.stat().st_size
    while time.monotonic() < end and mcap.stat().st_size <= start:
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    (run,) = tmp_path.iterdir()
    m = json.loads((run / "metrics.json").read_text())
    assert m["interrupted"] is True and m["reason"] == "interrupted (SIGINT)"
    assert 0 < m["last_step"] < 30000 and m["last_time"] == pytest.approx(m["last_step"] * 1e-3)
    r = _cli("report", str(run), "--out", str(tmp_path / "rep"))
    assert r.returncode == 0 and f"INTERRUPTED at step {m['last_step']}" in r.stdout, r.stdout + r.stderr


def test_a_killed_recorders_bag_is_rebuilt_by_the_reader_and_by_bag_reindex(tmp_path, launch_node, probe):
    import os
    import shutil
    import signal

    from nav_msgs.msg import Odometry

    from quadftc_ros import topics as T
    from quadftc_ros.analysis.bagio import read_trace, topic_counts
    from quadftc_ros.nodes.qos import RELIABLE

    # A trial far longer than the kill's 8 s: the probe can lag the loop by many seconds on a loaded
    # machine, and the kill must land before the trial (and the bag) ends. Without the recorder's
    # progress the plant holds within recorder_window, so the trial cannot end first.
    nodes, _ = _graph(tmp_path, launch_node, duration=600.0)
    newest = [0]
    probe.node.create_subscription(Odometry, T.ODOM, lambda m: newest.__setitem__(0, m.header.stamp.sec), RELIABLE)
    assert probe.spin_until(lambda: newest[0] >= 8, 120)
    os.killpg(nodes["recorder"].pid, signal.SIGKILL)
    nodes["recorder"].wait(10)
    bag = tmp_path / "bag"
    assert not (bag / "metadata.yaml").exists() and list(bag.glob("*.mcap"))
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    trace, asm = read_trace(bag)  # rebuilt on read
    assert (bag / "metadata.yaml").is_file() and trace["t"][0] == 0.0 and len(trace) > 1000
    assert list(trace["t"][:3]) == [0.0, 0.001, 0.002]
    r = _cli("bag", "reindex", str(copy))
    assert r.returncode == 0 and "rebuilt" in r.stdout, r.stderr
    assert topic_counts(copy)[0] == topic_counts(bag)[0]
    assert _cli("bag", "reindex", str(copy)).returncode == 2  # once is enough: it says so


def test_trials_started_together_get_their_own_domains_and_do_not_cross_talk(tmp_path):
    import subprocess
    import sys

    from quadftc_ros.core.sim.engine import run_offline

    def start(name, *extra):
        return subprocess.Popen(
            [
                sys.executable,
                "-m",
                "quadftc_ros.cli",
                "trial",
                name,
                "--engine",
                "ros",
                "--json",
                "--duration",
                "3",
                *extra,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    import yaml

    from quadftc_ros.core.scenario import find_scenario

    data = yaml.safe_load(find_scenario("ch4_rotors_1234_loss50").read_text())
    data["events"][0]["time"] = 1.0  # all four rotors at 50% from 1 s: a different result
    data["name"] = "loss_at_1s"
    (tmp_path / "loss.yaml").write_text(yaml.safe_dump(data))
    names = (str(tmp_path / "loss.yaml"), "ch4_fault_free")
    procs = [start(n) for n in names]
    outs = [p.communicate(timeout=300) for p in procs]
    for name, p, (out, err) in zip(names, procs, outs):
        assert p.returncode == 0, err
        ros = json.loads(out)
        off, _ = run_offline(load_scenario(name, {"duration": 3.0}))
        assert ros["final_error"]["z"] == pytest.approx(off["final_error"]["z"], abs=1e-9)
    assert json.loads(outs[0][0])["settings"]["ros_domain_id"] != json.loads(outs[1][0])["settings"]["ros_domain_id"]
    # told to share one domain: the trials hear each other, and fail loudly instead of mixing
    procs = [start(n, "--domain-id", "88") for n in names]
    outs = [p.communicate(timeout=300) for p in procs]
    failed = [err for p, (_, err) in zip(procs, outs) if p.returncode != 0]
    assert failed and all("shares this ROS graph" in err for err in failed), outs


def test_forged_schedule_and_status_are_refused_not_applied(tmp_path, launch_node, probe):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray, String

    from quadftc_ros import topics as T
    from quadftc_ros.core.faults.timeline import FaultSchedule, timeline_to_rows
    from quadftc_ros.nodes.qos import LATCHED, RELIABLE

    said = []  # what the plant says on /diagnostics: its refusal, whenever discovery delivers the forgery
    probe.node.create_subscription(
        DiagnosticArray, T.DIAGNOSTICS, lambda m: said.extend((st.name, st.message) for st in m.status), RELIABLE
    )
    # Long enough that the trial cannot end before the graph has discovered the forger (a 6 s trial
    # once finished, on a fast machine, before the probe's publishers were matched).
    nodes, _ = _graph(tmp_path, launch_node, duration=20.0)
    rows = timeline_to_rows(FaultSchedule().timeline)
    rows[1] = -1.0  # b1 = -1
    forged = probe.node.create_publisher(Float64MultiArray, T.FAULT_SCHEDULE, LATCHED)
    status = probe.node.create_publisher(String, T.TRIAL_STATUS, LATCHED)
    # latched: delivered whenever the graph matches them (the plant then fails the trial as forged)
    forged.publish(Float64MultiArray(data=rows))
    status.publish(String(data=json.dumps({"state": "finished", "step": 3000, "t": 3.0, "t_ns": 3 * 10**9})))
    assert probe.spin_until(lambda: nodes["recorder"].poll() is not None, 120)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert "error" in m and ("publishers on" in m["error"] or "ignored" in m["error"]), m
    import signal

    def refused():
        # the plant's own word (the recorder names the second publisher too, on its own status)
        return any("plant" in name and ("must be in [0, 1], got -1.0" in x or "publishers on" in x) for name, x in said)

    # the plant refuses the forged schedule when it arrives, or its 1 Hz check of second sources
    # names the forger: wait for either (on a loaded machine discovery can take seconds)
    assert probe.spin_until(refused, 60), said[-10:]
    nodes["plant"].send_signal(signal.SIGINT)
    nodes["plant"].wait(20)  # its log is buffered: read it once the plant has ended
    plant_log = (tmp_path / "plant.log").read_text()
    assert "rotor effectiveness 1 must be in [0, 1], got -1.0" in plant_log or "publishers on" in plant_log
    assert "ZeroDivisionError" not in plant_log and "Traceback" not in plant_log


def test_a_forged_rotor_command_fails_the_trial_naming_the_forger(tmp_path, launch_node, probe):
    """A node that answers the plant's state with rotor commands of its own, as the controller does
    (same topic, same stamps): its commands cannot be told from the controller's, so the plant
    fails the trial and names it. (A killed and restarted controller is not a forger: the next test.)"""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.conversions import rotor_message
    from quadftc_ros.nodes.qos import LATCHED, RELIABLE

    nodes, _ = _graph(tmp_path, launch_node, duration=30.0)
    states = []
    probe.node.create_subscription(String, T.TRIAL_STATUS, lambda m: states.append(json.loads(m.data)), LATCHED)
    names = [f"rotor_{i}" for i in range(1, 5)]
    forged, sent = [], []

    def answer(m):  # the forger, joining once the trial has flown 1 s: zero thrust at the step offered
        t_ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        if t_ns > 10**9:
            if not forged:
                forged.append(probe.node.create_publisher(JointState, T.ROTOR_CMD, RELIABLE))
            forged[0].publish(rotor_message(t_ns, [0.0] * 4, names))
            sent.append(t_ns)

    probe.node.create_subscription(Odometry, T.ODOM, answer, RELIABLE)
    assert probe.spin_until(lambda: states and states[-1]["state"] == "failed", 120), states[-3:]
    reason = states[-1]["reason"]
    assert reason.startswith("/test_probe publishes /quadftc/rotor_cmd, which only /controller may"), reason
    assert sent and 10**9 < states[-1]["t_ns"] < 29 * 10**9  # ended by the forger, long before the 30 s end
    assert probe.spin_until(lambda: nodes["recorder"].poll() is not None, 120)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert "/test_probe publishes /quadftc/rotor_cmd" in m["error"], m
    assert nodes["plant"].poll() is None or nodes["plant"].returncode == 0  # the plant itself did not crash


def test_a_silent_controller_stalls_the_trial_and_a_restarted_one_continues_the_same_reference(
    tmp_path, launch_node, probe
):
    import os
    import signal

    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.qos import LATCHED, RELIABLE

    # long enough that the kill at t > 1 s (as the probe sees it, behind the loop) lands mid-trial
    # stall_timeout 15 s: stalled at 15 s, failed at 30 s, so a restarted controller has 15 s of wall
    # time to start, be discovered and take the latched schedule (with 10 s, once in a full loaded
    # suite, the new controller heard no state in its 10 s though the plant re-sent it: the killed
    # one's participant stays in the DDS graph for its 20 s lease)
    nodes, pf = _graph(tmp_path, launch_node, duration=20.0, stall_timeout=15.0)
    states, diags, refs = [], [], []
    probe.node.create_subscription(String, T.TRIAL_STATUS, lambda m: states.append(json.loads(m.data)), LATCHED)
    probe.node.create_subscription(
        DiagnosticArray, T.DIAGNOSTICS, lambda m: diags.extend((s.level, s.message) for s in m.status), RELIABLE
    )
    probe.node.create_subscription(
        PoseStamped,
        T.REFERENCE_ACTIVE,
        lambda m: refs.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.pose.position.z)),
        RELIABLE,
    )
    assert probe.spin_until(lambda: refs and refs[-1][0] > 1.0, 120)
    os.killpg(nodes["controller"].pid, signal.SIGKILL)
    assert probe.spin_until(lambda: states and states[-1]["state"] == "stalled", 60), states
    n = len(refs)
    # at once: the plant fails the trial after twice the stall timeout, and a controller takes
    # seconds to start on a loaded machine
    launch_node("controller", pf)  # a new controller picks up where the plant is
    # the WARN before the stall: the one-off line or the 1 Hz status, whichever the probe has taken
    assert probe.spin_until(lambda: any(lvl in (b"\x01", 1) for lvl, msg in diags if "no rotor command" in msg), 5), [
        d for d in diags if d[1] not in ("nominal", "recording")
    ]
    assert probe.spin_until(lambda: any(msg.startswith("stalled:") for _, msg in diags), 5)
    assert probe.spin_until(lambda: nodes["recorder"].poll() is not None, 120)
    after = refs[n:]
    assert after and all(z == pytest.approx(1.0 + 0.1 * t, abs=1e-9) for t, z in after)
    assert after[0][0] > 1.0  # the ramp did not restart at t = 0
    # (the probe may still be taking the backlog of 1 kHz references in when the recorder exits)
    assert probe.spin_until(lambda: states[-1]["state"] == "finished", 60), states[-1]
    # What the bag lacks is what metrics.json says it lacks: per per-step topic, the messages
    # recorded and the steps in ran.gaps make up every step of the trial.
    from quadftc_ros.analysis.bagio import topic_counts

    ran = json.loads((tmp_path / "metrics.json").read_text())["ran"]
    counts, _ = topic_counts(tmp_path)
    assert ran["partial"] is None, ran["partial"]
    for topic in (T.ODOM, T.ROTOR_THRUST, T.ROTOR_CMD, T.CONTROL, T.REFERENCE_ACTIVE, T.LYAPUNOV):
        missing = sum(g["steps"] for g in ran["gaps"] if g["topic"] == topic)
        assert counts[topic] + missing == 20001, (topic, counts[topic], ran["gaps"])
    # the metrics are over the steps with both the state and the reference (the restarted
    # controller's topics are each matched by the recorder in their own time: their gaps differ)
    assert not [g for g in ran["gaps"] if g["topic"] == T.ODOM], ran["gaps"]
    missing = sum(g["steps"] for g in ran["gaps"] if g["topic"] == T.REFERENCE_ACTIVE)
    assert ran["steps"] == 20000 - missing, ran


def test_two_vehicles_in_one_graph_under_their_own_namespaces(tmp_path, launch_node):
    """Relative topic names: `-r __ns:=/uavN` moves a whole trial graph; two run side by side in
    one ROS domain, each its own lockstep loop, bag and metrics, each agreeing with offline."""
    import yaml

    from quadftc_ros.core.scenario import find_scenario
    from quadftc_ros.core.sim.engine import run_offline

    data = yaml.safe_load(find_scenario("ch4_rotors_1234_loss50").read_text())
    data["events"][0]["time"] = 1.0
    (tmp_path / "loss.yaml").write_text(yaml.safe_dump(data))
    cases = {"/uav1": str(tmp_path / "loss.yaml"), "/uav2": "ch4_fault_free"}
    recorders = {}
    for ns, name in cases.items():
        sc = load_scenario(name, {"duration": 3.0})
        d = tmp_path / ns.strip("/")
        d.mkdir()
        resolved = write_resolved_scenario(sc, d / "scenario.yaml")
        params = node_parameters(sc, resolved, d / "bag", d / "metrics.json")
        pf = write_params_file({f"{ns.strip('/')}/{k}": v for k, v in params.items()}, d / "params.yaml")
        recorders[ns] = launch_node("recorder", pf, ns)
        for node in ("fault_injector", "controller", "plant"):
            launch_node(node, pf, ns)
    for ns, rec in recorders.items():
        assert rec.wait(180) == 0, (tmp_path / f"{ns.strip('/')}_recorder.log").read_text()
    for ns, name in cases.items():
        ros = json.loads((tmp_path / ns.strip("/") / "metrics.json").read_text())
        off, _ = run_offline(load_scenario(name, {"duration": 3.0}))
        assert ros["steps"] == 3000 and ros["final_error"]["z"] == pytest.approx(off["final_error"]["z"], abs=1e-9)
    z1 = json.loads((tmp_path / "uav1" / "metrics.json").read_text())["final_error"]["z"]
    z2 = json.loads((tmp_path / "uav2" / "metrics.json").read_text())["final_error"]["z"]
    assert z1 != pytest.approx(z2, abs=1e-3)  # two different trials, not one heard twice


def hostile_commands(n, seed=11):
    """n commands the parser refuses: wrong types, alias bombs, deep nesting, junk, huge strings."""
    import random

    from quadftc_ros.core.errors import FaultError
    from quadftc_ros.core.faults.events import parse_fault_command

    rng = random.Random(seed)
    bomb = "a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
        f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi")
    )
    bad_values = [True, "0.5", None, [], {}, 1e308, -1, 0, 7, "\x1b[2J", [[1]]]
    out = []
    while len(out) < n:
        form = rng.randrange(5)
        if form == 0:
            key = rng.choice(["effectiveness", "rotors", "time", "mass_scale", "annunciated", "\n[ERROR]", "duty"])
            kinds = ["rotor_loss", "uncertainty", "Rotor_Loss", 3, "rotor_stuck", "rotor_float", "intermittent"]
            d = {"type": rng.choice(kinds), key: rng.choice(bad_values)}
            text = json.dumps(d)
        elif form == 1:
            text = bomb
        elif form == 2:
            text = "[" * rng.randrange(40, 3000)
        elif form == 3:
            text = "x" * rng.choice([5000, 100_000])
        else:
            text = "".join(chr(rng.randrange(1, 0x3000)) for _ in range(rng.randrange(1, 100)))
        try:
            parse_fault_command(text, now_ns=0)
        except FaultError:
            out.append(text)
    out[1000:1011] = ["y" * 50_000_000] + ["z" * 1_000_000] * 10  # one 50 MB string, ten of 1 MB
    return out[:n]


def test_ten_thousand_hostile_commands_during_a_lockstep_trial_change_nothing(tmp_path, launch_node, probe):
    from std_msgs.msg import String

    from quadftc_ros.nodes.graph import run_ros_trial

    commands = hostile_commands(10_000)
    nodes, _ = _graph(tmp_path, launch_node, name="ch4_rotor_3_loss50", duration=12.0)
    pub, answers = command_channel(probe, 60)
    retries = 0
    for i, text in enumerate(commands):
        retries += publish_held_back(probe, pub, String(data=text))
        if i % 200 == 0:
            probe.ex.spin_once(timeout_sec=0)
    print(f"publish held back {retries} time(s)")
    assert probe.spin_until(lambda: len(answers) >= len(commands), 300), f"{len(answers)} answers"
    assert all(json.loads(a)["accepted"] is False and len(a) < 1000 for a in answers)
    injector = nodes["fault_injector"]
    assert injector.poll() is None  # alive
    peak_kb = int(next(ln for ln in open(f"/proc/{injector.pid}/status") if ln.startswith("VmHWM")).split()[1])
    print(f"fault_injector peak RSS after 10,000 hostile commands: {peak_kb / 1024:.0f} MB")
    assert peak_kb < 400 * 1024
    assert probe.spin_until(lambda: nodes["recorder"].poll() is not None, 300)
    ros = json.loads((tmp_path / "metrics.json").read_text())
    # the clean run: the same graph (composed, on a domain of its own), no commands
    clean, _ = run_ros_trial(load_scenario("ch4_rotor_3_loss50", {"duration": 12.0}), composed=True)
    assert ros["final_error"] == clean["final_error"] and ros["steps"] == clean["steps"]
    assert ros["rms_error"] == clean["rms_error"] and ros["peak_error_after_fault"] == clean["peak_error_after_fault"]


def test_a_trial_over_its_timeout_ends_with_a_message_not_a_traceback(tmp_path):
    r = _cli("trial", "ch4_fault_free", "--engine", "ros", "--timeout", "1", "--out", str(tmp_path))
    assert r.returncode == 1, r.stderr
    assert "did not finish within 1.0 s (--timeout)" in r.stderr and "Traceback" not in r.stderr
