"""Campaigns: a group of scenarios on either engine, with a progress bar, a summary table
(markdown and CSV) beside the thesis' values with the 5% criterion, and overlay figures."""

import csv
import io
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..core.jsonutil import dumps
from ..core.paramspec import CHANNELS
from ..core.scenario import list_scenarios, load_scenario

GROUPS = ("ch3", "ch4", "ch5", "ch6", "all", "flight", "frame")

# Overlay figures in the thesis' arrangement: (file stem, title, [(label, scenario)]).
OVERLAYS = [
    (
        "ch3_gains_compare",
        "Ch. 3: gains 1 & 3 vs 5 & 30, no uncertainty (Fig. 3-5, 3-6)",
        [("ka=1, kb=3", "ch3_gains_1_3_nominal"), ("ka=5, kb=30", "ch3_gains_5_30_nominal")],
    ),
    *[
        (
            f"ch3_gains_{g}_uncertainty",
            f"Ch. 3: uncertainty with gains {g.replace('_', ' & ')} (Fig. {'3-7, 3-8' if g == '1_3' else '3-9, 3-10'})",
            [
                ("no uncertainty", f"ch3_gains_{g}_nominal"),
                ("50% uncertainty", f"ch3_gains_{g}_uncertainty50"),
                ("80% uncertainty", f"ch3_gains_{g}_uncertainty80"),
            ],
        )
        for g in ("1_3", "5_30")
    ],
    *[
        (
            f"ch4_{key}",
            f"Ch. 4: {what}, fault free / 50% / 80% loss at 10 s",
            [("fault free", "ch4_fault_free"), ("50% loss", f"ch4_{key}_loss50"), ("80% loss", f"ch4_{key}_loss80")],
        )
        for key, what in (
            ("rotors_1234", "all four rotors"),
            ("rotor_1", "rotor 1"),
            ("rotor_2", "rotor 2"),
            ("rotor_3", "rotor 3"),
            ("rotor_4", "rotor 4"),
            ("rotors_14", "rotors 1 & 4"),
            ("rotors_23", "rotors 2 & 3"),
            ("rotors_34", "rotors 3 & 4"),
            ("rotors_234", "rotors 2, 3 & 4"),
        )
    ],
    (
        "ch5_adaptive_loss",
        "Ch. 5: adaptive controller, fault free / 50% / 80% loss at 5 s (Fig. 5-7)",
        [
            ("fault free", "ch5_adaptive_nominal"),
            ("50% loss", "ch5_adaptive_loss50"),
            ("80% loss", "ch5_adaptive_loss80"),
        ],
    ),
    (
        "ch5_fixed_vs_adaptive",
        "Ch. 5: 80% loss at 5 s, fixed gains 5 & 30 vs adaptive (Fig. 5-8)",
        # the thesis' styles: adaptive solid, fixed gains dotted
        [("adaptive", "ch5_adaptive_loss80"), ("fixed gains 5 & 30", "ch5_fixed_loss80", "dotted")],
    ),
    (
        "ch5_adaptive_uncertainty",
        "Ch. 5: adaptive controller under uncertainty at 5 s (Fig. 5-6)",
        [
            ("no uncertainty", "ch5_adaptive_nominal"),
            ("50% uncertainty", "ch5_adaptive_uncertainty50"),
            ("80% uncertainty", "ch5_adaptive_uncertainty80"),
        ],
    ),
    (
        "ch6_batteries",
        "Ch. 6: Qball-X4 altitude hold, battery conditions without compensation (Fig. 6-3, 6-7, 6-11)",
        [("full", "ch6_battery_full"), ("stable", "ch6_battery_stable"), ("low", "ch6_battery_low")],
    ),
    (
        "ch6_batteries_compensated",
        "Ch. 6: Qball-X4 altitude hold, with voltage compensation",
        [
            ("full", "ch6_battery_full_compensated"),
            ("stable", "ch6_battery_stable_compensated"),
            ("low", "ch6_battery_low_compensated"),
        ],
    ),
    (
        "ch5_adaptive_combined",
        "Ch. 5: 80% loss with uncertainty at 5 s (Fig. 5-9)",
        [
            ("80% loss", "ch5_adaptive_loss80"),
            ("+ 50% uncertainty", "ch5_adaptive_loss80_uncertainty50"),
            ("+ 80% uncertainty", "ch5_adaptive_loss80_uncertainty80"),
        ],
    ),
]


def group_scenarios(group):
    if group not in GROUPS:
        raise ValueError(f"group must be one of {', '.join(GROUPS)}")
    names = list(list_scenarios())
    return [n for n in names if group == "all" and n[:3] in ("ch3", "ch4", "ch5", "ch6") or n.startswith(group + "_")]


class Progress:
    """A one-line progress bar on stderr (a plain line per item when stderr is not a terminal)."""

    def __init__(self, total, stream=sys.stderr, width=30):
        self.total, self.stream, self.width = total, stream, width
        self.done = 0
        self.t0 = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def step(self, label):
        self.done += 1
        frac = self.done / max(1, self.total)
        bar = "#" * int(frac * self.width) + "." * (self.width - int(frac * self.width))
        el = time.perf_counter() - self.t0
        eta = el / frac - el if frac else 0.0
        line = f"[{bar}] {self.done}/{self.total} {label} ({el:.0f} s, ~{eta:.0f} s left)"
        if self.tty:
            self.stream.write("\r" + line.ljust(110)[:110])
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def _run_offline(name):
    from ..analysis.figures import series
    from ..core.sim.engine import run_offline

    result, trace = run_offline(load_scenario(name))
    return result, series(trace)


