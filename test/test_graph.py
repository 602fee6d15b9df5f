"""Whole-graph tests: real nodes in separate processes over real DDS."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from quadftc_ros.core.scenario import load_scenario  # noqa: E402
from quadftc_ros.core.sim.engine import run_offline  # noqa: E402
from quadftc_ros.nodes.graph import run_ros_trial, write_params_file  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
CHANNELS = ("z", "roll", "pitch", "yaw")


def assert_agree(a, b, tol=1e-9):
    for ch in CHANNELS:
        assert a["final_error"][ch] == pytest.approx(b["final_error"][ch], abs=tol), ch
    assert a["meets_5pct"] == b["meets_5pct"]
    assert a["steps"] == b["steps"]
    assert a["diverged"] == b["diverged"]


def test_lockstep_processes_agree_with_offline_fixed_gain(tmp_path):
    # The rotor fault at 10 s falls inside the 11 s run.
    sc = load_scenario("ch4_rotor_2_loss50", {"duration": 11.0})
    offline, _ = run_offline(sc)
    ros, run_dir = run_ros_trial(sc, composed=False, out=tmp_path, record=True)
    assert_agree(ros, offline)
    assert ros["peak_error_after_fault"]["roll"] == pytest.approx(offline["peak_error_after_fault"]["roll"], abs=1e-9)
    assert ros["settings"]["engine"] == "ros"
    assert (run_dir / "bag" / "metadata.yaml").is_file()


def test_a_run_cut_short_before_its_fault_runs_on_the_graph_as_offline():
    """--duration shorter than the first event: the offline engine takes it, so must the graph
    (its nodes load the run's scenario.yaml, which used to keep the event after the end and be
    refused: "recorder exited with code 2")."""
    sc = load_scenario("ch4_rotor_1_loss50", {"duration": 3.0})
    offline, _ = run_offline(sc)
    ros, _ = run_ros_trial(sc, composed=True)
    assert_agree(ros, offline)
    assert ros["settings"]["events"] == offline["settings"]["events"] == []  # the 10 s event is past the end


def test_lockstep_composed_agrees_with_offline_adaptive():
    # 80% loss of every channel at 5 s; the adaptive law at its 5 kHz step.
    sc = load_scenario("ch5_adaptive_loss80", {"duration": 5.5})
    offline, _ = run_offline(sc)
    ros, _ = run_ros_trial(sc, composed=True)
    assert_agree(ros, offline)
    assert ros["final_estimates"] == pytest.approx(offline["final_estimates"], abs=1e-9)
    assert ros["settings"]["engine"] == "ros-composed"


@pytest.mark.parametrize(
    "name,composed",
    [("frame_quad_x_fault_free", True), ("frame_custom_fault_free", True), ("frame_hexa_x_fault_free", False)],
)
def test_other_geometries_fly_and_agree_with_offline(name, composed, tmp_path):
    """quad_x, hexa_x and a custom frame: the plant integrates, the controller allocates, from the
    same geometry parameters; the 4-process run also records its 6 rotors in the bag."""
    sc = load_scenario(name, {"duration": 3.0})
    offline, _ = run_offline(sc)
    ros, run_dir = run_ros_trial(sc, composed=composed, out=None if composed else tmp_path, record=not composed)
    assert_agree(ros, offline)
    assert ros["settings"]["geometry"] == sc.vehicle.geometry.name
    if not composed:
        from quadftc_ros.analysis.bagio import read_trace

        trace, _ = read_trace(run_dir)
        assert trace.n_rotors == 6 and len(trace["f6"]) == sc.steps + 1


@pytest.mark.parametrize(
    "name,duration,composed",
    [
        ("flight_quad_x_rotor1_loss50", 6.0, True),
        ("flight_hexa_ppnnpn_rotor1_failure", 6.0, True),  # annunciated: the allocator is told at 5 s
        ("flight_quad_x_adaptive_channel_loss50", 6.0, True),
        ("flight_hexa_ppnnpn_rotor5_failure", 7.0, True),  # yaw given up for roll and pitch, turning
        # (the spin recovery through the graph: test_rotor_health_from_outside_engages_the_recovery_...)
        ("flight_quad_x_rotor1_loss70_land", 12.0, False),  # the failsafe lands on the floor and disarms
        ("flight_square_rotor2_loss60", 11.0, True),
        ("flight_hexa_ppnnpn_rotor1_failure_descend", 9.0, True),  # the controller's failsafe, same step
        # the fault kinds beyond a loss: the stuck rotor's latched thrust (annunciated: the controller
        # takes the thrust it last commanded off the others'), the float's seeded draws, the ramp and
        # the intermittent switches, step for step
        ("flight_quad_x_rotor1_stuck_annunciated", 7.0, False),
        ("flight_hexa_ppnnpn_rotor1_float", 6.5, True),
        ("flight_quad_x_rotor1_degradation50", 7.0, True),
        ("flight_hexa_ppnnpn_rotor1_intermittent_failure", 7.0, True),
    ],
)
def test_flight_scenarios_agree_with_offline(name, duration, composed, tmp_path):
    """Position control, rotor limits, motor lag and the allocator through the node graph: the
    square passes two waypoints and its fault (at 10 s) inside the 11 s run."""
    sc = load_scenario(name, {"duration": duration})
    offline, _ = run_offline(sc)
    ros, _ = run_ros_trial(sc, composed=composed, out=None if composed else tmp_path, record=not composed)
    assert_agree(ros, offline)
    for k in ("final_error_m", "peak_error_after_fault_m", "peak_tilt_deg"):
        assert ros["position"][k] == pytest.approx(offline["position"][k], abs=1e-9), k
    for mode in ("failsafe", "recovery"):  # engagements: when, why, how (the controller's /quadftc/controller_mode)
        assert ros.get(mode) == offline.get(mode), mode
    assert (ros["touchdown"] is None) == (offline["touchdown"] is None)
    for k in ("t", "vertical_speed", "horizontal_speed", "slide_m"):
        if offline["touchdown"] is not None:
            assert ros["touchdown"][k] == pytest.approx(offline["touchdown"][k], abs=1e-9), k


def test_wind_and_gusts_act_alike_in_both_engines_and_the_bag_keeps_the_air(tmp_path):
    """The plant node's wind and seeded Dryden gusts are the offline plant's, draw for draw, and
    /quadftc/wind in the bag is the air's velocity of every step."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from quadftc_ros.analysis.bagio import find_bag
    from quadftc_ros.core.vehicle.disturbance import Air

    sc = load_scenario("flight_quad_x_wind5_gusts", {"duration": 3.0})
    offline, _ = run_offline(sc)
    ros, run_dir = run_ros_trial(sc, composed=False, out=tmp_path, record=True)
    assert_agree(ros, offline)
    for k in ("final_error_m", "peak_error_after_fault_m", "peak_tilt_deg"):
        assert ros["position"][k] == pytest.approx(offline["position"][k], abs=1e-9), k
    air, expected = Air(sc.disturbance, sc.dt_ns * 1e-9), []
    for _ in range(sc.steps + 1):
        expected.append(air.velocity)
        air.advance()
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(find_bag(run_dir)) as reader:
        conns = [c for c in reader.connections if c.topic == "/quadftc/wind"]
        got = []
        for conn, _, raw in reader.messages(connections=conns):
            m = store.deserialize_cdr(raw, conn.msgtype)
            got.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, (m.vector.x, m.vector.y, m.vector.z)))
    assert [t for t, _ in got] == [k * sc.dt_ns for k in range(sc.steps + 1)]
    assert [v for _, v in got] == expected


