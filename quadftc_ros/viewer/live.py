"""The live view: a trial's stream logged to rerun (the optional ``live`` extra, rerun-sdk), which
serves its web viewer from its own wheel, so a browser on this machine shows it with no network.

One ``Stream`` per view (a rerun recording, served over gRPC with the web viewer beside it, and/or
written to an .rrd file); one ``VehicleView`` per vehicle in it, each under its own entity root
(``world`` or ``world/<namespace>``) with its plots under ``plots[/<namespace>]``. Sim time is the
time axis (timeline ``sim``). Only this module imports rerun.
"""

import math
import time
from urllib.parse import quote

from ..core.vehicle.params import VehicleParams
from . import scene

TIMELINE = "sim"
PATH_POINTS = 400  # the path drawn behind the vehicle: the newest this many kept samples


def _rerun():
    try:
        import rerun as rr
        import rerun.blueprint as rrb
    except ImportError:
        from ..core.errors import QuadFTCError

        raise QuadFTCError(
            "the live view needs rerun-sdk: pip install 'quadftc_ros[live]' (or pip install rerun-sdk)"
        ) from None
    return rr, rrb


def blueprint(roots):
    """The layout: the 3D scene on the left, the plots stacked on the right, the events below."""
    _, rrb = _rerun()
    plots = []
    for root in roots:
        p = plot_root(root)
        for name, title in (
            ("position_error", "position error, m"),
            ("attitude", "roll, pitch, yaw and references, deg"),
            ("thrust", "rotor thrust and limits, N"),
            ("effectiveness", "rotor effectiveness (true)"),
            ("saturation", "rotors at a limit; adaptive estimates"),
        ):
            plots.append(rrb.TimeSeriesView(origin=f"{p}/{name}", name=f"{title}{_suffix(root)}"))
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Spatial3DView(
                    origin="world",
                    name="vehicle",
                    # one vehicle: the camera follows it from behind and above; several: the whole scene
                    eye_controls=rrb.EyeControls3D(
                        position=(-2.0, -2.0, 3.0),
                        look_target=(0.0, 0.0, 1.5),
                        eye_up=(0.0, 0.0, 1.0),
                        tracking_entity=f"{roots[0]}/vehicle" if len(roots) == 1 else None,
                    ),
                ),
                rrb.Vertical(*plots),
                column_shares=[3, 2],
            ),
            rrb.TextLogView(origin="events", name="faults and modes"),
            row_shares=[5, 1],
        ),
        collapse_panels=True,
    )


def viewer_url(web_port, grpc):
    """The address to open: the web viewer, told where the data stream is (``grpc``: serve_grpc's
    rerun+http://HOST:PORT/proxy)."""
    return f"http://127.0.0.1:{web_port}/?url={quote(grpc, safe='')}"


def grpc_address(grpc_port):
    return f"rerun+http://127.0.0.1:{grpc_port}/proxy"


def _suffix(root):
    return "" if root == "world" else f" ({root[len('world/') :]})"


def plot_root(root):
    return "plots" if root == "world" else "plots/" + root[len("world/") :]


class Stream:
    """A rerun recording: served (gRPC on ``grpc_port``, the web viewer on ``web_port``) and/or
    written to ``save`` (.rrd). ``url`` is what to open in a browser."""

    def __init__(self, name, roots=("world",), serve=True, web_port=9090, grpc_port=9876, save=None):
        rr, _ = _rerun()
        self.rr = rr
        self.url = self.grpc = None
        self.views = []  # the VehicleViews logging into it
        bp = blueprint(roots)
        # One recording per sink: a served one and a file one (re-pointing a served recording's
        # sinks would drop its server), each given every log call.
        self._recs = []
        if serve:
            served = rr.RecordingStream(application_id="quadftc_ros", recording_id=name)
            self.grpc = rr.serve_grpc(grpc_port=grpc_port, default_blueprint=bp, recording=served)
            rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=self.grpc)
            self.url = viewer_url(web_port, self.grpc)
            self._recs.append(served)
        if save:
            saved = rr.RecordingStream(application_id="quadftc_ros", recording_id=name)
            rr.save(str(save), default_blueprint=bp, recording=saved)
            self._recs.append(saved)
        if not self._recs:
            raise ValueError("a view must be served or saved")
        self.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def at(self, t):
        """Sim time ``t`` (s) for what is logged next."""
        for rec in self._recs:
            self.rr.set_time(TIMELINE, duration=t, recording=rec)

    def log(self, path, entity, static=False):
        for rec in self._recs:
            rec.log(path, entity, static=static)

    def event(self, t, text, level="INFO"):
        self.at(t)
        self.log("events", self.rr.TextLog(text, level=level))

    def kept_samples(self):
        """How many samples its vehicles' views have logged."""
        return sum(v.kept for v in self.views)

    def close(self):
        for rec in self._recs:
            rec.disconnect()