def _run_ros(name, out):
    from ..analysis.figures import series
    from ..nodes.graph import run_ros_trial

    traces = []
    result, _ = run_ros_trial(load_scenario(name), out=out, traces=traces)  # the bag is read once
    return result, series(traces[0])


def run_campaign(group, engine="offline", out="runs/campaign", jobs=2, names=None, progress=True):
    """Run the scenarios; write summary.md, summary.csv, results.json and figures/ under out."""
    names = names or group_scenarios(group)
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    bar = Progress(len(names)) if progress else None
    results, series = {}, {}
    if engine == "offline" and jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            for name, (r, s) in zip(names, pool.map(_run_offline, names)):
                results[name], series[name] = r, s
                if bar:
                    bar.step(name)
    else:
        for name in names:
            r, s = _run_offline(name) if engine == "offline" else _run_ros(name, out / "runs")
            results[name], series[name] = r, s
            if bar:
                bar.step(name)
    figures = overlay_figures(series, out / "figures")
    (out / "results.json").write_text(dumps(results, indent=1))
    rows = summary_rows(results)
    (out / "summary.csv").write_text(summary_csv(rows))
    (out / "summary.md").write_text(summary_markdown(rows, engine))
    flown = {n: r for n, r in results.items() if r.get("position")}
    if flown:
        figures.update(flight_figures(flown, series, out / "figures"))
        (out / "flight.md").write_text(flight_markdown(flown, engine))
    return results, figures, series


def flight_figures(flown, series, fig_dir):
    """One flight figure per position-controlled trial (path, position error, rotor thrust with its
    limits, rotors at a limit), as a run folder's flight.png."""
    import math

    from ..analysis.figures import flight_figure

    made = {}
    for name in flown:
        sc = load_scenario(name)
        lo, hi = sc.vehicle.geometry.thrust_limits()
        limits = sorted({x for x in (*lo, *hi) if math.isfinite(x)})
        faults = sorted({e.time for e in sc.schedule.events})
        made[name + "_flight"] = flight_figure(series[name], fig_dir / f"{name}.png", limits, faults, name)
    return made


def flight_markdown(results, engine):
    """The position-controlled trials: survived or not (and why), distance to the setpoint, tilt."""

    def num(x, f):
        return "-" if x is None else format(x, f)

    lines = [
        f"Position-controlled trials ({engine} engine). Position error = distance to the setpoint; each name links "
        "its figure (path, position error, rotor thrust with its limits, rotors at a limit).",
        "",
        "| scenario | survived | peak position error after the fault [m] | at the end [m] | peak tilt [deg] |",
        "|---|---|---|---|---|",
    ]
    for name, r in results.items():
        p = r["position"]
        ok = "no: " + str(r["divergence_reason"]) + f" at {r['final_time']:.2f} s" if r["diverged"] else "yes"
        lines.append(
            f"| [`{name}`](figures/{name}.png) | {ok} | {num(p['peak_error_after_fault_m'], '.3f')} | "
            f"{num(p['final_error_m'], '.4f')} | {num(p['peak_tilt_deg'], '.1f')} |"
        )
    return "\n".join(lines) + "\n"


def overlay_figures(series, fig_dir):
    from ..analysis.figures import altitude_figure, attitude_figure

    made = {}
    for stem, title, runs in OVERLAYS:
        avail = [(label, series[name], *style) for label, name, *style in runs if name in series]
        if len(avail) < 2:
            continue
        faults = (
            [10.0] if stem.startswith("ch4") else [] if stem.endswith("compare") or stem.startswith("ch6") else [5.0]
        )
        made[stem + "_altitude"] = altitude_figure(avail, fig_dir / f"{stem}_altitude.png", faults, title)
        made[stem + "_attitude"] = attitude_figure(avail, fig_dir / f"{stem}_attitude.png", faults, title)
    return made


def summary_rows(results):
    rows = []
    for name, r in results.items():
        sc = load_scenario(name)
        thesis = (sc.thesis or {}).get("final_error") or {}
        row = {"scenario": name, "source": (sc.thesis or {}).get("source", ""), "diverged": r["diverged"]}
        for ch in CHANNELS:
            row[f"{ch}_ours"] = r["final_error"][ch]
            row[f"{ch}_thesis"] = thesis.get(ch)
            row[f"{ch}_meets_5pct"] = r["meets_5pct"][ch]
        rows.append(row)
    return rows


def summary_csv(rows):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]) if rows else ["scenario"])
    w.writeheader()
    for row in rows:
        w.writerow(row)
    return buf.getvalue()


def fmt(v, digits=4):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e4):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


def summary_markdown(rows, engine):
    lines = [
        f"# Campaign summary ({engine} engine)",
        "",
        "Final error = reference - actual at the end of the trial (z in m, angles in deg); "
        "(!) marks a value outside the 5% criterion (0.05 x 4 m, 0.05 x 10 deg for Ch. 3-5).",
        "",
        "| scenario | thesis source | z ours | z thesis | roll ours | roll thesis | pitch ours | pitch thesis "
        "| yaw ours | yaw thesis |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [r["scenario"] + (" (diverged)" if r["diverged"] else ""), r["source"]]
        for ch in CHANNELS:
            mark = "" if r[f"{ch}_meets_5pct"] else " (!)"
            cells += [fmt(r[f"{ch}_ours"]) + mark, fmt(r[f"{ch}_thesis"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
