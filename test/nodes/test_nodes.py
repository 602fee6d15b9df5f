"""Nodes in a private rclpy context: parameters refused by rclpy, fault commands fuzzed."""

import json
import math
import random
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray, String  # noqa: E402

from quadftc_ros import topics as T  # noqa: E402
from quadftc_ros.nodes.qos import EVERY_COMMAND, LATCHED, RELIABLE  # noqa: E402
from quadftc_ros.nodes.runtime import make_executor  # noqa: E402

pytestmark = pytest.mark.ros


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def spin_until(executor, cond, timeout=10.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
    return cond()


def test_controller_gains_validated_and_changed_live(context):
    from quadftc_ros.nodes.controller import ControllerNode

    node = ControllerNode(context=context)
    try:
        bad = [
            ("lyapunov.ka_z", -1.0),
            ("lyapunov.kb_roll", 0.0),
            ("lyapunov.ka_yaw", math.nan),
            ("lyapunov.kb_z", math.inf),
            ("adaptive.gamma_z", 5e6),
        ]
        for name, value in bad:
            (res,) = node.set_parameters([Parameter(name, value=value)])
            assert not res.successful, name
            assert res.reason, name
        assert node.law.gains.ka[0] == 5.0
        (res,) = node.set_parameters([Parameter("lyapunov.ka_z", value=7.5)])
        assert res.successful
        assert node.law.gains.ka[0] == 7.5
        (res,) = node.set_parameters([Parameter("reference_mode", value="position")])
        assert not res.successful and "read-only" in res.reason  # the law is built for its mode
        (res,) = node.set_parameters([Parameter("controller_type", value="adaptive")])
        assert not res.successful  # read-only while running
    finally:
        node.destroy_node()


def test_controller_refuses_an_unknown_reference_mode_at_start(context):
    from quadftc_ros.nodes.controller import ControllerNode

    with pytest.raises(ValueError, match="reference_mode: must be one of thesis, position, topic, got 'joystick'"):
        ControllerNode(context=context, parameter_overrides=[Parameter("reference_mode", value="joystick")])


def test_position_mode_controller_answers_with_limited_commands_and_saturation(context):
    """reference_mode position on a limited quad_x: commands stay within the limits and the
    saturation topic is declared; gains of the outer loop change live."""
    from quadftc_ros.nodes.controller import ControllerNode

    node = ControllerNode(
        context=context,
        parameter_overrides=[
            Parameter("reference_mode", value="position"),
            Parameter("vehicle.geometry", value="quad_x"),
            Parameter("actuators.thrust_limited", value=True),
            Parameter("actuators.thrust_min", value=[0.0]),
            Parameter("actuators.thrust_max", value=[3.75]),
            Parameter("reference.waypoints", value=[0.0, 0.0, 0.0, 2.0, 0.0]),
        ],
    )
    try:
        assert node.pub_sat is not None
        (res,) = node.set_parameters([Parameter("position.kp", value=3.0)])
        assert res.successful and node.law.gains.kp == 3.0
        (res,) = node.set_parameters([Parameter("position.tilt_max_deg", value=95.0)])
        assert not res.successful
        (res,) = node.set_parameters([Parameter("lyapunov.ka_roll", value=9.0)])  # 5 -> 9: within 2x
        assert res.successful and node.law.inner.gains.ka[1] == 9.0
        # a jump beyond live_gain_step (2x) is refused, with the rule (core/control/live_gains.py)
        (res,) = node.set_parameters([Parameter("lyapunov.ka_roll", value=1e6)])
        assert not res.successful and "live_gain_step" in res.reason and node.law.inner.gains.ka[1] == 9.0
    finally:
        node.destroy_node()


def test_out_of_range_range_reason_comes_from_rclpy(context):
    from quadftc_ros.nodes.controller import ControllerNode

    node = ControllerNode(context=context)
    try:
        (res,) = node.set_parameters([Parameter("lyapunov.ka_z", value=-3.0)])
        assert not res.successful
        assert "range" in res.reason.lower() or "lyapunov.ka_z" in res.reason
    finally:
        node.destroy_node()


def test_bad_startup_parameters_refuse_to_start(context):
    from quadftc_ros.nodes.plant import PlantNode

    with pytest.raises(Exception, match="initial.attitude_deg|range"):
        PlantNode(context=context, parameter_overrides=[Parameter("initial.attitude_deg", value=[95.0, 0.0, 0.0])])
    with pytest.raises(ValueError, match="thrust_min .* must be below thrust_max"):
        PlantNode(
            context=context,
            parameter_overrides=[
                Parameter("actuators.thrust_limited", value=True),
                Parameter("actuators.thrust_min", value=[5.0]),
                Parameter("actuators.thrust_max", value=[1.0]),
            ],
        )
    with pytest.raises(ValueError, match="actuators.thrust_max: expected one value or 4"):
        PlantNode(
            context=context,
            parameter_overrides=[
                Parameter("actuators.thrust_limited", value=True),
                Parameter("actuators.thrust_max", value=[1.0, 2.0]),
            ],
        )
    with pytest.raises(ValueError, match="rank < 4"):  # a custom frame whose rotors all spin one way
        PlantNode(
            context=context,
            parameter_overrides=[
                Parameter("vehicle.geometry", value="custom"),
                Parameter(
                    "vehicle.rotors.positions", value=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0]
                ),
                Parameter("vehicle.rotors.km", value=[0.02] * 4),
            ],
        )