def test_noise_and_sensor_faults_reach_the_controller_alike_in_both_engines_and_the_bag_keeps_the_truth(tmp_path):
    """A seeded IMU and pose source (white noise and bias walks) fused by the complementary
    filter, with a bias, a dropout and a drift during a rotor loss: the controller node sees the
    same noisy /quadftc/odom the offline controller does (the plain sensor's path is the detector
    test's below), and the recorder computes the metrics from /quadftc/ground_truth."""
    from quadftc_ros.analysis.bagio import read_trace

    sensor = {"seed": 3, "position_noise": 0.005, "velocity_noise": 0.01, "attitude_noise_deg": 0.1}
    sensor.update(rates_noise_dps=0.5, position_walk=0.001, rates_walk_dps=0.05)
    sensor.update(estimator="complementary", accel_noise=0.05, accel_walk=0.01)
    events = [
        {"time": 5.0, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5},
        {"time": 5.5, "type": "sensor_bias", "channels": ["x"], "value": 0.05},
        {"time": 5.8, "type": "sensor_dropout", "channels": ["vz", "p"], "duration": 0.1},
        {"time": 6.0, "type": "sensor_drift", "channels": ["yaw"], "rate": 0.01},
    ]
    sc = load_scenario("flight_quad_x_rotor1_loss50", {"duration": 6.5, "sensor": sensor, "events": events})
    offline, otrace = run_offline(sc)
    ros, run_dir = run_ros_trial(sc, composed=False, out=tmp_path, record=True)
    assert_agree(ros, offline)
    for k in ("final_error_m", "peak_error_after_fault_m", "peak_tilt_deg"):
        assert ros["position"][k] == pytest.approx(offline["position"][k], abs=1e-9), k
    trace, _ = read_trace(run_dir)
    assert max(abs(a - b) for a, b in zip(trace["x"], otrace["x"])) < 1e-12  # the true x, not the measured one


