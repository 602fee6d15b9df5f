"""Trials as data: bags, run folders, metrics from bags, report, SIGINT, foreign bags."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("rosbags")

from quadftc_ros import topics as T  # noqa: E402
from quadftc_ros.analysis.bagio import BagError, read_trace, topic_counts  # noqa: E402
from quadftc_ros.analysis.figures import series  # noqa: E402
from quadftc_ros.analysis.report import analyse, report  # noqa: E402
from quadftc_ros.core.scenario import load_scenario  # noqa: E402
from quadftc_ros.core.sim.engine import run_offline  # noqa: E402
from quadftc_ros.core.sim.metrics import compute_metrics  # noqa: E402
from quadftc_ros.nodes.graph import run_ros_trial  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CH = ("z", "roll", "pitch", "yaw")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One recorded ROS trial (processes), shared by the tests below."""
    sc = load_scenario("ch4_rotor_3_loss50", {"duration": 12.0})
    result, run_dir = run_ros_trial(sc, out=tmp_path_factory.mktemp("runs"))
    return sc, result, run_dir


def test_run_folder_contents(run):
    sc, result, run_dir = run
    for name in (
        "metrics.json",
        "scenario.yaml",
        "params.yaml",
        "provenance.json",
        "altitude.png",
        "attitude_errors.png",
        "rotor_thrust.png",
        "bag/metadata.yaml",
    ):
        assert (run_dir / name).is_file(), name
    prov = json.loads((run_dir / "provenance.json").read_text())
    assert prov["version"] and prov["source_revision"]
    assert load_scenario(str(run_dir / "scenario.yaml")).duration == 12.0  # the exact scenario run
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["final_error"] == pytest.approx(result["final_error"])


