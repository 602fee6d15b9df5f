"""Feeding the live view from the offline engine as it runs, from a bag or run folder afterwards,
and from a study member (re-run). The ROS graph feeds it through the viewer node instead.
"""

import socket
import time
from pathlib import Path

from ..core.sim.trace import Trace
from . import live
from .scene import Frame


class LiveTrace(Trace):
    """A Trace that hands each row the view keeps to it as the engine appends it, paced to
    ``speed`` sim seconds per wall second so the trial can be watched as it flies."""

    def __init__(self, n_rotors, view, pacer):
        super().__init__(n_rotors)
        self.view, self.pacer = view, pacer

    def append(self, *args, **kwargs):
        super().append(*args, **kwargs)
        row = self._rows[-self._width :]
        if self.view.decimator.keep(row[0]):
            self.pacer.wait(row[0])
            self.view.log_row(dict(zip(self.names, row)))


def free_port():
    """A TCP port free on this machine now (for a view that must not clash with another)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_view(name, vehicle, rate, serve=True, web_port=9090, grpc_port=9876, save=None, stream=None):
    """(Stream, VehicleView) for one vehicle; prints where to look."""
    s = live.Stream(name, serve=serve, web_port=web_port, grpc_port=grpc_port, save=save)
    view = live.VehicleView(s, Frame.of(vehicle.geometry), live.hover_thrust(vehicle), rate=rate)
    if stream is not None:
        if s.url:
            print(f"live view: {s.url}", file=stream, flush=True)
        if save:
            print(f"live view: writing {save}", file=stream, flush=True)
    return s, view


def run_live(scenario, rate=10.0, speed=1.0, stream=None, **where):
    """Run ``scenario`` on the offline engine with the view fed as it goes; (result, trace, Stream)."""
    from ..core.sim.engine import run_offline

    s, view = open_view(scenario.name, scenario.vehicle, rate, stream=stream, **where)
    live.schedule_events(s, scenario)
    result, trace = run_offline(scenario, LiveTrace(scenario.vehicle.geometry.count, view, live.Pacer(speed)))
    live.result_events(s, result)
    return result, trace, s


def replay(trace, view, pacer):
    """Offer every row of a finished trace to ``view`` (its decimator keeps what it shows)."""
    t = trace["t"]
    names = trace.names
    columns = [trace[n] for n in names]
    for k in range(len(t)):
        if view.decimator.keep(t[k]):
            pacer.wait(t[k])
            view.log_row({n: c[k] for n, c in zip(names, columns)})


def view_run(path, rate=10.0, speed=0.0, stream=None, **where):
    """Replay a run folder into a view; the Stream. A ROS run folder: its bag (what was recorded),
    scenario.yaml (the vehicle) and metrics.json; an offline one keeps no trace, so its
    scenario.yaml is run again (the offline engine is deterministic: the same trace)."""
    import json

    from ..analysis.bagio import BagError, find_bag, read_trace
    from ..analysis.rundir import load_run_scenario
    from ..core.errors import QuadFTCError

    p = Path(path)
    try:
        bag = find_bag(p)
    except BagError:
        bag = None
    folder = Path(bag).parent if bag is not None and Path(bag).name == "bag" else p
    resolved = folder / "scenario.yaml"
    if not resolved.exists():
        raise QuadFTCError(f"{path}: not a run folder (no scenario.yaml{' beside the bag' if bag else ''})")
    scenario = load_run_scenario(resolved)
    if bag is None:
        if stream is not None:
            print(f"{path}: no bag (an offline run): running its scenario.yaml again", file=stream, flush=True)
        _, _, s = run_live(scenario, rate, speed, stream=stream, **where)
        return s
    trace, _ = read_trace(bag)
    s, view = open_view(scenario.name, scenario.vehicle, rate, stream=stream, **where)
    live.schedule_events(s, scenario)
    replay(trace, view, live.Pacer(speed))
    metrics = folder / "metrics.json"
    if metrics.exists():
        live.result_events(s, json.loads(metrics.read_text()))
    return s


def linger(s, seconds, stream=None):
    """Keep serving the view ``seconds`` (None: until Ctrl-C), then close it."""
    if s.url and seconds != 0:
        if stream is not None:
            what = "until Ctrl-C" if seconds is None else f"for {seconds:g} s"
            print(f"the view stays at {s.url} {what}", file=stream, flush=True)
        try:
            end = None if seconds is None else time.monotonic() + seconds
            while end is None or time.monotonic() < end:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    s.close()
