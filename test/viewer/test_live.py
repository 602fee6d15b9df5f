"""The live view: what it draws (plain numbers), what it logs (the decimated stream, to an .rrd),
that it changes nothing of the trial, that nothing imports rerun without it, and a real browser
showing it (headless Chromium over its DevTools protocol; skipped, saying why, where absent)."""

import io
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.sim.engine import run_offline
from quadftc_ros.core.vehicle.geometry import preset
from quadftc_ros.viewer import scene

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(os.environ.get("QUADFTC_ARTIFACTS", ROOT / "test-artifacts"))


def _rerun():
    return pytest.importorskip("rerun", reason="the live extra (rerun-sdk) is not installed")


# --- what is drawn -------------------------------------------------------------------------------


def test_the_frame_from_the_plants_description_is_the_geometrys():
    """The viewer node only has /quadftc/vehicle's JSON: it must rebuild what Frame.of gives."""
    geo = load_scenario("flight_hexa_ppnnpn_rotor1_failure").vehicle.geometry
    assert scene.Frame.from_description(json.loads(json.dumps(geo.describe()))) == scene.Frame.of(geo)
    thesis = preset("thesis_plus")  # unlimited rotors: None in the JSON, inf in the frame
    assert scene.Frame.from_description(thesis.describe()).hi == (math.inf,) * 4


def test_rotor_colours_run_green_to_red_over_the_limits_and_grey_when_failed():
    lo, hi = (0.0,) * 4, (4.0,) * 4
    c = scene.rotor_colours([0.0, 2.0, 4.0, 3.0], lo, hi, [1.0, 1.0, 1.0, 0.0])
    assert c[0] == (0, 200, 0, 255) and c[1] == (255, 200, 0, 255) and c[2] == (255, 0, 0, 255)
    assert c[3] == scene.FAILED
    assert scene.share(9.0, 0.0, 4.0) == 1.0 and scene.share(-1.0, 0.0, 4.0) == 0.0
    assert scene.display_limits(scene.Frame.of(preset("thesis_plus")), 1.5) == ([0.0] * 4, [3.0] * 4)


def test_thrust_arrows_leave_each_rotor_along_its_axis_in_proportion():
    frame = scene.Frame.of(load_scenario("flight_quad_x_rotor1_loss50").vehicle.geometry)
    origins, vectors = scene.thrust_arrows(frame, [1.0, 2.0, 0.0, float("nan")])
    assert origins == list(frame.positions)
    assert vectors == [(0.0, 0.0, 0.05), (0.0, 0.0, 0.1), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)]


def test_the_decimator_keeps_one_sample_per_period_of_sim_time():
    d = scene.Decimator(10.0)
    kept = [k for k in range(30_001) if d.keep(k * 1e-3)]  # 30 s at 1 kHz
    assert kept == list(range(0, 30_001, 100))
    d = scene.Decimator(3.0)  # a period that is no whole number of steps: the first step at or after each tick
    kept = [k for k in range(2_001) if d.keep(k * 1e-3)]
    assert kept == [math.ceil(n * 1000 / 3 - 1e-6) for n in range(7)]
    with pytest.raises(ValueError):
        scene.Decimator(0.0)


# --- what is logged ------------------------------------------------------------------------------


def test_a_live_trial_is_the_trial_and_logs_each_kept_sample(tmp_path):
    """The view only reads the stream: the result is the offline engine's bit for bit; every
    1/rate of sim time is logged once, into the .rrd asked for."""
    _rerun()
    from quadftc_ros.viewer.feed import run_live

    sc = load_scenario("flight_quad_x_rotor1_failure", {"duration": 6.0})
    plain, plain_trace = run_offline(sc)
    rrd = tmp_path / "view.rrd"
    result, trace, stream = run_live(sc, rate=20.0, speed=0.0, serve=False, save=rrd)
    stream.close()
    for k in ("final_error_m", "peak_error_after_fault_m", "peak_tilt_deg"):
        assert result["position"][k] == plain["position"][k]
    assert list(trace["x"]) == list(plain_trace["x"])
    assert stream.kept_samples() == 6 * 20 + 1
    assert rrd.stat().st_size > 10_000