def random_command(rng):
    """Malformed or out-of-range fault commands of many shapes."""
    kind = rng.randrange(11)
    if kind == 0:
        return "".join(chr(rng.randrange(1, 0x250)) for _ in range(rng.randrange(0, 60)))
    if kind == 1:
        return json.dumps(
            {"type": "rotor_loss", "rotors": [rng.choice([0, 5, -1, 2.5, "x", None])], "effectiveness": 0.5}
        )
    if kind == 2:
        return json.dumps(
            {"type": "rotor_loss", "rotors": [1], "effectiveness": rng.choice([0.0, -0.1, 1.01, 7, "half", None])}
        )
    if kind == 3:
        return json.dumps({"type": rng.choice(["explode", "", None, 3]), "rotors": [1]})
    if kind == 4:
        return '{"type": "channel_loss", "channels": [1], "effectiveness": NaN}'
    if kind == 5:
        return json.dumps({"type": "uncertainty", "mass_scale": rng.choice([0, -1, 11, "big"])})
    if kind == 6:
        return json.dumps({"type": "clear", "time": rng.choice([-5, "soon", [1]])})
    if kind == 7:
        return json.dumps([rng.random() for _ in range(rng.randrange(5))])
    if kind == 8:
        return json.dumps(
            {"type": "rotor_float", "rotors": [1], "low": rng.choice([-1, 2, "x"]), "high": rng.choice([1, None, 1e9])}
        )
    if kind == 9:
        inner = rng.choice([{"type": "clear"}, {"type": "rotor_stuck", "rotors": [7]}, "x", None])
        return json.dumps(
            {"type": "intermittent", "fault": inner, "period": 1, "duty": rng.choice([0, 1, 2]), "until": 5}
        )
    return "{" * rng.randrange(1, 50)


def test_fault_injector_survives_1000_bad_commands(context):
    from quadftc_ros.nodes.fault_injector import FaultInjectorNode

    inj = FaultInjectorNode(
        context=context,
        parameter_overrides=[
            Parameter("events", value="[{time: 100.0, type: rotor_loss, rotors: [2], effectiveness: 0.7}]")
        ],
    )
    probe = rclpy.create_node("probe", context=context)
    executor = make_executor(context)
    executor.add_node(inj)
    executor.add_node(probe)
    results, schedules = [], []
    answers = probe.create_subscription(
        String, T.FAULT_RESULT, lambda m: results.append(json.loads(m.data)), EVERY_COMMAND
    )
    probe.create_subscription(Float64MultiArray, T.FAULT_SCHEDULE, lambda m: schedules.append(list(m.data)), LATCHED)
    pub = probe.create_publisher(String, T.FAULT_COMMAND, EVERY_COMMAND)
    try:
        assert spin_until(
            executor, lambda: pub.get_subscription_count() > 0 and answers.get_publisher_count() > 0 and schedules
        )
        before = inj.schedule.timeline
        rng = random.Random(7)
        n = 1000
        for i in range(n):
            pub.publish(String(data=random_command(rng)))
            if i % 20 == 0:
                spin_until(executor, lambda i=i: len(results) >= i - 100, timeout=5)
        assert spin_until(executor, lambda: len(results) >= n, timeout=60)
        assert len(results) == n
        assert all(r["accepted"] is False and r["reason"] for r in results)
        assert inj.refused == n and inj.accepted == 0
        assert inj.schedule.timeline == before
        assert len(schedules) == 1  # the schedule was never republished
        # Still alive and listening: a valid command is accepted afterwards.
        pub.publish(String(data='{"type": "rotor_loss", "rotors": [3], "effectiveness": 0.4, "time": 50}'))
        assert spin_until(executor, lambda: len(results) > n)
        assert results[-1]["accepted"] is True
        assert inj.schedule.state_at(50_000_000_000).rotor_effectiveness == (1.0, 1.0, 0.4, 1.0)
    finally:
        executor.shutdown()
        inj.destroy_node()
        probe.destroy_node()