class VehicleView:
    """One vehicle of a Stream: its geometry drawn once, then ``log_row`` per kept sample."""

    def __init__(self, stream, frame, hover, root="world", rate=10.0):
        self.stream, self.rr, self.rec = stream, stream.rr, stream
        self.frame, self.root, self.plots = frame, root, plot_root(root)
        self.decimator = scene.Decimator(rate)
        self.lo, self.hi = scene.display_limits(frame, hover)
        self.kept = 0
        self._path = []
        self._setpoint = None
        stream.views.append(self)
        rr, rec, v = self.rr, self.rec, f"{root}/vehicle"
        arm = max(math.sqrt(sum(c * c for c in p)) for p in scene.rotor_positions(frame))
        self._radius = 0.25 * arm
        rec.log(f"{v}/arms", rr.LineStrips3D(scene.arms(frame), colors=[(200, 200, 200)], radii=0.01), static=True)
        names = list(frame.names)
        for name, series in (("thrust", names + ["lower limit", "upper limit"]), ("effectiveness", names)):
            rec.log(f"{self.plots}/{name}", rr.SeriesLines(names=series), static=True)
        rec.log(f"{self.plots}/position_error", rr.SeriesLines(names=["x", "y", "z"]), static=True)
        series = ["rotors at a limit"] + [f"estimate {k}" for k in range(1, 5)]
        rec.log(f"{self.plots}/saturation", rr.SeriesLines(names=series), static=True)
        rec.log(
            f"{self.plots}/attitude",
            rr.SeriesLines(names=["roll", "pitch", "yaw", "roll ref", "pitch ref", "yaw ref"]),
            static=True,
        )

    def offer(self, row):
        """Log ``row`` (a trace row: {column: value}) if the decimator keeps its sim time."""
        if self.decimator.keep(row["t"]):
            self.log_row(row)
            return True
        return False

    def log_row(self, row):
        rr, rec, root = self.rr, self.rec, self.root
        n = self.frame.count
        t = row["t"]
        rec.at(t)
        thrust = [row[f"f{i + 1}"] for i in range(n)]
        eff = [row[f"b{i + 1}"] for i in range(n)]
        (x, y, z), q = scene.pose(row["x"], row["y"], row["z"], row["roll"], row["pitch"], row["yaw"])
        rec.log(f"{root}/vehicle", rr.Transform3D(translation=(x, y, z), quaternion=rr.Quaternion(xyzw=q)))
        colours = scene.rotor_colours(thrust, self.lo, self.hi, eff)
        rec.log(
            f"{root}/vehicle/rotors",
            rr.Points3D(scene.rotor_positions(self.frame), colors=colours, radii=self._radius),
        )
        origins, vectors = scene.thrust_arrows(self.frame, thrust)
        rec.log(f"{root}/vehicle/thrust", rr.Arrows3D(origins=origins, vectors=vectors, colors=colours))
        self._path.append((x, y, z))
        del self._path[:-PATH_POINTS]
        rec.log(f"{root}/path", rr.LineStrips3D([self._path], colors=[(80, 160, 255)], radii=0.005))
        ref = (row["x_ref"], row["y_ref"], row["z_ref"])
        if all(math.isfinite(c) for c in ref):
            if ref != self._setpoint:  # (logged when it moves: each log call costs the viewer)
                rec.log(f"{root}/setpoint", rr.Points3D([ref], colors=[(255, 255, 255)], radii=0.03))
                self._setpoint = ref
            rec.log(f"{self.plots}/position_error", rr.Scalars([ref[0] - x, ref[1] - y, ref[2] - z]))
        else:  # the thesis' reference: altitude only
            rec.log(f"{self.plots}/position_error", rr.Scalars([math.nan, math.nan, row["z_ref"] - z]))
        deg = [math.degrees(row[k]) for k in ("roll", "pitch", "yaw", "roll_ref", "pitch_ref", "yaw_ref")]
        rec.log(f"{self.plots}/attitude", rr.Scalars(deg))
        rec.log(f"{self.plots}/thrust", rr.Scalars(thrust + [min(self.lo), max(self.hi)]))
        rec.log(f"{self.plots}/effectiveness", rr.Scalars(eff))
        # (NaN where a source has none: the ROS view has no count, a fixed-gain law no estimates)
        extra = [row.get("n_saturated", math.nan)] + [row.get(f"alpha{k}", math.nan) for k in range(1, 5)]
        rec.log(f"{self.plots}/saturation", rr.Scalars(extra))
        self.kept += 1


def hover_thrust(vehicle: VehicleParams):
    return vehicle.mass * vehicle.gravity / vehicle.geometry.count


def schedule_events(stream, scenario):
    """The scenario's fault events on the time axis (what was planned; the trial JSON has what applied)."""
    for e in scenario.schedule.events:
        d = e.to_dict()
        kind = d.pop("type", e.kind)
        t = d.pop("time", e.time)
        stream.event(t, f"fault: {kind} {d}", "WARN")


def result_events(stream, result):
    """What the trial reported: failsafe and recovery engagements, detections, divergence."""
    for mode in ("failsafe", "recovery"):
        d = result.get(mode)
        if d and d.get("engaged_at") is not None:
            stream.event(d["engaged_at"], f"{mode} engaged ({d.get('mode')}): {d.get('reason')}", "WARN")
        if d and d.get("landed_at") is not None:
            stream.event(d["landed_at"], "landed: motors stopped", "INFO")
    for det in (result.get("detection") or {}).get("detections", []):
        stream.event(
            det["time"], f"detected: rotor {det['rotor']} {det['kind']} (estimate {det['estimate']:.2f})", "WARN"
        )
    if result.get("diverged"):
        stream.event(result.get("final_time", 0.0), f"diverged: {result.get('divergence_reason')}", "ERROR")


class Pacer:
    """Holds a producer to ``speed`` sim seconds per wall second (0: as fast as it goes)."""

    def __init__(self, speed):
        self.speed = speed
        self._t0 = None

    def wait(self, t):
        if not self.speed > 0.0:
            return
        now = time.monotonic()
        if self._t0 is None:
            self._t0 = now - t / self.speed
        ahead = self._t0 + t / self.speed - now
        if ahead > 0.0:
            time.sleep(ahead)