def test_bag_has_every_topic_with_expected_counts(run):
    sc, _, run_dir = run
    counts, types = topic_counts(run_dir)
    steps = sc.steps + 1  # states at t_0 .. t_N
    # Lockstep: one state per step and one answer per state; none is lost (nor re-sent on a
    # machine that keeps up within the plant's resend_period).
    for topic in (T.ODOM, T.ROTOR_THRUST, T.ROTOR_CMD, T.CONTROL, T.REFERENCE_ACTIVE, T.LYAPUNOV):
        assert counts[topic] == steps, topic
    assert T.EULER not in counts  # plotting only: the recorder does not take it
    for topic in (T.FAULT_SCHEDULE, T.EFFECTIVENESS, T.TRIAL_STATUS, T.DIAGNOSTICS, T.VEHICLE):
        assert counts.get(topic, 0) >= 1, topic
    assert types[T.ODOM] == "nav_msgs/msg/Odometry"
    # The metadata says how each topic was offered: latched topics play back latched.
    import yaml

    meta = yaml.safe_load((run_dir / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    qos = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
        for t in meta["topics_with_message_count"]
    }
    assert qos[T.TRIAL_STATUS]["durability"] == "transient_local" and qos[T.TRIAL_STATUS]["depth"] == 1
    assert qos[T.ODOM]["durability"] == "volatile" and qos[T.ODOM]["reliability"] == "reliable"
    # The effectiveness topic switched at the fault: nominal first, rotor 3 at 0.5 after.
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(run_dir / "bag") as r:
        conns = [c for c in r.connections if c.topic == T.EFFECTIVENESS]
        effs = [list(ts.deserialize_cdr(raw, c.msgtype).data) for c, _, raw in r.messages(connections=conns)]
    assert effs[0] == [1.0, 1.0, 1.0, 1.0] and effs[-1] == [1.0, 1.0, 0.5, 1.0]


def test_bag_messages_deserialize_with_rclpy(run):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader

    _, _, run_dir = run
    with Reader(run_dir / "bag") as r:
        conns = [c for c in r.connections if c.topic == T.ODOM]
        stamps = []
        for i, (_, _, raw) in enumerate(r.messages(connections=conns)):
            msg = deserialize_message(raw, Odometry)
            stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            if i > 50:
                break
    assert stamps[:3] == [0, 1_000_000, 2_000_000]


def test_the_bag_has_tf_and_markers_drawn_from_its_own_states_and_thrusts(run):
    """/tf and /quadftc/markers (viewer/standard.py), 30 per simulated second: each transform is
    the recorded state of its stamp, each arrow that step's delivered thrust at 0.05 m/N; rclpy
    reads the markers (rviz2 and Foxglove read the same from the bag)."""
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from visualization_msgs.msg import MarkerArray

    sc, _, run_dir = run
    ts = get_typestore(Stores.ROS2_JAZZY)
    got = {T.ODOM: {}, T.ROTOR_THRUST: {}, T.TF: {}, T.MARKERS: {}, T.REFERENCE_ACTIVE: {}}
    with Reader(run_dir / "bag") as r:
        for c, t, raw in r.messages(connections=[c for c in r.connections if c.topic in got]):
            if c.topic == T.MARKERS:
                got[c.topic][t] = deserialize_message(raw, MarkerArray)
            else:
                got[c.topic][t] = ts.deserialize_cdr(raw, c.msgtype)
    stamps = sorted(got[T.TF])
    assert len(stamps) == round(sc.duration * 30) + 1 and sorted(got[T.MARKERS]) == stamps
    assert stamps[:3] == [0, 34_000_000, 67_000_000]
    thrust = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m.effort for m in got[T.ROTOR_THRUST].values()}
    state = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m.pose.pose for m in got[T.ODOM].values()}
    n = len(sc.vehicle.geometry.rotors)
    for t in stamps:
        (tf,) = got[T.TF][t].transforms
        pose, tr = state[t], tf.transform
        assert (tf.header.frame_id, tf.child_frame_id) == ("world", "base_link")
        assert (tr.translation.x, tr.translation.y, tr.translation.z) == (
            pose.position.x,
            pose.position.y,
            pose.position.z,
        )
        assert tr.rotation.w == pose.orientation.w and tr.rotation.x == pose.orientation.x
        arrows = got[T.MARKERS][t].markers[:n]
        lengths = [(a.points[1].z - a.points[0].z) / 0.05 for a in arrows]  # thesis rotors thrust along body z
        assert lengths == pytest.approx(list(thrust[t]), rel=1e-12)
    reference = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m.pose for m in got[T.REFERENCE_ACTIVE].values()}
    sphere, end = got[T.MARKERS][stamps[-1]].markers[-1], stamps[-1]
    # the thesis' laws hold altitude only: the sphere is at the reference altitude, over the body
    assert sphere.type == 2 and sphere.pose.position.z == reference[end].position.z
    assert (sphere.pose.position.x, sphere.pose.position.y) == (state[end].position.x, state[end].position.y)


def test_metrics_from_bag_equal_live_metrics(run):
    sc, result, run_dir = run
    trace, asm = read_trace(run_dir)
    m = compute_metrics(
        trace,
        criterion_altitude=sc.criterion_altitude,
        criterion_angle_deg=sc.criterion_angle_deg,
        fraction=sc.criterion_fraction,
        fault_time=asm.first_fault_ns * 1e-9,
    )
    for key in ("final_error", "overshoot", "rms_error", "peak_error_after_fault"):
        for ch in CH:
            assert m[key][ch] == pytest.approx(result[key][ch], abs=1e-9), (key, ch)
    assert m["settling_time"] == result["settling_time"]
    # ... and both equal the offline engine's.
    offline, _ = run_offline(sc)
    for ch in CH:
        assert m["final_error"][ch] == pytest.approx(offline["final_error"][ch], abs=1e-9)


def test_the_per_step_messages_read_from_their_bytes_equal_the_deserialized_ones(run):
    """read_trace reads the per-step topics straight from their CDR bytes (quadftc_ros/cdr.py);
    deserializing every message instead gives the same trace, every column bit for bit."""
    _, _, run_dir = run
    fast, asm = read_trace(run_dir)
    full, asm_full = read_trace(run_dir, fast=False)
    assert fast.names == full.names and len(fast) == len(full) > 10_000
    for name in fast.names:
        same = [a == b or (a != a and b != b) for a, b in zip(fast[name], full[name])]
        assert all(same), (name, same.index(False))
    assert asm.counts == asm_full.counts and asm.timeline == asm_full.timeline