@pytest.mark.parametrize("name", ["thesis_defaults.yaml", "adaptive.yaml", "qball_x4.yaml"])
def test_shipped_parameter_files_start_the_nodes(name):
    from pathlib import Path

    from quadftc_ros.nodes.controller import ControllerNode
    from quadftc_ros.nodes.fault_injector import FaultInjectorNode
    from quadftc_ros.nodes.plant import PlantNode
    from quadftc_ros.nodes.qball_mapper import QballMapperNode

    path = Path(__file__).resolve().parents[2] / "config" / name
    ctx = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=ctx)
    try:
        classes = [PlantNode, ControllerNode, FaultInjectorNode] + ([QballMapperNode] if "qball" in name else [])
        nodes = [cls(context=ctx) for cls in classes]
        plant, ctl = nodes[0], nodes[1]
        assert plant.get_parameter("duration").value == 30.0
        if name == "adaptive.yaml":
            assert ctl.controller_type == "adaptive" and plant.get_parameter("control_rate").value == 5000.0
        if name == "qball_x4.yaml":
            assert plant.input == "pwm" and nodes[3].get_parameter("compensation").value is True
            assert plant.vehicle.mass == 1.4
        for n in nodes:
            n.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def _diagnostics_probe(context):
    from diagnostic_msgs.msg import DiagnosticArray

    probe = rclpy.create_node("diag_probe", context=context)
    seen = []
    probe.create_subscription(DiagnosticArray, T.DIAGNOSTICS, lambda m: seen.extend(m.status), 100)
    return probe, seen


@pytest.mark.parametrize("failsafe, falls", [("hover", False), ("zero", True)])
def test_realtime_plant_applies_failsafe_when_commands_stop(context, failsafe, falls):
    from nav_msgs.msg import Odometry

    from quadftc_ros.nodes.plant import PlantNode

    plant = PlantNode(
        context=context,
        parameter_overrides=[
            Parameter("mode", value="realtime"),
            Parameter("control_rate", value=200.0),
            Parameter("failsafe", value=failsafe),
            Parameter("initial.attitude_deg", value=[0.0, 0.0, 0.0]),
            Parameter("initial.position", value=[0.0, 0.0, 5.0]),
            Parameter("wait_for_fault_schedule", value=False),
            Parameter("command_source", value="diag_probe"),  # the probe plays the controller
        ],
    )
    probe, seen = _diagnostics_probe(context)
    odom = []
    probe.create_subscription(Odometry, T.ODOM, lambda m: odom.append(m.pose.pose.position.z), RELIABLE)
    from sensor_msgs.msg import JointState

    from quadftc_ros.nodes.conversions import rotor_message

    cmd = probe.create_publisher(JointState, T.ROTOR_CMD, RELIABLE)  # a controller that answers once
    ex = make_executor(context)
    ex.add_node(plant)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: len(odom) > 0)  # armed: the state is offered, the clock waits
        assert spin_until(ex, lambda: len(odom) > 3) and plant.sim.step_index == 0
        hover = plant.vehicle.geometry.allocate((plant.vehicle.hover_thrust, 0.0, 0.0, 0.0))
        cmd.publish(rotor_message(0, hover, plant.rotor_names))
        assert spin_until(ex, lambda: any("failsafe" in s.message for s in seen) and len(odom) > 60, timeout=20)
        status = next(s for s in seen if "failsafe" in s.message)
        from diagnostic_msgs.msg import DiagnosticStatus

        assert status.level == DiagnosticStatus.WARN
        assert (
            f"ESC failsafe '{failsafe}' applied at t=0.055 s: newest rotor command is 0.055 s old "
            "(command_timeout 0.05 s)" in status.message
        )
        assert spin_until(ex, lambda: any("ticks" in {kv.key for kv in s.values} for s in seen), timeout=5)
        timing = next({kv.key: kv.value for kv in s.values} for s in seen if "ticks" in {kv.key for kv in s.values})
        assert int(timing["failsafe_engagements"]) == 1
        assert "ESC failsafe" in next(s.message for s in seen if "ticks" in {kv.key for kv in s.values})
        if falls:
            assert odom[-1] < 5.0 - 0.01
        else:
            assert odom[-1] == pytest.approx(5.0, abs=1e-9)
    finally:
        ex.shutdown()
        plant.destroy_node()
        probe.destroy_node()


