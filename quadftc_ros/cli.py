"""The ``quadftc`` command: scenarios, trials on either engine, reports, benchmarks.

quadftc scenarios                     list the named scenarios
quadftc trial NAME [--engine offline|ros] [--json] [--out DIR]
quadftc reproduce [--out docs/reproduction.md]
quadftc tune NAME                     gains from the vehicle (core/control/tuning.py)
quadftc study SPEC.yaml [--out DIR] [--resume] [--scheduler tcp://HOST:PORT]
quadftc benchmark [--what core|study|batch|ros|all]
quadftc bag reindex PATH              rebuild a killed recorder's bag (metadata.yaml from the MCAP)
"""

import argparse
import sys

from .core.errors import QuadFTCError
from .core.jsonutil import dumps
from .core.scenario import list_scenarios, load_scenario
from .core.textio import printable


def _overrides(args):
    return {"duration": args.duration, "control_rate": args.control_rate}


def cmd_scenarios(args):
    for name, path in list_scenarios().items():
        try:
            desc = load_scenario(path).description
        except QuadFTCError as exc:
            desc = f"(invalid: {exc})"
        print(f"{name:40s} {desc}")
    return 0


UNITS = {"z": " m", "roll": " deg", "pitch": " deg", "yaw": " deg"}


def final_errors_text(m, units=True):
    """'z=+0.0162 m roll=... ' with (!) behind a channel outside the 5% criterion."""
    fe, ok = m["final_error"], m["meets_5pct"]
    return " ".join(
        f"{c}={'nan' if fe[c] is None else format(fe[c], '+.4g')}{UNITS[c] if units else ''}{'' if ok[c] else '(!)'}"
        for c in UNITS
    )


def _thesis_text(m, thesis):
    """The final errors with the thesis' value beside each (its Table), and where the two differ
    on purpose: docs/reproduction.md."""
    fe, ok, th = m["final_error"], m["meets_5pct"], (thesis or {}).get("final_error") or {}
    parts = []
    for c in UNITS:
        v = "nan" if fe[c] is None else format(fe[c], "+.4g")
        beside = f" (thesis {th[c]:+.4g})" if isinstance(th.get(c), (int, float)) else ""
        parts.append(f"{c}={v}{UNITS[c]}{beside}{'' if ok[c] else '(!)'}")
    return " ".join(parts) + f" [thesis: {thesis.get('source', 'its tables')}; why they differ: docs/reproduction.md]"


def summary_line(result, thesis=None):
    """One line for a trial: under position control the position error and tilt (the flight
    profile's measure; its angles follow the position loop, so no 5% flags); under the thesis'
    reference the final errors, beside the thesis' own values when the scenario has them."""
    status = f"DIVERGED ({result['divergence_reason']})" if result["diverged"] else "completed"
    partial = (result.get("ran") or {}).get("partial")
    if partial:
        gaps = []
        if partial.get("steps_missing"):
            gaps.append(f"steps 0..{partial['steps_missing'] - 1}")
        if partial.get("steps_missing_at_end"):
            gaps.append(f"the last {partial['steps_missing_at_end']} step(s)")
        status += f", PARTIAL RECORDING ({' and '.join(gaps)} missing)"
    head = f"{result['scenario']}: {status} at t={result['final_time']:.3f} s; "
    tail = f"; wall {result['wall_time']:.2f} s"
    pos = result.get("position")
    if pos:

        def m(k):
            return "n/a" if pos.get(k) is None else f"{pos[k]:.3f} m"

        tilt = pos.get("peak_tilt_deg")
        # with no fault in the time flown (a fault-free trial, or one cut short by --duration) the
        # peak is over the whole trial, take-off included
        timeline = (result.get("ran") or {}).get("fault_timeline") or []
        faulted = len(timeline) > 1 or any(e.get("t", 0.0) > 0.0 for e in timeline)
        when = "at most after the fault" if faulted else "at most (no fault in the time flown)"
        return (
            head + f"position error {m('final_error_m')} at the end, {m('peak_error_after_fault_m')} {when}; "
            f"peak tilt {'n/a' if tilt is None else f'{tilt:.1f} deg'}" + tail
        )
    if thesis and (thesis.get("final_error") or {}):
        return head + "final error " + _thesis_text(result, thesis) + " [(!) = outside the 5% criterion]" + tail
    return head + f"final error {final_errors_text(result)} [(!) = outside the 5% criterion]" + tail