@pytest.mark.parametrize("fault", ["loss", "stuck"])
def test_the_detector_node_and_the_active_controller_agree_with_the_offline_engine(tmp_path, fault):
    """A silent 50% loss on the noisy quad_x (or rotor 1 stuck at 3.5 s: first read as a loss of
    rotor 2, the verdict then moved to rotor 1 and reported stuck, the allocator taking its
    estimated thrust off), the controller taking its own detector's beliefs (fault_source:
    detector) and the fault_detector node watching: the node's detections are the offline
    engine's to the last bit, and so is the flight."""
    sc = load_scenario("flight_quad_x_noisy_rotor1_loss50", {"duration": 6.0})
    ctrl = dict(sc.raw["controller"], fault_source="detector")
    over = {"duration": 6.0, "controller": ctrl, "detector": {}}
    if fault == "stuck":
        over["events"] = [{"time": 3.5, "type": "rotor_stuck", "rotors": [1]}]
    sc = load_scenario("flight_quad_x_noisy_rotor1_loss50", over)
    offline, _ = run_offline(sc)
    ros, run_dir = run_ros_trial(sc, composed=False, out=tmp_path, record=True)
    assert_agree(ros, offline)
    assert ros["position"] == offline["position"]
    dets = ros["detection"]["detections"]
    assert dets == offline["detection"]["detections"]
    log = (run_dir / "controller.log").read_text()
    if fault == "loss":
        assert dets[0]["rotor"] == 1 and "fault detected: rotor 1 (loss" in log
    else:
        assert [(d["rotor"], d["kind"]) for d in dets] == [(2, "loss"), (1, "loss"), (1, "stuck")]
        assert "fault detected: rotor 1 (stuck" in log