def test_figures_plot_the_trial_data(run):
    sc, result, run_dir = run
    trace, _ = read_trace(run_dir)
    s = series(trace)
    assert len(s["t"]) > 1000 and s["t"][0] == 0.0 and s["t"][-1] == pytest.approx(12.0, abs=0.01)
    assert s["z"][0] == 0.0 and s["z_ref"][0] == pytest.approx(1.0)
    assert s["z_error"][-1] == pytest.approx(result["final_error"]["z"], abs=1e-3)
    assert min(s["pitch_error_deg"]) == pytest.approx(-20.0, abs=0.1)  # 10 - 30 deg at the start
    assert min(s["f3"][-10:]) > 0
    assert os.path.getsize(run_dir / "altitude.png") > 20_000


def test_report_overlays_bags_and_run_folders(run, tmp_path):
    _, result, run_dir = run
    metrics, figs = report([run_dir, run_dir / "bag"], tmp_path / "rep")
    assert len(metrics) == 2
    assert metrics[0]["final_error"]["z"] == pytest.approx(result["final_error"]["z"], abs=1e-9)
    assert all(Path(p).stat().st_size > 20_000 for p in figs.values())
    cli = subprocess.run(
        [sys.executable, "-m", "quadftc_ros.cli", "report", str(run_dir), "--json", "--out", str(tmp_path / "cli")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert cli.returncode == 0, cli.stderr
    assert json.loads(cli.stdout)[0]["steps"] == 12000


def _to_rosbags(msg, ts):
    """An rclpy message as the typestore's message object (what a generic rosbag2 writer serializes)."""
    import numpy as np

    mod, _, name = type(msg).__module__.partition(".msg")
    cls = ts.types[f"{mod}/msg/{type(msg).__name__}"]
    kwargs = {}
    for field, typ in msg.get_fields_and_field_types().items():
        v = getattr(msg, field)
        if hasattr(v, "get_fields_and_field_types"):
            kwargs[field] = _to_rosbags(v, ts)
        elif "double" in typ and ("[" in typ or "sequence" in typ):
            kwargs[field] = np.array(v, dtype=np.float64)
        elif "string" in typ and ("[" in typ or "sequence" in typ):
            kwargs[field] = list(v)
        else:
            kwargs[field] = v
    return cls(**kwargs)


def _write_foreign_bag(path, drop=None, storage="mcap"):
    """A bag made the way `ros2 bag record` makes one: plain rosbag2, documented topics, no
    trial status or schedule, wall-clock receive times."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import Float64

    from quadftc_ros.core.control.step import ControlStep
    from quadftc_ros.core.sim.engine import build_plant, scenario_controller
    from quadftc_ros.core.vehicle.state import VehicleState
    from quadftc_ros.nodes.conversions import odometry_from_state, pose_from_reference, rotor_message, wrench_message

    sc = load_scenario("ch4_fault_free", {"duration": 2.0})
    geo = sc.vehicle.geometry
    sp, step = build_plant(sc), ControlStep(scenario_controller(sc), geo)
    ts = get_typestore(Stores.ROS2_JAZZY)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    topics = {
        T.ODOM: "nav_msgs/msg/Odometry",
        T.CONTROL: "geometry_msgs/msg/WrenchStamped",
        T.REFERENCE_ACTIVE: "geometry_msgs/msg/PoseStamped",
        T.ROTOR_THRUST: "sensor_msgs/msg/JointState",
        T.LYAPUNOV: "std_msgs/msg/Float64",
    }
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, ty, typestore=ts) for t, ty in topics.items() if t != drop}
        wall = time.time_ns()
        for k in range(sc.steps + 1):
            t_ns = sp.t_ns
            s = sp.state
            ref = sc.reference(t_ns * 1e-9)
            out, alloc = step(t_ns * 1e-9, VehicleState.measure(t_ns * 1e-9, s), ref)
            msgs = {
                T.ODOM: odometry_from_state(t_ns, s),
                T.ROTOR_THRUST: rotor_message(t_ns, sp.last_thrust, geo.names),
                T.CONTROL: wrench_message(t_ns, geo.wrench(out.u)),
                T.REFERENCE_ACTIVE: pose_from_reference(t_ns, ref),
                T.LYAPUNOV: Float64(data=out.lyapunov),
            }
            for topic in topics:
                if topic in conns:
                    w.write(conns[topic], wall + t_ns, ts.serialize_cdr(_to_rosbags(msgs[topic], ts), topics[topic]))
            if k < sc.steps:
                sp.advance(alloc.thrust)
    return sc


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_report_accepts_a_plain_rosbag2_bag(tmp_path, storage):
    sc = _write_foreign_bag(tmp_path / "rec", storage=storage)
    label, m, _ = analyse(tmp_path / "rec")
    offline, _ = run_offline(sc)
    assert m["steps"] == 2000
    for ch in CH:
        assert m["final_error"][ch] == pytest.approx(offline["final_error"][ch], abs=1e-9)


def test_bag_missing_a_topic_is_named(tmp_path):
    _write_foreign_bag(tmp_path / "rec", drop=T.CONTROL)
    with pytest.raises(BagError, match="missing topic.*/quadftc/control"):
        analyse(tmp_path / "rec")
    cli = subprocess.run(
        [sys.executable, "-m", "quadftc_ros.cli", "report", str(tmp_path / "rec")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert cli.returncode == 2
    assert "missing topic(s) needed for metrics: /quadftc/control" in cli.stderr
    assert "Traceback" not in cli.stderr


def test_sigint_halfway_leaves_a_readable_bag(tmp_path, launch_node, probe):
    """Interrupt a 20 s trial halfway (sim time): the bag closes and holds the first half."""
    from diagnostic_msgs.msg import DiagnosticArray

    from quadftc_ros.nodes.graph import node_parameters, write_params_file, write_resolved_scenario
    from quadftc_ros.nodes.qos import RELIABLE

    sc = load_scenario("ch4_fault_free", {"duration": 20.0})
    resolved = write_resolved_scenario(sc, tmp_path / "scenario.yaml")
    params = node_parameters(sc, resolved, tmp_path / "bag", tmp_path / "metrics.json")
    pf = write_params_file(params, tmp_path / "params.yaml")
    through = [-1]  # the recorder's 1 Hz status: every per-step topic is in the bag up to this step

    def on_diag(msg):
        for st in msg.status:
            if st.name == "quadftc: recorder":
                through.extend(int(kv.value) for kv in st.values if kv.key == "recorded_through_ns")

    probe.node.create_subscription(DiagnosticArray, T.DIAGNOSTICS, on_diag, RELIABLE)
    recorder, *_ = [launch_node(n, pf) for n in ("recorder", "fault_injector", "controller", "plant")]
    # Interrupt the recorder of the running trial, as a user's Ctrl-C would, once it says every
    # per-step topic is in the bag up to 10 s of sim time. (Not the plant or the controller first:
    # a process that exits drops the samples its writers still hold, and under load the recorder
    # is seconds behind on the controller's topics.)
    assert probe.spin_until(lambda: through[-1] >= 10_000_000_000, 90), through[-5:]
    os.killpg(recorder.pid, signal.SIGINT)
    recorder.wait(30)
    assert recorder.returncode == 130  # stopped before the trial ended: not a trial's recording
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    m = json.loads((tmp_path / "metrics.json").read_text())  # and the metrics file says so
    assert m["interrupted"] is True and "final_error" not in m
    counts, _ = topic_counts(tmp_path / "bag")
    n = counts[T.ODOM]
    assert 10000 <= n < 20001  # the first half, not the whole trial
    trace, _ = read_trace(tmp_path / "bag")
    assert trace["t"][0] == 0.0
    assert trace["t"][-1] >= 10.0
    assert list(trace["t"][:3]) == [0.0, 0.001, 0.002]
    assert m["last_step"] == len(trace) - 1 and m["last_time"] == trace["t"][-1]


def test_report_on_a_corrupted_bag_says_it_is_damaged(run, tmp_path):
    import shutil

    bag = tmp_path / "bag"
    shutil.copytree(Path(run[2]) / "bag", bag)
    (mcap,) = bag.glob("*.mcap")
    data = bytearray(mcap.read_bytes())
    for i in range(len(data) // 3, len(data) // 3 + 4000):
        data[i] = 0xFF  # a corrupted chunk
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match="damaged|cannot open"):
        read_trace(bag)
    cli = subprocess.run(
        [sys.executable, "-m", "quadftc_ros.cli", "report", str(bag), "--out", str(tmp_path / "rep")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert cli.returncode == 2 and "Traceback" not in cli.stderr and "damaged" in cli.stderr, cli.stderr


def test_a_bag_with_zeroed_bytes_is_damaged_by_its_checksums_not_read_as_normal(run, tmp_path):
    """4 KiB zeroed inside the MCAP still parse (zeros are valid CDR, and rosbags writes MCAP
    without CRCs), so the recorder's SHA256SUMS is what tells: report refuses the bag, naming the
    file; the intact bag passes sha256sum -c."""
    import shutil

    bag = tmp_path / "bag"
    shutil.copytree(Path(run[2]) / "bag", bag)
    names = sorted(line.split("  ")[1] for line in (bag / "SHA256SUMS").read_text().splitlines())
    assert names == sorted(f.name for f in bag.iterdir() if f.name != "SHA256SUMS")
    if shutil.which("sha256sum"):
        assert subprocess.run(["sha256sum", "-c", "--quiet", "SHA256SUMS"], cwd=bag).returncode == 0
    (mcap,) = bag.glob("*.mcap")
    data = bytearray(mcap.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 4096] = bytes(4096)
    mcap.write_bytes(bytes(data))
    cli = subprocess.run(
        [sys.executable, "-m", "quadftc_ros.cli", "report", str(bag), "--out", str(tmp_path / "rep")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert cli.returncode == 2 and "damaged" in cli.stderr and mcap.name in cli.stderr, cli.stderr


def test_lyapunov_values_carry_their_control_steps_stamp(run):
    """Stamped, so a bag's rows align by stamp and not by arrival: one V per control step, at it."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    stamps = {T.CONTROL: [], T.LYAPUNOV: []}
    with Reader(Path(run[2]) / "bag") as r:
        conns = [c for c in r.connections if c.topic in stamps]
        assert {c.topic: c.msgtype for c in conns}[T.LYAPUNOV] == "sensor_msgs/msg/JointState"
        for c, _, raw in r.messages(connections=conns):
            m = ts.deserialize_cdr(raw, c.msgtype)
            stamps[c.topic].append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
            if c.topic == T.LYAPUNOV:
                assert list(m.name) == ["V"] and len(m.position) == 1
    assert sorted(stamps[T.LYAPUNOV]) == sorted(stamps[T.CONTROL]) and len(stamps[T.CONTROL]) == 12001


@pytest.mark.parametrize(
    "name",
    [
        "flight_quad_x_noisy_rotor1_loss50",  # a sensor model: ground truth and measurement
        "ch5_adaptive_loss50",  # the adaptive estimates, every step
        "ch6_battery_low_compensated",  # the Qball: battery, PWM, equivalent effectiveness
        "flight_quad_x_wind5_gusts_rotor1_failure",  # wind, saturation
    ],
)
def test_a_composed_recorder_s_trace_is_the_one_its_bag_reads_back(name, tmp_path):
    """Composed, the run folder's figures come from the trace the recorder assembled from the bytes
    it wrote into the bag (keep_trace), not from reading the bag back: the two are the same trace,
    bit for bit, column by column."""
    sc = load_scenario(name, {"duration": 3.0})
    traces = []
    _, run_dir = run_ros_trial(sc, composed=True, out=tmp_path, traces=traces)
    (kept,) = traces
    back, _ = read_trace(run_dir / "bag")
    assert len(back) == sc.steps + 1 and set(kept.columns) == set(back.columns)
    for column, values in back.columns.items():
        assert json.dumps(list(kept[column])) == json.dumps(list(values)), column
    assert (run_dir / "rotor_thrust.png").is_file()