def _domain_id(text):
    if text in ("auto", "env"):
        return text
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 232:
        raise argparse.ArgumentTypeError(f"expected auto, env or a ROS domain ID 0..232, got {text!r}")
    return value


def _positive(text):
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _runs(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of runs, got {text!r}") from None
    if not 1 <= n <= 100000:
        raise argparse.ArgumentTypeError(f"runs must be in 1..100000, got {n}")
    return n


def _port(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a port must be a whole number, got {text!r}") from None
    if not 1024 <= n <= 65534:
        raise argparse.ArgumentTypeError(f"port must be in 1024..65534 (the next one is used too), got {n}")
    return n


def _writable_dir(path):
    """--out must be a folder this user can write: say so now, not after the trial."""
    from pathlib import Path

    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / ".quadftc-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise QuadFTCError(f"--out {path}: cannot write there ({exc.strerror or exc})") from None


def run_trial(args):
    overrides = _overrides(args)
    scenario = load_scenario(args.scenario, overrides)
    # the thesis' values are for the trial as its table ran it: not beside a shorter or resampled one
    args.thesis = None if any(v is not None for v in overrides.values()) else scenario.thesis
    if args.out:
        _writable_dir(args.out)
    view = None
    if args.engine == "offline":
        from .core.sim.engine import run_offline

        if args.live:
            from .viewer.feed import run_live

            result, trace, view = run_live(
                scenario,
                args.live_rate,
                args.live_speed,
                sys.stderr,
                web_port=args.live_port,
                grpc_port=args.live_port + 1,
            )
        else:
            result, trace = run_offline(scenario)
        run_dir = None
        if args.out:
            from .analysis.rundir import write_offline_run

            run_dir = write_offline_run(scenario, result, trace, args.out)
    else:
        from .nodes.graph import run_ros_trial

        domain = {"auto": "auto", "env": None}.get(args.domain_id, args.domain_id)
        result, run_dir = run_ros_trial(
            scenario,
            composed=args.composed,
            out=args.out,
            record=not args.no_bag,
            timeout=args.timeout,
            domain_id=domain,
            live=_live_parameters(args),
        )
    if run_dir is not None:
        result["run_dir"] = str(run_dir)
    if view is not None:
        from .viewer.feed import linger

        linger(view, args.live_linger, sys.stderr)
    return result


def _live_parameters(args):
    """The viewer node's parameters for ``trial --engine ros --live`` (None without --live)."""
    if not args.live:
        return None
    from .viewer.live import grpc_address, viewer_url

    print(f"live view: {viewer_url(args.live_port, grpc_address(args.live_port + 1))}", file=sys.stderr, flush=True)
    return {
        "rate": args.live_rate,
        "web_port": args.live_port,
        "grpc_port": args.live_port + 1,
        "linger": args.live_linger,
    }


def _study_member(folder, member):
    """Member ``member``'s scenario of the study in ``folder`` (its spec.yaml) or of a spec file."""
    from pathlib import Path

    from .experiments.study import load_spec

    spec_path = Path(folder) / "spec.yaml" if Path(folder).is_dir() else Path(folder)
    if not spec_path.exists():
        raise QuadFTCError(f"{folder}: not a study folder (no spec.yaml) nor a study spec")
    spec = load_spec(str(spec_path))
    if not 0 <= member < spec.members:
        raise QuadFTCError(f"--member {member}: the study has members 0..{spec.members - 1}")
    keys = [k for k, _, _ in spec.vary]
    print(f"member {member}: {dict(zip(keys, spec.values(member)))}", file=sys.stderr, flush=True)
    return spec.scenario(member)


def cmd_view(args):
    from pathlib import Path

    from .viewer import feed

    where = {"web_port": args.port, "grpc_port": args.port + 1, "serve": not args.no_serve}
    target = Path(args.path)
    if args.no_serve and args.save is None:
        raise QuadFTCError("--no-serve without --save would show and write nothing")
    if args.member is not None:
        save = args.save
        if save == "":  # --save alone: beside the study's folder
            save = str((target if target.is_dir() else target.parent) / f"member_{args.member}.rrd")
        scenario = _study_member(target, args.member)
        _, _, s = feed.run_live(scenario, args.rate, args.speed, sys.stderr, save=save, **where)
    else:
        save = args.save
        if save == "":  # --save alone: beside the bag
            from .analysis.bagio import find_bag

            save = str(Path(find_bag(target)).parent / "view.rrd")
        s = feed.view_run(target, args.rate, args.speed, sys.stderr, save=save, **where)
    feed.linger(s, 0 if args.no_serve else args.linger, sys.stderr)
    return 0


def cmd_trial(args):
    result = run_trial(args)
    if args.json:
        print(dumps(result))
    else:
        print(summary_line(result, getattr(args, "thesis", None)))
        if result.get("run_dir"):
            print(f"run folder: {result['run_dir']}")
    return 0


def cmd_params(args):
    from .nodes.graph import params_file_text

    scenario = load_scenario(args.scenario, _overrides(args))
    from .nodes.specs import detector_parameters, scenario_parameters

    params = scenario_parameters(scenario)
    params["fault_injector"]["scenario"] = args.scenario
    if "fault_detector" not in params:  # a fault_detector started by hand models this vehicle too
        params["fault_detector"] = detector_parameters(scenario)
    print(params_file_text(params), end="")
    return 0


def cmd_reproduce(args):
    from .experiments.reproduction import write_report

    path = write_report(args.out, engine=args.engine, jobs=args.jobs, figures=not args.no_figures)
    print(f"wrote {path}")
    return 0


def cmd_report(args):
    from .analysis.report import report

    metrics, figs = report(args.paths, args.out)
    if args.json:
        print(dumps(metrics))
        return 0
    for m in metrics:
        if m.get("interrupted"):
            print(
                f"{m['label']} ({m['source']}): INTERRUPTED at step {m['steps']} "
                f"(t={m['final_time']:.3f} s): {m['reason']}"
            )
            continue
        print(
            f"{m['label']} ({m['source']}): {m['steps']} steps to t={m['final_time']:.3f} s; final error "
            + final_errors_text(m, units=False)
            + (" DIVERGED" if m["diverged"] else "")
        )
    print(f"figures: {', '.join(str(p) for p in figs.values())}")
    return 0


def cmd_policy(args):
    from .security import policy_xml

    print(policy_xml(), end="")
    return 0


def cmd_bag(args):
    from .analysis.bagio import reindex

    path, count = reindex(args.path)
    print(f"rebuilt {path / 'metadata.yaml'}: {count} messages")
    return 0


def cmd_campaign(args):
    from .experiments.campaign import run_campaign

    results, figures, _ = run_campaign(args.group, engine=args.engine, out=args.out, jobs=args.jobs)
    bad = [n for n, r in results.items() if r["diverged"]]
    print(
        f"{len(results)} scenario(s); summary: {args.out}/summary.md, {args.out}/summary.csv; "
        f"{len(figures)} figure(s) in {args.out}/figures" + (f"; diverged: {', '.join(bad)}" if bad else "")
    )
    return 0


def cmd_tune(args):
    """Gains from the vehicle (core/control/tuning.py): the rule's bounds and the controller section."""
    from .core.control.tuning import tuned_gains

    sc = load_scenario(args.scenario)
    g = tuned_gains(sc.vehicle, sc.control_rate)
    v = sc.vehicle
    print(
        f"{sc.name}: {v.geometry.name}, {v.geometry.count} rotors, mass {v.mass:g} kg, inertia {list(v.inertia)} "
        f"kg m^2, control at {sc.control_rate:g} Hz"
    )
    for line in g["why"]:
        print(f"  {line}")
    r = lambda xs: [round(x, 2) for x in xs]  # noqa: E731
    pos = {k: round(x, 2) for k, x in g["position"].items()}
    print("controller:  # for the scenario file (lyapunov law, reference.mode: position)")
    print(f"  ka: {r(g['ka'])}\n  kb: {r(g['kb'])}\n  position: {{kp: {pos['kp']}, kd: {pos['kd']}, ki: {pos['ki']}}}")
    return 0


def cmd_attainable(args):
    """Which single rotor losses (complete, or to --effectiveness) leave a hover inside the rotor
    limits, with zero moment and with yaw given up: for a preset or a scenario's own vehicle."""
    from .core.control.allocation import hover_margin
    from .core.vehicle.geometry import PRESETS, preset
    from .core.vehicle.params import VehicleParams

    if args.vehicle in PRESETS:
        v = VehicleParams(mass=args.mass)
        n = len(preset(args.vehicle).rotors)
        g = preset(args.vehicle, thrust_min=0.0, thrust_max=args.thrust_max_factor * v.hover_thrust / n)
        what = f"{args.vehicle}: {n} rotors, mass {args.mass} kg"
    else:  # a scenario: its vehicle, geometry and limits as they are
        sc = load_scenario(args.vehicle)
        v, g, n = sc.vehicle, sc.vehicle.geometry, sc.vehicle.geometry.count
        if not g.limited:
            print(f"error: {sc.name}: its rotors have no thrust limits (every hover is attainable)", file=sys.stderr)
            return 2
        what = f"{sc.name} ({g.name}): {n} rotors, mass {v.mass:g} kg"
    lo, hi = g.thrust_limits()
    b_lost = args.effectiveness
    print(
        f"{what}, rotor thrust {min(lo):.3f} .. {max(hi):.3f} N, each rotor in turn at effectiveness "
        f"{b_lost:g}; margin = how far every working rotor can stay from its limits"
    )
    print("rotor  spin  zero-moment hover   hover with yaw given up")

    def text(x):
        if x is None:
            return "not computed"
        x = 0.0 if abs(x) < 1e-9 else x
        return ("no " if x < -1e-9 else "yes") + (f" ({x:+.3f} N)" if x > -1e300 else " (uncontrollable)")

    for r in range(n):
        b = [1.0] * n
        b[r] = b_lost
        m, _ = hover_margin(g, b, v.hover_thrust)
        my, _ = hover_margin(g, b, v.hover_thrust, with_yaw=False)
        print(f"{r + 1:5d}  {g.rotors[r].direction:4s}  {text(m):18s}  {text(my)}")
    if n == 4 and b_lost == 0.0:
        print("a quadrotor that lost a rotor hovers only spinning: controller.recovery {mode: spin} (docs/flight.md)")
    return 0


def cmd_detect(args):
    from .experiments import detection

    if args.roc:
        from pathlib import Path

        folder = Path(args.roc)
        try:
            import pyarrow.parquet as pq

            rows = pq.read_table(folder / "members.parquet").to_pylist()
            curve = detection.operating_curve(rows)
        except (OSError, KeyError) as e:
            print(f"quadftc detect --roc: {folder}: not a finished study of the quad_x_detector_roc kind ({e})",
                  file=sys.stderr)  # fmt: skip
            return 2
        figure = Path(args.figure) if args.figure else folder / "figures" / "operating_curve.png"
        figure.parent.mkdir(parents=True, exist_ok=True)
        detection.operating_figure(curve, figure)
        print(detection.operating_table(curve))
        print(f"figure: {figure}")
        return 0
    if args.isolation:
        import json
        from pathlib import Path

        import pyarrow.parquet as pq

        summaries = []
        for name in args.isolation:
            folder = Path(name)
            try:
                rows = pq.read_table(folder / "members.parquet").to_pylist()
                study = json.loads((folder / "study.json").read_text()).get("name", folder.name)
                summaries.append(detection.isolation(study, rows))
            except (OSError, KeyError, ValueError) as e:
                print(f"quadftc detect --isolation: {folder}: not a finished study of one rotor's fault ({e})",
                      file=sys.stderr)  # fmt: skip
                return 2
        print(detection.isolation_table(summaries))
        return 0
    rows, summary = detection.detector_campaign(runs=args.runs, jobs=args.jobs)
    print(detection.summary_table(summary))
    print()
    print(detection.confusion_table(detection.confusion(rows)))
    if args.figure:
        from pathlib import Path

        Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
        detection.delay_figure(rows, args.figure)
        print(f"figure: {args.figure}")
    return 0


def cmd_fault(args):
    from .nodes.fault_command import send

    code, answer, line = send(args.command, namespace=args.namespace, timeout=args.timeout)
    if args.json and answer is not None:
        print(dumps(answer))
    else:
        print(f"quadftc fault: {line}", file=sys.stdout if code == 0 else sys.stderr)
    return code


def cmd_watch(args):
    from .nodes.watch import watch

    code, _, line = watch(args.namespace, every=args.every, timeout=args.timeout, as_json=args.json)
    if code != 0:
        print(f"quadftc watch: {line}", file=sys.stderr)
    return code


def cmd_compare(args):
    if args.study:
        from pathlib import Path

        from .experiments import comparison

        folder = Path(args.study)
        try:
            import pyarrow.parquet as pq

            rows = pq.read_table(folder / "members.parquet").to_pylist()
            text = comparison.table(rows)
        except (OSError, KeyError, ValueError) as e:
            print(f"quadftc compare --study: {folder}: not a finished comparison study ({e})", file=sys.stderr)
            return 2
        (folder / "comparison.md").write_text(text + "\n")
        print(text)
        print(f"table: {folder / 'comparison.md'}")
        return 0
    from .experiments.detection import comparison, comparison_table

    print(comparison_table(comparison(jobs=args.jobs)))
    return 0


def cmd_study(args):
    from .experiments.study import run_study, summary_text

    try:
        summary = run_study(
            args.spec,
            out=args.out,
            resume=args.resume,
            scheduler=args.scheduler,
            figures=not args.no_figures,
            members=args.members,
        )
    except KeyboardInterrupt:
        again = f"quadftc study {args.spec}" + (f" --out {args.out}" if args.out else "") + " --resume"
        print(f"quadftc: interrupted; the finished chunks are kept: {again} continues", file=sys.stderr)
        return 130
    print(summary_text(summary))
    return 0


def cmd_benchmark(args):
    from .experiments.benchmark import main as bench

    return bench(args.what, args.jobs)


def build_parser():
    p = argparse.ArgumentParser(prog="quadftc", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("scenarios", help="list the named scenarios").set_defaults(func=cmd_scenarios)
    t = sub.add_parser("trial", help="run one scenario")
    t.add_argument("scenario", help="scenario name (see 'quadftc scenarios') or a YAML file")
    t.add_argument("--engine", choices=("offline", "ros"), default="offline")
    t.add_argument("--composed", action="store_true", help="ros engine: all nodes in one process")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.add_argument("--out", help="write a run folder under this directory")
    t.add_argument("--no-bag", action="store_true", help="ros engine: do not record a bag")
    t.add_argument("--duration", type=float, help="override the scenario duration, s")
    t.add_argument("--control-rate", type=float, help="override the control rate, Hz")
    t.add_argument("--timeout", type=_positive, default=600.0, help="ros engine: wall-clock limit, s")
    t.add_argument(
        "--domain-id",
        type=_domain_id,
        default="auto",
        help="ros engine: ROS domain of the trial: auto (a free one of its own, the default: trials "
        "on one domain would hear each other), env (ROS_DOMAIN_ID), or an ID 0..232",
    )
    t.add_argument("--live", action="store_true", help="show the trial in a browser as it runs (needs the live extra)")
    t.add_argument(
        "--live-rate",
        type=_positive,
        default=5.0,
        help="live: samples shown per simulated second (5: what the browser kept up with on 2 cores)",
    )
    t.add_argument(
        "--live-speed",
        type=float,
        default=1.0,
        help="live, offline engine: sim seconds per wall second (1: real time; 0: as fast as it runs)",
    )
    t.add_argument("--live-port", type=_port, default=9090, help="live: the web viewer's port (gRPC: the next one)")
    t.add_argument(
        "--live-linger",
        type=float,
        default=None,
        help="live: keep serving this many s after the trial (default: until Ctrl-C)",
    )
    t.set_defaults(func=cmd_trial)
    v = sub.add_parser("view", help="replay a run folder or bag, or re-run a study member, in a browser")
    v.add_argument("path", help="a run folder (or its bag), or with --member a study folder or spec")
    v.add_argument("--member", type=int, help="re-run this member of the study (0-based)")
    v.add_argument("--rate", type=_positive, default=30.0, help="samples shown per simulated second")
    v.add_argument("--speed", type=float, default=0.0, help="sim seconds per wall second (0: all at once)")
    v.add_argument("--port", type=_port, default=9090, help="the web viewer's port (gRPC: the next one)")
    v.add_argument(
        "--save", nargs="?", const="", default=None, help="also write an .rrd (default: view.rrd beside the bag)"
    )
    v.add_argument("--no-serve", action="store_true", help="only write the .rrd (with --save), serve nothing")
    v.add_argument("--linger", type=float, default=None, help="keep serving this many s (default: until Ctrl-C)")
    v.set_defaults(func=cmd_view)
    pa = sub.add_parser("params", help="print a --params-file for the nodes that runs a scenario")
    pa.add_argument("scenario")
    pa.add_argument("--duration", type=float)
    pa.add_argument("--control-rate", type=float)
    pa.set_defaults(func=cmd_params)
    r = sub.add_parser("reproduce", help="regenerate the thesis reproduction report")
    r.add_argument("--out", default="docs/reproduction.md")
    r.add_argument("--engine", choices=("offline", "ros"), default="offline")
    r.add_argument("--jobs", type=int, default=2)
    r.add_argument("--no-figures", action="store_true")
    r.set_defaults(func=cmd_reproduce)
    rp = sub.add_parser("report", help="metrics and overlay figures from bags or run folders")
    rp.add_argument("paths", nargs="+", help="bag folders or run folders")
    rp.add_argument("--out", default="report", help="folder for the overlay figures")
    rp.add_argument("--json", action="store_true", help="print the metrics as one JSON list")
    rp.set_defaults(func=cmd_report)
    sub.add_parser("policy", help="print the graph's SROS2 access-control policy (XML)").set_defaults(func=cmd_policy)
    bg = sub.add_parser("bag", help="bag tools")
    bgs = bg.add_subparsers(dest="bag_command", required=True)
    ri = bgs.add_parser("reindex", help="rebuild a bag whose metadata.yaml is missing (a recorder that was killed)")
    ri.add_argument("path", help="bag folder or run folder")
    ri.set_defaults(func=cmd_bag)
    c = sub.add_parser("campaign", help="run a group of scenarios with a summary table and figures")
    c.add_argument("group", choices=("ch3", "ch4", "ch5", "ch6", "all", "flight", "frame"))
    c.add_argument("--engine", choices=("offline", "ros"), default="offline")
    c.add_argument("--out", default="runs/campaign")
    c.add_argument("--jobs", type=int, default=2, help="offline engine: parallel processes")
    c.set_defaults(func=cmd_campaign)
    tu = sub.add_parser("tune", help="gains from a scenario's vehicle: inner and outer loop (docs/flight.md)")
    tu.add_argument("scenario", help="scenario name or file (its vehicle, rotor limits, lag and control rate)")
    tu.set_defaults(func=cmd_tune)
    at = sub.add_parser("attainable", help="single rotor losses a vehicle survives in hover (attainable set)")
    at.add_argument("vehicle", help="a geometry preset (e.g. hexa_ppnnpn) or a scenario name or file (its vehicle)")
    at.add_argument(
        "--effectiveness", type=float, default=0.0, help="what is left of the lost rotor (0: failed; 0.5: half)"
    )
    at.add_argument("--mass", type=float, default=0.612, help="a preset's vehicle mass, kg")
    at.add_argument("--thrust-max-factor", type=float, default=2.5, help="a preset's rotor thrust limit / hover share")
    at.set_defaults(func=cmd_attainable)
    dc = sub.add_parser(
        "detect",
        help="the fault detector's campaign: seeded noisy runs per rotor and loss, delay / isolation / false alarms",
    )
    dc.add_argument("--runs", type=_runs, default=200, help="runs per case (16 fault cases and fault free)")
    dc.add_argument("--jobs", type=int, default=2, help="threads of the compiled loop the runs go through")
    dc.add_argument(
        "--roc", metavar="FOLDER", help="instead: the operating curve of a finished quad_x_detector_roc study folder"
    )
    dc.add_argument(
        "--figure",
        metavar="PNG",
        help="write the figure here: the campaign's detection-delay distribution, or with --roc the operating "
        "curve (default FOLDER/figures/operating_curve.png)",
    )
    dc.add_argument(
        "--isolation",
        metavar="FOLDER",
        nargs="+",
        help="instead: first and last verdicts of finished studies of one rotor's fault (quad_x_detector_stuck)",
    )
    dc.set_defaults(func=cmd_detect)
    fc = sub.add_parser(
        "fault",
        help="send one fault command to a running trial's fault injector and print its answer (exit 0 accepted, "
        "2 refused, 1 no injector); the ROS domain is ROS_DOMAIN_ID's",
    )
    fc.add_argument(
        "command", help="the command, JSON or YAML, e.g. '{type: rotor_loss, rotors: [1], effectiveness: 0.5}'"
    )
    fc.add_argument("--namespace", default="", help="the trial's namespace (a vehicle of several), e.g. /uav1")
    fc.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the injector and its answer")
    fc.add_argument("--json", action="store_true", help="print the injector's answer as JSON")
    fc.set_defaults(func=cmd_fault)
    wc = sub.add_parser(
        "watch",
        help="print a running trial (state, error, tilt, thrusts each --every sim s; faults, modes, detections, "
        "the end) until it ends (exit 0; 1 no trial; 2 its state's publishers gone without the end); the ROS "
        "domain is ROS_DOMAIN_ID's",
    )
    wc.add_argument("--namespace", default="", help="the trial's namespace (a vehicle of several), e.g. /uav1")
    wc.add_argument("--every", type=_positive, default=1.0, help="sim seconds between two state lines")
    wc.add_argument(
        "--timeout",
        type=_positive,
        default=10.0,
        help="seconds to wait for a trial to appear, and for a gone one's publishers to come back",
    )
    wc.add_argument("--json", action="store_true", help="one JSON object a line")
    wc.set_defaults(func=cmd_watch)
    cp = sub.add_parser("compare", help="passive vs adaptive vs active FTC on the same faults (a markdown table)")
    cp.add_argument("--jobs", type=int, default=2, help="parallel processes")
    cp.add_argument(
        "--study",
        metavar="FOLDER",
        help="instead: the table of a finished comparison study (config/studies/quad_x_ftc_comparison.yaml), "
        "per fault and scheme with 95%% intervals; also written to FOLDER/comparison.md",
    )
    cp.set_defaults(func=cmd_compare)
    st = sub.add_parser("study", help="a seeded Monte Carlo study from a spec file, on the batch engine")
    st.add_argument("spec", help="the study spec (YAML; see config/studies/)")
    st.add_argument("--out", help="the study folder (default studies/NAME)")
    st.add_argument("--resume", action="store_true", help="continue a study folder: only missing chunks run")
    st.add_argument("--scheduler", help="a Dask scheduler, tcp://HOST:PORT (default: this machine's cores)")
    st.add_argument("--no-figures", action="store_true")
    st.add_argument(
        "--members", type=int, help="run this many members instead of the spec's (a quick look first; 1..10000000)"
    )
    st.set_defaults(func=cmd_study)
    b = sub.add_parser("benchmark", help="print speed figures")
    b.add_argument("--what", choices=("core", "study", "batch", "ros", "all"), default="all")
    b.add_argument("--jobs", type=int, default=1)
    b.set_defaults(func=cmd_benchmark)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except QuadFTCError as exc:
        print(f"quadftc: error: {printable(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("quadftc: interrupted; the run folder's metrics.json says so (interrupted: true)", file=sys.stderr)
        return 130
    except (RuntimeError, OSError) as exc:  # a trial that failed, timed out or could not write
        print(f"quadftc: error: {printable(exc)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