def test_a_run_folder_and_a_study_member_replay_into_the_view(tmp_path, capsys):
    _rerun()
    from quadftc_ros.analysis.rundir import write_offline_run
    from quadftc_ros.viewer.feed import view_run

    sc = load_scenario("flight_quad_x_rotor1_loss50", {"duration": 3.0})
    result, trace = run_offline(sc)
    run_dir = write_offline_run(sc, result, trace, tmp_path / "runs")
    s = view_run(run_dir, rate=10.0, serve=False, save=tmp_path / "run.rrd")
    s.close()
    assert s.kept_samples() == 31 and (tmp_path / "run.rrd").stat().st_size > 5_000
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        "name: tiny\nbase: flight_quad_x_rotor1_failure\nset: {duration: 2.0}\nmembers: 3\nseed: 1\n"
        "vary:\n  events[0].time: {uniform: [0.5, 1.5]}\n"
    )
    from quadftc_ros.cli import main

    assert main(["view", str(spec), "--member", "2", "--no-serve", "--save", str(tmp_path / "m.rrd")]) == 0
    assert "member 2: {'events[0].time':" in capsys.readouterr().err
    assert (tmp_path / "m.rrd").stat().st_size > 5_000
    assert main(["view", str(spec), "--member", "3", "--no-serve", "--save", str(tmp_path / "x.rrd")]) == 2
    assert "members 0..2" in capsys.readouterr().err