def _controller_rig(context, overrides):
    """A controller with a probe that publishes odometry to it and collects its rotor commands and
    /diagnostics: (controller, probe, diagnostics seen, commands, odometry publisher, executor)."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    from quadftc_ros.nodes.controller import ControllerNode

    ctl = ControllerNode(context=context, parameter_overrides=overrides)
    probe, seen = _diagnostics_probe(context)
    cmds = []
    sub = probe.create_subscription(JointState, T.ROTOR_CMD, cmds.append, RELIABLE)
    pub = probe.create_publisher(Odometry, T.ODOM, RELIABLE)
    ex = make_executor(context)
    ex.add_node(ctl)
    ex.add_node(probe)
    # matched both ways (a volatile command sent before its subscription matches is lost)
    assert spin_until(ex, lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0)
    return ctl, probe, seen, cmds, pub, ex


def test_controller_reports_a_stale_state(context):
    from quadftc_ros.core.vehicle.model import TrueState
    from quadftc_ros.nodes.conversions import odometry_from_state

    ctl, probe, seen, cmds, pub, ex = _controller_rig(context, [Parameter("state_timeout", value=0.3)])
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0)
        pub.publish(odometry_from_state(0, TrueState.initial(attitude=(0.5, 0.5, 0.5))))
        assert spin_until(ex, lambda: len(cmds) == 1)
        assert sum(cmds[0].effort) > 0  # an answer to the state
        assert spin_until(ex, lambda: any("state stale" in s.message for s in seen), timeout=5)
    finally:
        ex.shutdown()
        ctl.destroy_node()
        probe.destroy_node()


def test_controller_failsafe_commands_a_blind_descent_when_the_state_goes_stale(context):
    """failsafe.mode descend, state stale: zero moments and blind_thrust x hover, stamped after the
    last state; the 1 Hz status keeps the reason."""
    from quadftc_ros.core.vehicle.model import TrueState
    from quadftc_ros.nodes.conversions import odometry_from_state

    ctl, probe, seen, cmds, pub, ex = _controller_rig(
        context,
        [
            Parameter("state_timeout", value=0.3),
            Parameter("failsafe.mode", value="descend"),
            Parameter("failsafe.blind_thrust", value=0.8),
        ],
    )
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0)
        pub.publish(odometry_from_state(2_000_000, TrueState.initial(position=(0.0, 0.0, 3.0))))
        assert spin_until(ex, lambda: len(cmds) >= 5, timeout=5)
        blind = cmds[-1]
        stamp = blind.header.stamp.sec * 1_000_000_000 + blind.header.stamp.nanosec
        assert stamp > 2_000_000 + 0.3e9  # the last state's time plus the wall time since
        wrench = ctl.geometry.wrench(ctl.geometry.virtual(tuple(blind.effort)))
        assert wrench[0] == pytest.approx(0.8 * ctl.vehicle.hover_thrust, rel=1e-9)
        assert max(abs(m) for m in wrench[1:]) < 1e-9
        msg = "failsafe 'descend' since t=0.002 s: state stale: no /quadftc/odom for more than 0.3 s"
        assert spin_until(ex, lambda: sum(msg in s.message for s in seen) >= 2, timeout=5)  # said, then at 1 Hz
    finally:
        ex.shutdown()
        ctl.destroy_node()
        probe.destroy_node()


def test_reference_topic_mode_tracks_a_published_pose(context):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry

    from quadftc_ros.core.control.references import Reference
    from quadftc_ros.core.vehicle.model import TrueState
    from quadftc_ros.nodes.controller import ControllerNode
    from quadftc_ros.nodes.conversions import odometry_from_state, pose_from_reference

    ctl = ControllerNode(context=context, parameter_overrides=[Parameter("reference_mode", value="topic")])
    probe = rclpy.create_node("ref_probe", context=context)
    active = []
    sub = probe.create_subscription(
        PoseStamped, T.REFERENCE_ACTIVE, lambda m: active.append(m.pose.position.z), RELIABLE
    )
    pub_ref = probe.create_publisher(PoseStamped, T.REFERENCE, RELIABLE)
    pub_odom = probe.create_publisher(Odometry, T.ODOM, RELIABLE)
    ex = make_executor(context)
    ex.add_node(ctl)
    ex.add_node(probe)
    try:
        assert spin_until(
            ex,
            lambda: (
                pub_odom.get_subscription_count() > 0
                and pub_ref.get_subscription_count() > 0
                and sub.get_publisher_count() > 0
            ),
        )
        pub_odom.publish(odometry_from_state(0, TrueState.initial(position=(0.0, 0.0, 1.25))))
        assert spin_until(ex, lambda: len(active) == 1)  # no reference yet: hold where it is, answered
        assert active[0] == pytest.approx(1.25)
        pub_ref.publish(pose_from_reference(0, Reference((2.5, 0.0, 0.0, 0.1))))
        spin_until(ex, lambda: ctl._topic_reference is not None)
        pub_odom.publish(odometry_from_state(1_000_000, TrueState.initial()))
        assert spin_until(ex, lambda: len(active) == 2)
        assert active[1] == pytest.approx(2.5)
        # a twist in the world frame is refused, not read as body rates
        pub_odom.publish(odometry_from_state(2_000_000, TrueState.initial(), child_frame_id="world"))
        spin_until(ex, lambda: False, timeout=0.3)
        assert len(active) == 2
    finally:
        ex.shutdown()
        ctl.destroy_node()
        probe.destroy_node()


def test_launch_file_is_valid_and_names_shipped_pieces():
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    text = (root / "launch" / "trial.launch.py").read_text()
    tree = ast.parse(text)  # launch_ros is not in this venv: check the file (test_ros2_cli.py launches it)
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body)
    from quadftc_ros.nodes.graph import NODE_ORDER

    setup = (root / "setup.py").read_text()
    assert "NODE_ORDER" in text and 'executable="composed"' in text
    for exe in (*NODE_ORDER, "composed"):  # every executable the launch file may start is installed
        assert f'"{exe} = quadftc_ros.nodes.{exe}:main"' in setup, exe
    for arg in ("scenario", "out", "params_file", "composed"):
        assert f'DeclareLaunchArgument(\n                "{arg}"' in text or f'DeclareLaunchArgument("{arg}"' in text, (
            arg
        )


def test_mapper_compensation_can_be_switched_while_running(context):
    from quadftc_ros.nodes.qball_mapper import QballMapperNode

    node = QballMapperNode(context=context)
    try:
        assert node.compensation is False
        (res,) = node.set_parameters([Parameter("compensation", value=True)])
        assert res.successful and node.compensation is True
    finally:
        node.destroy_node()


@pytest.mark.parametrize("voltage", [float("nan"), -11.0, 0.0, 1e6])
def test_mapper_refuses_a_battery_reading_no_pack_gives(context, voltage):
    from sensor_msgs.msg import BatteryState

    from quadftc_ros.nodes.qball_mapper import QballMapperNode

    node = QballMapperNode(context=context)
    try:
        node._on_battery(BatteryState(voltage=voltage))
        assert node._voltage == {}  # not used to map a command
        node._on_battery(BatteryState(voltage=11.1))
        assert list(node._voltage.values()) == [pytest.approx(11.1)]
    finally:
        node.destroy_node()


@pytest.mark.parametrize(
    "first_s, last_s, end_ns, head, tail",
    [
        (0.0, 3.0, 3_000_000_000, 0, 0),  # complete
        (0.5, 3.0, 3_000_000_000, 500, 0),  # joined late
        (0.0, 2.715, 3_000_000_000, 0, 285),  # a node exited with the last 285 steps undelivered
        (0.2, 2.9, 3_000_000_000, 200, 100),
    ],
)
def test_the_recorder_says_which_steps_its_recording_misses(first_s, last_s, end_ns, head, tail):
    """At the start (a recorder that joined late) and at the end (the trial ended later than the
    last step that arrived): both in ran.partial, neither read as the trial's own end."""
    from types import SimpleNamespace

    from quadftc_ros.analysis.gaps import StepGaps
    from quadftc_ros.nodes.recorder import RecorderNode

    said = []
    gaps = StepGaps(1_000_000)
    gaps.see(T.ODOM, round(first_s * 1e9))  # the recorder's first state
    fake = SimpleNamespace(
        scenario=SimpleNamespace(control_rate=1000.0),
        _final={"state": "finished", "t_ns": end_ns},
        _gaps=gaps,
        _needed=[T.ODOM],
        get_logger=lambda: SimpleNamespace(warning=said.append),
        diag=SimpleNamespace(publish=lambda level, text: said.append(text)),
    )
    partial = RecorderNode._partial(fake, {"t": [first_s, last_s]})
    if not head and not tail:
        assert partial is None and said == []
        return
    assert partial["steps_missing"] == head and partial["steps_missing_at_end"] == tail
    assert partial["last_step_recorded"] == round(last_s * 1000)
    assert ("joined after the trial started" in partial["reason"]) == bool(head)
    assert ("exit_after_trial:=0.0" in partial["reason"]) == bool(tail)


