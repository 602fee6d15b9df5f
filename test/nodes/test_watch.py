"""`quadftc watch`: the text view's numbers (tilt, error, events) and a real trial watched to its end."""

import json
import math
import subprocess
import sys
import threading
import time

import pytest

from quadftc_ros.core.vehicle.frames import euler_to_quaternion
from quadftc_ros.viewer.text import TextView, error, tilt_deg


def test_tilt_is_the_angle_between_body_and_world_z_and_error_uses_the_axes_the_controller_has():
    assert tilt_deg(euler_to_quaternion(math.radians(30.0), 0.0, math.radians(70.0))) == pytest.approx(30.0, abs=1e-9)
    # roll a then pitch b: cos(tilt) = cos(a) cos(b)
    a, b = math.radians(20.0), math.radians(-35.0)
    expected = math.degrees(math.acos(math.cos(a) * math.cos(b)))
    assert tilt_deg(euler_to_quaternion(a, b, 1.0)) == pytest.approx(expected, abs=1e-9)
    assert error((1.0, 2.0, 3.0), (1.0, 0.0, 1.0)) == pytest.approx(math.sqrt(8.0))
    assert error((1.0, 2.0, 3.0), (math.nan, math.nan, 3.5)) == pytest.approx(0.5)  # altitude only
    assert error((1.0, 2.0, 3.0), None) is None


def test_lines_come_once_a_period_of_sim_time_and_events_once_each():
    v = TextView(every=0.5)
    q = (0.0, 0.0, 0.0, 1.0)
    v.set_reference((0.0, 0.0, 1.0))
    lines = [v.state(k * 1e-3, (0.0, 0.0, 1.25), q) for k in range(1501)]
    kept = [d for d in lines if d is not None]
    assert [d[0]["t"] for d in kept] == [0.0, 0.5, 1.0, 1.5] and kept[0][0]["error"] == pytest.approx(0.25)
    assert v.on_effectiveness([1.0, 1.0, 1.0, 1.0]) is None  # nominal from the start: nothing to say
    d, text = v.on_effectiveness([0.0, 1.0, 1.0, 1.0])
    assert d["effectiveness"] == [0.0, 1.0, 1.0, 1.0] and "rotor 1 1 -> 0" in text
    assert v.on_effectiveness([0.0, 1.0, 1.0, 1.0]) is None
    assert v.on_status({"state": "running", "t": 1.0}) is None
    d, text = v.on_status({"state": "diverged", "t": 1.2, "reason": "attitude beyond 90 deg"})
    assert d["kind"] == "end" and text.endswith("trial diverged: attitude beyond 90 deg")
    assert [line[0]["mode"] for line in v.on_modes({"recovery": {"mode": "spin"}, "failsafe": None})] == ["recovery"]
    assert v.on_modes({"recovery": {"mode": "spin"}, "failsafe": None}) == []


@pytest.mark.ros
@pytest.mark.slow
def test_a_trial_is_watched_to_its_end_with_the_failure_and_the_recovery(tmp_path):
    """A lockstep trial (flight_quad_x_rotor1_failure, 6 s, rotor 1 fails at 5 s) on this test's
    domain: a line per sim second, the failure, the spin recovery, then the end; with nothing
    there, exit 1 naming the topic."""
    from quadftc_ros.nodes.watch import ENDED, NO_TRIAL, watch

    code, end, said = watch("/nobody_here", timeout=1.0, out=lambda s: None)
    assert code == NO_TRIAL and end is None and "/nobody_here/quadftc/odom" in said
    cmd = [sys.executable, "-m", "quadftc_ros.cli", "trial", "flight_quad_x_rotor1_failure", "--engine", "ros"]
    cmd += ["--duration", "6", "--domain", "env", "--out", str(tmp_path)]
    trials, out = [], subprocess.DEVNULL

    def start_trial():
        # the trial 2 s after the watcher is up: a watcher created as the trial's nodes come up missed
        # the whole trial (about 3 s of wall time) in about 1 of 4 tries here, or saw its
        # publishers but not its end (the discovery of the watcher's readers by the plant came too
        # late); started 2 s before the trial, 0 of 8 did
        timer = threading.Timer(2.0, lambda: trials.append(subprocess.Popen(cmd, stdout=out, stderr=out)))
        timer.daemon = True
        timer.start()

    lines = []
    try:
        code, end, said = watch(every=1.0, timeout=60.0, out=lines.append, as_json=True, on_ready=start_trial)
    finally:
        deadline = time.monotonic() + 30
        while not trials and time.monotonic() < deadline:  # (the watcher ended before the timer: a failure)
            time.sleep(0.1)
        assert trials and trials[0].wait(120) == 0
    rows = [json.loads(s) for s in lines]
    assert code == ENDED and end["state"] == "finished" and end["t"] == 6.0, said
    assert rows[-1]["kind"] == "end"
    states = [r for r in rows if r["kind"] == "state"]
    ticks = [math.floor(r["t"] + 1e-9) for r in states]
    # a line per sim second from the one it joined in (how soon it joins the lockstep trial is a
    # matter of discovery and load, not of the watcher)
    assert states and ticks == list(range(ticks[0], ticks[-1] + 1)) and 5 <= ticks[-1] <= 6
    (failure,) = [r for r in rows if r["kind"] == "effectiveness"]
    assert failure["effectiveness"] == [0.0, 1.0, 1.0, 1.0]
    (recovery,) = [r for r in rows if r["kind"] == "mode"]
    assert recovery["mode"] == "recovery" and recovery["state"]["engaged_at"] == 5.0


@pytest.mark.ros
@pytest.mark.slow
def test_a_watched_trial_whose_state_publisher_goes_away_without_its_end_is_reported_gone():
    """A plant killed mid-trial publishes no end status: the watcher says its publishers are gone
    (exit 2) once nothing has published the state for ``timeout`` s, instead of waiting forever."""
    import rclpy
    from nav_msgs.msg import Odometry

    from quadftc_ros import topics as T
    from quadftc_ros.nodes.qos import RELIABLE
    from quadftc_ros.nodes.watch import GONE, watch

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fake_plant", context=ctx)
    pub = node.create_publisher(Odometry, T.ODOM, RELIABLE)
    state = {"k": 0}

    def stop():  # the "plant" publishes a few states, then goes away without an end status
        state["k"] += 1
        if state["k"] < 40:
            msg = Odometry()
            msg.header.stamp.nanosec = state["k"] * 1_000_000
            pub.publish(msg)
        elif state["k"] == 40:
            node.destroy_publisher(pub)
        return state["k"] > 2000  # (a bound: the watcher must have said GONE long before)

    try:
        code, end, said = watch(every=1.0, timeout=1.0, out=lambda s: None, stop=stop)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert code == GONE and end is None and "/quadftc/odom publishers left" in said