def test_rotor_health_from_outside_engages_the_recovery_as_an_annunciated_failure_does(tmp_path, launch_node, probe):
    """A silent failure of rotor 1 at 5 s, and an outside FDI's /quadftc/rotor_health report
    stamped 5 s that rotor 1 is gone (sent before the trial starts): the controller's allocator and
    spin recovery take it at that step, so the flight is the offline annunciated one (to the 1e-9
    every flight scenario agrees to).
    A malformed report is refused with its reason and changes nothing."""
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import JointState

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.graph import node_parameters, write_resolved_scenario
    from quadftc_ros.nodes.qos import RELIABLE

    annunciated = load_scenario("flight_quad_x_rotor1_failure", {"duration": 7.0})
    silent = [{"time": 5.0, "type": "rotor_failure", "rotors": [1], "annunciated": False}]
    sc = load_scenario("flight_quad_x_rotor1_failure", {"duration": 7.0, "events": silent})
    resolved = tmp_path / "scenario.yaml"
    write_resolved_scenario(sc, resolved)
    params = node_parameters(sc, resolved, tmp_path / "bag", tmp_path / "metrics.json")
    params_file = write_params_file(params, tmp_path / "params.yaml")
    pub = probe.node.create_publisher(JointState, T.ROTOR_HEALTH, RELIABLE)
    recorder = launch_node("recorder", params_file)
    for node in ("fault_injector", "controller"):
        launch_node(node, params_file)
    assert probe.spin_until(lambda: pub.get_subscription_count() >= 2, 30)  # the controller and the recorder
    pub.publish(JointState(name=["rotor_9"], position=[0.0]))  # refused: no such rotor
    pub.publish(JointState(name=["rotor_1"], position=[1.5]))  # refused: not an effectiveness
    pub.publish(JointState(header=_stamped(Time(sec=5)), name=["rotor_1"], position=[0.0]))
    probe.spin_until(lambda: False, 1.0)  # (the reports reach the controller before the plant starts)
    launch_node("plant", params_file)
    assert probe.spin_until(lambda: recorder.poll() is not None, 120) and recorder.returncode == 0
    ros = json.loads((tmp_path / "metrics.json").read_text())
    offline, _ = run_offline(annunciated)
    assert_agree(ros, offline)
    assert ros["position"]["final_error_m"] == pytest.approx(offline["position"]["final_error_m"], abs=1e-9)
    log = (tmp_path / "controller.log").read_text()
    assert "refused rotor health: rotor health: unknown rotor 'rotor_9'" in log
    assert "rotor_1 must be an effectiveness in [0, 1], got 1.5" in log
    assert "rotor health in force from t=5.000 s: [0.0, 1.0, 1.0, 1.0]" in log
    assert "recovery 'spin' since t=5.000 s" in log
    assert ros["recovery"] == offline["recovery"] and ros["recovery"]["engaged_at"] == 5.0


def _stamped(stamp):
    from std_msgs.msg import Header

    return Header(stamp=stamp)


def test_leaving_the_position_box_ends_both_engines_on_the_same_step(tmp_path):
    """quad_x with rotor 1 failed (annunciated) and no spin recovery: the allocator keeps thrust,
    roll and pitch on the remaining rotors, nothing steers the spinning body and it drifts away;
    the plant (the judge, in both engines) stops the trial when it is 50 m from its setpoint."""
    failed = [{"time": 5.0, "type": "rotor_failure", "rotors": [1], "annunciated": True}]
    # 500 Hz: fewer steps; the box is what is tested
    sc = load_scenario("flight_quad_x_rotor1_loss50", {"events": failed, "control_rate": 500.0})
    offline, _ = run_offline(sc)
    ros, _ = run_ros_trial(sc, composed=True)
    assert offline["divergence_reason"] == ros["divergence_reason"] == "position error beyond 50 m"
    assert_agree(ros, offline)