def test_a_recorder_whose_final_status_was_lost_closes_once_the_plant_is_gone_and_every_step_arrived():
    """The plant's latched final status lost on the way: with every per-step topic through the
    scenario's last step in the bag and the plant gone for STATUS_GRACE, the recorder closes the
    trial as finished (and says why); with the plant still up, or a step missing, it waits."""
    from types import SimpleNamespace

    from quadftc_ros.nodes.recorder import STATUS_GRACE, RecorderNode

    said, publishers = [], {"count": 1}
    fake = SimpleNamespace(
        scenario=SimpleNamespace(steps=3000, dt_ns=1_000_000),
        _subs={T.TRIAL_STATUS: SimpleNamespace(get_publisher_count=lambda: publishers["count"])},
        _newest={T.ODOM: 3_000_000_000, T.REFERENCE_ACTIVE: 2_999_000_000},
        _count={},
        _needed=[T.ODOM, T.REFERENCE_ACTIVE],
        _final=None,
        _final_wall=None,
        _plant_gone=None,
        get_logger=lambda: SimpleNamespace(warning=said.append),
        diag=SimpleNamespace(publish=lambda level, text: said.append(text)),
    )
    fake._all_arrived = lambda t_end: RecorderNode._all_arrived(fake, t_end)
    RecorderNode._status_lost(fake, 100.0)  # the plant up: nothing
    publishers["count"] = 0
    RecorderNode._status_lost(fake, 101.0)
    RecorderNode._status_lost(fake, 101.0 + 2 * STATUS_GRACE)  # the reference's last step missing: it waits
    assert fake._final is None and fake._plant_gone is None and said == []
    fake._newest[T.REFERENCE_ACTIVE] = 3_000_000_000
    RecorderNode._status_lost(fake, 200.0)
    RecorderNode._status_lost(fake, 200.0 + 0.5 * STATUS_GRACE)
    assert fake._final is None
    RecorderNode._status_lost(fake, 200.0 + STATUS_GRACE)
    assert fake._final == {"state": "finished", "step": 3000, "t": 3.0, "t_ns": 3_000_000_000}
    assert len(said) == 2 and "closing the trial as finished" in said[0]