def test_without_the_live_extra_nothing_imports_rerun():
    """The engines, the nodes and the command line never import rerun unless a view is asked for."""
    code = (
        "import sys\n"
        "import quadftc_ros.cli, quadftc_ros.nodes.controller, quadftc_ros.nodes.plant\n"
        "from quadftc_ros.core.scenario import load_scenario\n"
        "from quadftc_ros.core.sim.engine import run_offline\n"
        "run_offline(load_scenario('flight_quad_x_rotor1_failure', {'duration': 0.1}))\n"
        "assert not [m for m in sys.modules if m.split('.')[0] == 'rerun'], 'rerun imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


# --- a real browser ------------------------------------------------------------------------------

# The bundled web viewer asks the internet for two things (a font, the examples' manifest); with no
# network those fail, which is expected here. Anything else in the console is an error of the view.
EXTERNAL = ("fonts.googleapis.com", "app.rerun.io", "Failed to fetch")


def _pixels(png):
    from matplotlib import image

    return image.imread(io.BytesIO(png))


def _browser():
    sys.path.insert(0, str(Path(__file__).parent))
    from browser import Browser, find_chromium

    if find_chromium() is None:
        pytest.skip("no Chromium here (.ci/run installs Debian's chromium): the browser test cannot run")
    return Browser


def _std(png):
    import numpy as np

    return float(np.asarray(_pixels(png), dtype=float).std())


def _changed(a, b):
    import numpy as np

    return float(np.abs(np.asarray(_pixels(a), dtype=float) - np.asarray(_pixels(b), dtype=float)).mean())


WAIT = 120.0  # s of wall time at most for the page to load or change (polled: load only delays it)


def _until(b, ok, what):
    end = time.monotonic() + WAIT
    while time.monotonic() < end:
        try:
            png = b.screenshot()
        except RuntimeError:  # no page to capture yet (navigating)
            b.pump(0.5)
            continue
        if ok(png):
            return png
        b.pump(0.5)
    raise AssertionError(f"the view did not {what} within {WAIT:g} s")


def _wait(ok, what):
    end = time.monotonic() + WAIT
    while not ok():
        if time.monotonic() > end:
            raise AssertionError(f"waited {WAIT:g} s for {what}")
        time.sleep(0.2)


def _serving(port):
    import socket

    with socket.socket() as sock:
        return sock.connect_ex(("127.0.0.1", port)) == 0


class _Page:
    """A headless browser on ``url``: ``shown()`` waits for a drawn (not blank) page, ``moved(first)``
    for one that differs from ``first``; the console, canvas and wasm checks at the end."""

    def __init__(self, url, tmp_path, name):
        self.b = _browser()(tmp_path / f"profile-{name}")
        self.name = name
        self.b.open(url)

    def shown(self):
        return _until(self.b, lambda png: _std(png) > 0.05, "draw")

    def moved(self, first):
        return _until(self.b, lambda png: _std(png) > 0.05 and _changed(png, first) > 1e-3, "change")

    def finish(self, shots):
        try:
            canvas = self.b.evaluate(
                "(() => { const c = document.querySelector('canvas'); return c ? [c.width, c.height] : null })()"
            )
            wasm = self.b.evaluate(
                "performance.getEntriesByType('resource').filter(e => e.name.includes('.wasm')).length"
            )
            errors = [e for e in self.b.console_errors() if not any(x in e for x in EXTERNAL)]
        finally:
            self.b.close()
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        for k, png in enumerate(shots):
            (ARTIFACTS / f"{self.name}_{k + 1}.png").write_bytes(png)
        assert errors == []
        assert canvas is not None and canvas[0] > 500 and canvas[1] > 300
        assert wasm >= 1  # the viewer's wasm was fetched (from the local server: there is no other)


@pytest.mark.slow
def test_a_live_offline_trial_shows_in_a_browser_and_moves(tmp_path):
    """The view opens first (the vehicle drawn, no samples yet); the trial then runs paced to real
    time, and the page must change: what the browser shows follows the running trial."""
    _rerun()
    from quadftc_ros.viewer import live
    from quadftc_ros.viewer.feed import LiveTrace, free_port, open_view

    web, grpc = free_port(), free_port()
    sc = load_scenario("flight_quad_x_rotor1_failure", {"duration": 8.0})
    stream, view = open_view(sc.name, sc.vehicle, 5.0, web_port=web, grpc_port=grpc)
    page = _Page(stream.url, tmp_path, "live_offline")
    first = page.shown()
    th = threading.Thread(target=run_offline, args=(sc, LiveTrace(4, view, live.Pacer(1.0))))
    th.start()
    try:
        second = page.moved(first)
    finally:
        th.join()
        page.finish([first, second])
        stream.close()
    assert view.kept > 0


@pytest.mark.slow
@pytest.mark.ros
def test_the_viewer_node_shows_a_ros_trial_in_a_browser(tmp_path):
    """trial --engine ros --live: the graph gets a viewer node; it serves the view while the
    lockstep trial runs (best effort, so it never holds the loop) and after it, until told."""
    _rerun()
    from quadftc_ros.nodes.graph import run_ros_trial
    from quadftc_ros.viewer.feed import free_port, view_run
    from quadftc_ros.viewer.live import grpc_address, viewer_url

    web, grpc = free_port(), free_port()
    sc = load_scenario("flight_quad_x_rotor1_failure", {"duration": 10.0})
    stop = threading.Event()
    live = {"rate": 5.0, "web_port": web, "grpc_port": grpc, "linger": None, "stop": stop}
    live["save"] = str(tmp_path / "ros.rrd")
    done = {}

    def trial():
        done["result"] = run_ros_trial(sc, composed=False, out=tmp_path / "runs", record=True, live=live)

    th = threading.Thread(target=trial)
    th.start()
    shots = []
    try:
        _wait(lambda: _serving(web), "the viewer node to serve")
        page = _Page(viewer_url(web, grpc_address(grpc)), tmp_path, "live_ros")
        shots.append(page.shown())
        _wait(lambda: list((tmp_path / "runs").glob("*/metrics.json")), "the trial to end")
        page.b.pump(1.0)
        shots.append(page.shown())  # after the trial: the whole of it, still served
        page.finish(shots)  # (while the viewer still serves: its stop ends the page's stream)
    finally:
        stop.set()
        th.join()
    offline, _ = run_offline(sc)
    assert done["result"][0]["position"]["final_error_m"] == pytest.approx(
        offline["position"]["final_error_m"], abs=1e-9
    )
    assert (tmp_path / "ros.rrd").stat().st_size > 10_000
    s = view_run(done["result"][1], rate=10.0, serve=False, save=tmp_path / "bag.rrd")  # the bag replays too
    s.close()
    assert s.kept_samples() == 101