def test_controller_refuses_a_plant_with_another_rotor_count(tmp_path, launch_node, probe):
    """A hexarotor plant with a quadrotor controller: the controller says why, on /diagnostics and
    in its log, and sends no command."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from nav_msgs.msg import Odometry

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.graph import node_parameters
    from quadftc_ros.nodes.qos import RELIABLE

    sc = load_scenario("frame_hexa_x_fault_free", {"duration": 1.0})
    params = node_parameters(sc, sc.source)
    params["controller"].update(
        {"vehicle.geometry": "thesis_plus", "actuators.time_constant": [0.0], "min_recorders": 0}
    )
    params["plant"].update({"min_recorders": 0, "start_timeout": 60.0})
    errors, stamps = [], []
    probe.node.create_subscription(
        DiagnosticArray,
        T.DIAGNOSTICS,
        lambda m: errors.extend(s.message for s in m.status if s.level == DiagnosticStatus.ERROR),
        RELIABLE,
    )
    probe.node.create_subscription(Odometry, T.ODOM, lambda m: stamps.append(m.header.stamp.nanosec), RELIABLE)
    pf = write_params_file({k: params[k] for k in ("plant", "controller", "fault_injector")}, tmp_path / "p.yaml")
    for node in ("fault_injector", "controller", "plant"):
        launch_node(node, pf)
    said = "the plant has 6 rotors, this controller's geometry 'thesis_plus' has 4"
    assert probe.spin_until(lambda: any(said in e for e in errors), 60), (tmp_path / "controller.log").read_text()
    assert "no commands sent" in (tmp_path / "controller.log").read_text()
    assert probe.spin_until(lambda: stamps, 10) and set(stamps) == {0}  # the plant never took a step


def test_fault_command_topic_changes_effectiveness_and_response(tmp_path, launch_node, probe):
    """No scenario faults: a rotor fault published on the command topic must reach the plant."""
    from std_msgs.msg import Float64MultiArray, String

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.graph import node_parameters, write_resolved_scenario
    from quadftc_ros.nodes.qos import EVERY_COMMAND, LATCHED, RELIABLE

    sc = load_scenario("ch4_fault_free", {"duration": 5.0})
    resolved = tmp_path / "scenario.yaml"
    write_resolved_scenario(sc, resolved)
    params = node_parameters(sc, resolved, tmp_path / "bag", tmp_path / "metrics.json")
    params_file = write_params_file(params, tmp_path / "params.yaml")
    results, eff = [], []
    answers = probe.node.create_subscription(
        String, T.FAULT_RESULT, lambda m: results.append(json.loads(m.data)), EVERY_COMMAND
    )
    probe.node.create_subscription(Float64MultiArray, T.EFFECTIVENESS, lambda m: eff.append(list(m.data)), LATCHED)
    pub = probe.node.create_publisher(String, T.FAULT_COMMAND, EVERY_COMMAND)
    recorder = launch_node("recorder", params_file)
    for node in ("fault_injector", "controller"):
        launch_node(node, params_file)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and answers.get_publisher_count() > 0, 30)
    pub.publish(String(data="{type: rotor_loss, rotors: [1, 2, 3, 4], effectiveness: 0.5, time: 2.0}"))
    pub.publish(String(data='{"type": "rotor_loss", "rotors": [9], "effectiveness": 0.5}'))
    assert probe.spin_until(lambda: len(results) >= 2, 10)
    assert results[0]["accepted"] is True
    assert results[1]["accepted"] is False and "1..4" in results[1]["reason"]
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    # Set before the plant exists: in lockstep a 5 s trial can end before a loaded machine's probe
    # finds the controller's services, and a change after the end belongs to no trial.
    client = AsyncParameterClient(probe.node, "/controller")
    assert client.wait_for_services(30)

    # /parameter_events keeps no history for late joiners: the change is made once the graph shows the
    # recorder listening there and the controller publishing (the probe's view of the same discovery
    # the two of them match on)
    def listening():
        subs = probe.node.get_subscriptions_info_by_topic("/parameter_events")
        pubs = probe.node.get_publishers_info_by_topic("/parameter_events")
        return any(i.node_name == "recorder" for i in subs) and any(i.node_name == "controller" for i in pubs)

    assert probe.spin_until(listening, 30)
    # ... and made again until the recorder says on /diagnostics that it heard it (the graph the probe
    # sees is not the match the recorder makes: a change made before that match is lost to it)
    from diagnostic_msgs.msg import DiagnosticArray

    heard = []

    def on_diagnostics(msg):
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.message == "parameter change recorded" and values.get("name") == "state_timeout":
                heard.append(values)

    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, RELIABLE)
    for _ in range(10):
        done = client.set_parameters([Parameter("state_timeout", value=2.5)])
        assert probe.spin_until(done.done, 30) and done.result().results[0].successful
        if probe.spin_until(lambda: heard, 3):
            break
    assert heard and heard[0]["node"] == "/controller" and heard[0]["value"] == "2.5"
    launch_node("plant", params_file)  # the plant, which applies the faults, publishes the true effectiveness
    # Latched, depth 1: a probe that discovers the plant after sim t=2 s (a loaded machine) sees only the
    # faulted value, so the order is what must hold: healthy, then half, never back.
    assert probe.spin_until(lambda: eff, 30) and eff[0] in ([1.0] * 4, [0.5] * 4)
    assert probe.spin_until(lambda: recorder.poll() is not None, 120)
    assert recorder.returncode == 0
    assert probe.spin_until(lambda: eff[-1] == [0.5] * 4, 5)
    assert eff == sorted(eff, reverse=True) and {tuple(e) for e in eff} <= {(1.0,) * 4, (0.5,) * 4}
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    # what ran, beside the scenario's settings (no events there): the command at its applied step,
    # the live parameter change, the sim time run
    ran = metrics["ran"]
    assert metrics["settings"]["events"] == [] and ran["duration"] == 5.0 and ran["partial"] is None
    assert [(e["t"], e["rotor_effectiveness"]) for e in ran["fault_timeline"]] == [(0.0, [1.0] * 4), (2.0, [0.5] * 4)]
    # made before step 0, so recorded at sim time 0
    assert {"node": "/controller", "name": "state_timeout", "value": 2.5, "sim_time": 0.0} in ran["parameter_changes"]
    assert metrics["diverged"] is False and metrics["steps"] == 5000
    # All four rotors at 50% from 2 s: e_ss = g (1/b - 1) / (1 + ka kb) with ka=5, kb=30.
    assert metrics["final_error"]["z"] == pytest.approx(9.81 / 151, rel=0.01)
    assert metrics["peak_error_after_fault"]["z"] is not None


@pytest.mark.skipif(
    not any(
        os.access(os.path.join(p, "colcon"), os.X_OK)
        for p in [os.path.dirname(sys.executable), *os.environ.get("PATH", "").split(os.pathsep)]
    ),
    reason="colcon not installed",
)
def test_colcon_build_puts_executables_where_ros2_run_looks(tmp_path):
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ws = tmp_path / "ws"
    (ws / "src").mkdir(parents=True)
    os.symlink(repo, ws / "src" / "quadftc_ros")
    colcon = os.path.join(os.path.dirname(sys.executable), "colcon")
    if not os.access(colcon, os.X_OK):
        colcon = "colcon"
    env = dict(os.environ, COLCON_HOME=str(tmp_path / "colcon_home"))
    r = subprocess.run(
        [colcon, "build", "--base-paths", "src", "--build-base", "build", "--install-base", "install"],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    lib = ws / "install" / "quadftc_ros" / "lib" / "quadftc_ros"
    for exe in ("plant", "controller", "fault_injector", "recorder", "qball_mapper", "composed", "viewer", "quadftc"):
        assert os.access(lib / exe, os.X_OK), exe
    share = ws / "install" / "quadftc_ros" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "quadftc_ros").is_file()
    assert (share / "quadftc_ros" / "package.xml").is_file()
    assert (share / "quadftc_ros" / "config" / "scenarios" / "ch4_fault_free.yaml").is_file()
    assert (share / "quadftc_ros" / "launch" / "trial.launch.py").is_file()
    # The installed entry point runs and refuses a bad parameter with its reason.
    r = subprocess.run(
        [str(lib / "controller"), "--ros-args", "-p", "state_timeout:=-1.0"], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2
    assert "state_timeout" in r.stderr and "Traceback" not in r.stderr


def test_qball_mapper_in_the_loop_agrees_with_offline():
    """Ch. 6 through plant (PWM + battery), controller and qball_mapper as separate processes."""
    sc = load_scenario("ch6_battery_low", {"duration": 4.0})
    offline, _ = run_offline(sc)
    ros, run_dir = run_ros_trial(sc, out=None)
    assert_agree(ros, offline)
    assert ros["altitude_step"]["peak"] == pytest.approx(offline["altitude_step"]["peak"], abs=1e-9)


def test_a_diverging_trial_stops_at_the_same_step_in_both_engines():
    # 80% loss of rotors 1 & 4 at 10 s: roll passes 90 deg at 10.478 s.
    sc = load_scenario("ch4_rotors_14_loss80", {"duration": 11.0})
    offline, _ = run_offline(sc)
    ros, _ = run_ros_trial(sc, composed=True)
    assert offline["diverged"] and ros["diverged"]
    assert ros["divergence_reason"] == offline["divergence_reason"] == "attitude beyond 90 deg"
    assert ros["final_time"] == offline["final_time"]
    assert_agree(ros, offline)


def test_a_recorder_that_joins_late_says_the_recording_is_partial(tmp_path, launch_node, probe):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Int64, String

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.graph import node_parameters, write_resolved_scenario
    from quadftc_ros.nodes.qos import LATCHED, LATCHED_MANY, RELIABLE

    sc = load_scenario("ch4_fault_free", {"duration": 20.0})
    resolved = write_resolved_scenario(sc, tmp_path / "scenario.yaml")
    params = node_parameters(sc, resolved, tmp_path / "bag", tmp_path / "metrics.json")
    # The probe stands in for a first recorder and paces the lockstep plant by sim time, whatever
    # the machine's speed: it reports progress up to 2 s (the plant then holds, recorder_window
    # steps on), and all along once the late recorder has announced itself.
    params["plant"]["min_recorders"], params["plant"]["recorder_window"] = 1, 200
    params["controller"]["min_recorders"] = 0
    pf = write_params_file(params, tmp_path / "params.yaml")
    node, ready = probe.node, []
    progress = node.create_publisher(Int64, T.RECORDER_PROGRESS, RELIABLE)
    newest, released = [0], [False]

    def on_state(m):
        newest[0] = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        if newest[0] < 2_000_000_000 or released[0]:
            progress.publish(Int64(data=newest[0]))

    node.create_subscription(Odometry, T.ODOM, on_state, RELIABLE)
    node.create_subscription(JointState, T.ROTOR_THRUST, lambda m: None, RELIABLE)
    node.create_subscription(String, T.TRIAL_STATUS, lambda m: None, LATCHED)
    node.create_subscription(String, T.RECORDER_READY, ready.append, LATCHED_MANY)
    node.create_publisher(String, T.RECORDER_READY, LATCHED).publish(String(data="[]"))
    for name in ("fault_injector", "controller", "plant"):
        launch_node(name, pf)
    assert probe.spin_until(lambda: newest[0] >= 2_000_000_000, 60)  # held about 2.2 s in
    held_at = newest[0]
    recorder = launch_node("recorder", pf)
    assert probe.spin_until(lambda: len(ready) >= 2, 60)  # the recorder hears every per-step topic
    assert newest[0] < 2_300_000_000, newest[0]  # the plant waited for it
    released[0] = True
    progress.publish(Int64(data=newest[0]))
    assert probe.spin_until(lambda: recorder.poll() is not None, 120) and recorder.returncode == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    partial = m["ran"]["partial"]
    assert partial is not None and partial["steps_missing"] >= 1000, m["ran"]
    assert "joined after the trial started" in partial["reason"]
    assert partial["first_step_recorded"] * 1_000_000 >= held_at - 1_000_000  # (after the hold)
    # the first step recorded is the first whose every topic arrived (the subscriptions match one
    # by one): from it to the end
    assert m["ran"]["steps"] == 20000 - partial["first_step_recorded"], (partial, m["ran"]["steps"])