def test_a_recording_that_starts_late_because_a_topic_did_names_the_topic_not_the_recorder():
    """The recorder had the state from step 0 but the controller's commands from step 500 (its node
    started late): ran.partial says so, and does not blame the recorder."""
    from types import SimpleNamespace

    from quadftc_ros.analysis.gaps import StepGaps
    from quadftc_ros.nodes.recorder import RecorderNode

    gaps = StepGaps(1_000_000)
    gaps.see(T.ODOM, 0)
    gaps.see(T.ROTOR_CMD, 500_000_000)
    fake = SimpleNamespace(
        scenario=SimpleNamespace(control_rate=1000.0),
        _final={"state": "finished", "t_ns": 3_000_000_000},
        _gaps=gaps,
        _needed=[T.ODOM, T.ROTOR_CMD],
        get_logger=lambda: SimpleNamespace(warning=lambda text: None),
        diag=SimpleNamespace(publish=lambda level, text: None),
    )
    partial = RecorderNode._partial(fake, {"t": [0.5, 3.0]})
    assert partial["steps_missing"] == 500 and partial["late_topics"] == [T.ROTOR_CMD]
    assert "/quadftc/rotor_cmd began only then" in partial["reason"]
    assert "joined after the trial started; start it first" not in partial["reason"]
