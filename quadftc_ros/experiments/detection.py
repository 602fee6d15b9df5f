"""Detector campaigns (the batch engine) and the passive / adaptive / active comparison (offline engine).

``detector_campaign``: seeded Monte Carlo runs on a noisy quad_x in hover. Each faulty run loses
one rotor (10%, 20%, 50% or 100%) at a random time; the figures are the detection delay (median, 95th
percentile), how often the first detection names the right rotor, how often the fault is missed
within the window, and the false alarms in fault-free runs of the same length.

``operating_curve``: from a study folder of the shipped ``quad_x_detector_roc`` kind (a threshold
grid, flights without a fault and with small losses): per threshold, false alarms per flight-hour
against the share of losses caught and isolated within the window.

``isolation``: from study folders whose first event is one rotor's fault (the shipped
``quad_x_detector_stuck`` and ``_float``): per study, how often the first verdict and the last
(after the slower test has moved or told it apart) name the right rotor, and the kinds reported.

``comparison``: the same faults flown by the passive controller (fixed gains, told nothing), the
adaptive law (flight tuning, told nothing) and the active scheme (fixed gains, the detector's
beliefs handed to the allocator), with survival, position error, peak tilt and recovery time.
"""

import math
import random
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from ..core.scenario import load_scenario
from ..core.sim.engine import run_offline

BASE = "flight_quad_x_noisy_rotor1_loss50"
WINDOW = 0.6  # s after the fault in which a detection counts
SETTLE = 1.0  # s of hover before the earliest fault
SIZES = (0.9, 0.8, 0.5, 0.0)  # the faulty rotor's effectiveness (0: a failure)


def _hover(seed, events, duration, detector=None):
    """The noisy quad_x hovering where it starts (no climb), sensor noise seeded by ``seed``."""
    base = load_scenario(BASE)
    sensor = dict(base.raw["sensor"], seed=seed)
    over = {
        "duration": duration,
        "events": events,
        "sensor": sensor,
        "detector": detector or {},
        "reference": {"mode": "position", "waypoints": [{"time": 0.0, "position": [0.0, 0.0, 0.0]}]},
        # (the base's level attitude kept: an 'initial' of its own replaces the section, and the
        # default attitude is the thesis' 30 deg upset, which this campaign once flew by mistake)
        "initial": dict(base.raw.get("initial") or {}, position=[0.0, 0.0, 2.0]),
    }
    return load_scenario(BASE, over)


def _case_scenario(case):
    """The scenario of one campaign case and its fault time (None: fault free)."""
    kind, rotor, eff, seed = case
    rng = random.Random(seed * 7919 + rotor * 31 + int(eff * 100))
    t_fault = SETTLE + rng.random()  # uniform in [1, 2) s
    events = []
    if kind == "fault":
        ev = {"time": round(t_fault, 3), "rotors": [rotor]}
        ev.update({"type": "rotor_failure"} if eff == 0 else {"type": "rotor_loss", "effectiveness": eff})
        events.append(ev)
    sc = _hover(seed, events, (round(t_fault, 3) if kind == "fault" else SETTLE + 1.0) + WINDOW)
    return sc, (round(t_fault, 3) if kind == "fault" else None)


def _row(case, fault_time, result):
    kind, rotor, eff, seed = case
    dets = result["detection"]["detections"]
    first = dets[0] if dets else None
    return {"kind": kind, "rotor": rotor, "effectiveness": eff, "seed": seed, "fault_time": fault_time, "first": first}


def run_cases(cases, threads=None):
    """The rows of campaign cases (kind, rotor, effectiveness, seed), flown by the batch engine's
    compiled loop: bit for bit the single-trial engine's (its tests hold them so; a test here
    compares a case of each kind)."""
    from ..batch.engine import run_batch

    built = [_case_scenario(c) for c in cases]
    results = run_batch([sc for sc, _ in built], lanes=False, threads=threads)
    return [_row(c, t, res) for c, (_, t), res in zip(cases, built, results)]


def detector_campaign(runs=200, jobs=2, progress=True, chunk=400):
    """The campaign's rows (one per run) and its summary per case; ``jobs``: the compiled loop's
    threads. In chunks, for the progress line."""
    cases = [("fault", r, e, s) for e in SIZES for r in (1, 2, 3, 4) for s in range(runs)]
    cases += [("free", 0, 1.0, s) for s in range(runs)]
    rows = []
    t0 = time.perf_counter()
    for a in range(0, len(cases), chunk):
        rows += run_cases(cases[a : a + chunk], threads=jobs)
        if progress:
            rate = len(rows) / (time.perf_counter() - t0)
            print(f"\r{len(rows)}/{len(cases)} runs, {rate:.1f}/s", end="", file=sys.stderr, flush=True)
    if progress:
        print(file=sys.stderr)
    return rows, summarise(rows)


def _verdict(row):
    """A faulty run's first detection: "none" (no detection within the window after the fault),
    "before" (one before the fault: a false alarm) or "within", and its delay (s; None unless within)."""
    d = row["first"]
    if d is None or d["time"] > row["fault_time"] + WINDOW:
        return "none", None
    if d["time"] < row["fault_time"]:
        return "before", None
    return "within", d["time"] - row["fault_time"]


def summarise(rows):
    out = []
    for eff in SIZES:
        for rotor in (1, 2, 3, 4):
            rs = [r for r in rows if r["kind"] == "fault" and r["rotor"] == rotor and r["effectiveness"] == eff]
            if not rs:
                continue
            delays, correct, missed, early = [], 0, 0, 0
            for r in rs:
                verdict, delay = _verdict(r)
                if verdict == "none":
                    missed += 1
                elif verdict == "before":
                    early += 1  # a false alarm before the fault
                else:
                    delays.append(delay)
                    correct += r["first"]["rotor"] == rotor
            out.append(
                {
                    "case": f"rotor {rotor} at {eff:.0%}" if eff else f"rotor {rotor} failed",
                    "runs": len(rs),
                    "delay_median_ms": 1e3 * statistics.median(delays) if delays else math.nan,
                    "delay_p95_ms": 1e3 * _quantile(delays, 0.95) if delays else math.nan,
                    "isolated": correct / len(rs),
                    "missed": missed / len(rs),
                    "alarm_before_fault": early / len(rs),
                }
            )
    free = [r for r in rows if r["kind"] == "free"]
    if free:
        alarms = sum(r["first"] is not None for r in free)
        out.append({"case": "fault free", "runs": len(free), "false_alarms": alarms / len(free)})
    return out


def _quantile(xs, q):
    xs = sorted(xs)
    k = (len(xs) - 1) * q
    lo = math.floor(k)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def summary_table(summary):
    lines = [
        "| case | runs | detection delay, median | 95th percentile | isolated correctly | missed | false alarm |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        if s["case"] == "fault free":
            lines.append(f"| fault free | {s['runs']} | - | - | - | - | {s['false_alarms']:.1%} |")
        else:
            lines.append(
                f"| {s['case']} | {s['runs']} | {s['delay_median_ms']:.0f} ms | {s['delay_p95_ms']:.0f} ms | "
                f"{s['isolated']:.1%} | {s['missed']:.1%} | {s['alarm_before_fault']:.1%} before the fault |"
            )
    return "\n".join(lines)


def confusion(rows):
    """The isolation confusion matrix of a campaign's faulty runs, every fault size pooled: for
    each true rotor, how many first detections named each rotor within the window, how many runs
    had none within it, and how many had one before the fault."""
    out = {}
    for r in rows:
        if r["kind"] != "fault":
            continue
        cell = out.setdefault(r["rotor"], {"named": {}, "none": 0, "before": 0, "runs": 0})
        cell["runs"] += 1
        verdict, _ = _verdict(r)
        if verdict == "within":
            named = r["first"]["rotor"]
            cell["named"][named] = cell["named"].get(named, 0) + 1
        else:
            cell[verdict] += 1
    return dict(sorted(out.items()))


def confusion_table(conf):
    named = sorted({k for c in conf.values() for k in c["named"]} | set(conf))
    lines = [
        "| rotor at fault | runs | "
        + " | ".join(f"named {k}" for k in named)
        + " | none within the window | before the fault |",
        "|---|---|" + "---|" * len(named) + "---|---|",
    ]
    for rotor, c in conf.items():
        cells = " | ".join(str(c["named"].get(k, 0)) for k in named)
        lines.append(f"| {rotor} | {c['runs']} | {cells} | {c['none']} | {c['before']} |")
    return "\n".join(lines)


def delays_by_size(rows):
    """Per fault size (the faulty rotor's effectiveness), the sorted delays (s) of the runs whose
    first detection came within the window and named the right rotor; and how many runs."""
    out = {}
    for eff in SIZES:
        rs = [r for r in rows if r["kind"] == "fault" and r["effectiveness"] == eff]
        if rs:
            verdicts = [(_verdict(r), r) for r in rs]
            ok = [delay for (v, delay), r in verdicts if v == "within" and r["first"]["rotor"] == r["rotor"]]
            out[eff] = (sorted(ok), len(rs))
    return out


def delay_figure(rows, path):
    """The detection-delay distribution: per fault size, the share of runs caught and isolated
    right within each delay (an empirical distribution function; it ends below 100% by what was
    missed or misnamed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for eff, (ds, n) in delays_by_size(rows).items():
        label = f"{1 - eff:.0%} loss" if eff else "failure"
        # a step per run caught: at each delay the share rises from i / n to (i + 1) / n
        xs = [0.0] + [1e3 * d for d in ds for _ in (0, 1)] + [1e3 * WINDOW]
        ys = [0.0] + [100 * j / n for i in range(len(ds)) for j in (i, i + 1)] + [100 * len(ds) / n]
        ax.plot(xs, ys, label=f"{label} ({n} runs)")
    ax.set_xlabel("detection delay, ms (the right rotor named)")
    ax.set_ylabel("% of runs")
    ax.set_xlim(0, 200)
    ax.set_ylim(0, 102)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title("fault detector: detection delay in hover (quadftc detect)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- the operating curve: threshold against false alarms and losses caught ------------------------
ROC_WINDOW = 0.5  # s after the fault in which a detection counts


def operating_curve(rows, threshold_key="detector.glr_threshold", fault_key="events[2]"):
    """Per threshold of a study's members (rows: dicts of members.parquet): false alarms (a
    detection in a flight without a fault, or before its fault) per flight-hour of flight without
    a fault, and per loss size the share caught within ROC_WINDOW naming the right rotor, and the
    median delay. A fault of effectiveness 1 is no fault."""
    eff_key, rotor_key, time_key = f"{fault_key}.effectiveness", f"{fault_key}.rotors", f"{fault_key}.time"
    out = []
    for h in sorted({r[threshold_key] for r in rows}):
        mine = [r for r in rows if r[threshold_key] == h]
        alarms, clean = 0, 0.0  # false alarms, and seconds of flight without a fault
        sizes = {}
        for r in mine:
            faulty = r[eff_key] < 1.0
            until = r[time_key] if faulty else r["final_time"]
            clean += min(until, r["final_time"])
            t = r["first_detection_time"]
            if r["detections"] and t < until:
                alarms += 1
            elif faulty:
                caught = bool(r["detections"]) and t - r[time_key] <= ROC_WINDOW
                right = caught and str(r["first_detection_rotor"]) in str(r[rotor_key])
                sizes.setdefault(1.0 - r[eff_key], []).append((right, t - r[time_key] if caught else math.nan))
        row = {"threshold": h, "false_alarms": alarms, "hours_without_fault": clean / 3600.0}
        row["false_alarms_per_hour"] = alarms / row["hours_without_fault"] if clean else math.nan
        row["losses"] = {
            round(size, 6): {
                "flights": len(v),
                "caught_and_isolated": sum(ok for ok, _ in v) / len(v),
                "delay_median_ms": 1e3 * statistics.median([d for ok, d in v if ok])
                if any(ok for ok, _ in v)
                else math.nan,
            }
            for size, v in sorted(sizes.items())
        }
        out.append(row)
    return out


def operating_table(curve):
    sizes = sorted({s for row in curve for s in row["losses"]})
    head = "| threshold | false alarms (per flight-hour) | " + " | ".join(
        f"{s:.0%} loss: caught and isolated within {ROC_WINDOW:g} s, median delay" for s in sizes
    )
    lines = [head + " |", "|---|---|" + "---|" * len(sizes)]
    for row in curve:
        cells = [f"{row['threshold']:g}", f"{row['false_alarms']} in {row['hours_without_fault']:.2f} h "
                 f"({row['false_alarms_per_hour']:.2f}/h)"]  # fmt: skip
        for s in sizes:
            x = row["losses"].get(s)
            cells.append(
                f"{x['caught_and_isolated']:.1%} of {x['flights']}, {x['delay_median_ms']:.0f} ms" if x else "-"
            )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def operating_figure(curve, path):
    """Against the threshold (log scale): the share of losses caught and isolated, one line per
    loss size, and the false alarms per flight-hour (right axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    hs = [row["threshold"] for row in curve]
    for s in sorted({s for row in curve for s in row["losses"]}):
        ys = [100 * row["losses"][s]["caught_and_isolated"] if s in row["losses"] else math.nan for row in curve]
        ax.plot(hs, ys, "o-", label=f"{s:.0%} loss caught and isolated within {ROC_WINDOW:g} s")
    ax.set_xscale("log")
    ax.set_xticks(hs, [f"{h:g}" for h in hs])
    ax.minorticks_off()
    ax.set_xlabel("glr_threshold")
    ax.set_ylabel("%")
    ax.set_ylim(0, 105)
    ax.grid(True, alpha=0.3)
    fa = ax.twinx()
    fa.plot(hs, [row["false_alarms_per_hour"] for row in curve], "s--", color="tab:red", label="false alarms")
    fa.set_ylabel("false alarms per flight-hour", color="tab:red")
    fa.set_ylim(bottom=0)
    lines = ax.get_legend_handles_labels()[0] + fa.get_legend_handles_labels()[0]
    ax.legend(lines, [ln.get_label() for ln in lines], loc="lower left", fontsize=8)
    ax.set_title("fault detector: the residual test's threshold")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- passive / adaptive / active on the same faults ------------------------------------------------
ADAPTIVE = {  # the flight tuning of flight_quad_x_adaptive_channel_loss50
    "type": "adaptive",
    "c1": [2.0, 15.0, 15.0, 15.0],
    "c2": [4.0, 15.0, 15.0, 15.0],
    "gamma": [0.5, 0.0005, 0.0005, 0.0005],
    "alpha_initial": [1.0, 1.0, 1.0, 1.0],
    "alpha_min": 0.5,
    "alpha_max": 5.0,
    "freeze_on_saturation": True,
}
SCHEMES = ("passive", "adaptive", "active")
VEHICLES = {"quad_x": BASE, "hexa_ppnnpn": "flight_hexa_ppnnpn_rotor1_failure"}
RECOVERED = 0.1  # m: recovered once the position error stays below this
SURVIVED = 1.0  # m: survived = not diverged and within this of the setpoint at the end


def isolation(name, rows, fault_key="events[0]"):
    """One study's row of the isolation table (rows: dicts of members.parquet): flights, verdicts
    before the fault, missed, first and last verdict naming the faulty rotor, the last verdict's
    kinds and its median time after the fault."""
    rotor_key, time_key = f"{fault_key}.rotors", f"{fault_key}.time"
    early = [r for r in rows if r["detections"] and r["first_detection_time"] < r[time_key]]
    found = [r for r in rows if r["detections"] and r not in early]
    kinds = {}
    for r in found:
        kinds[r["last_detection_kind"]] = kinds.get(r["last_detection_kind"], 0) + 1

    def right(r, col):
        return str(r[col]) in str(r[rotor_key])

    last = [r["last_detection_time"] - r[time_key] for r in found if right(r, "last_detection_rotor")]
    return {
        "study": name,
        "flights": len(rows),
        "before_the_fault": len(early),
        "missed": len(rows) - len(found) - len(early),
        "first_right": sum(right(r, "first_detection_rotor") for r in found),
        "last_right": sum(right(r, "last_detection_rotor") for r in found),
        "last_kinds": dict(sorted(kinds.items())),
        "last_median_s": statistics.median(last) if last else math.nan,
        "diverged": sum(bool(r["diverged"]) for r in rows),
    }


def isolation_table(summaries):
    head = (
        "| study | flights | first verdict: right rotor | last verdict: right rotor | last verdict's kind "
        "| its time after the fault, median | missed | before the fault |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for s in summaries:
        n = s["flights"] or 1
        kinds = ", ".join(f"{k} {v}" for k, v in s["last_kinds"].items()) or "-"
        lines.append(
            f"| {s['study']} | {s['flights']} | {s['first_right']} ({s['first_right'] / n:.1%}) "
            f"| {s['last_right']} ({s['last_right'] / n:.1%}) | {kinds} | {s['last_median_s']:.2f} s "
            f"| {s['missed']} | {s['before_the_fault']} |"
        )
    return "\n".join(lines)


def comparison_faults():
    """(label, events) of the comparison: rotor 1 silent at 5 s."""
    r = {"time": 5.0, "rotors": [1]}
    faults = [
        (f"{int(round(100 * (1 - e)))}% loss", [{**r, "type": "rotor_loss", "effectiveness": e}])
        for e in (0.7, 0.5, 0.2)
    ]
    faults.append(("failure (100%)", [{**r, "type": "rotor_failure"}]))
    faults.append(("stuck at its thrust", [{**r, "type": "rotor_stuck"}]))
    faults.append(("float 0..1 N", [{**r, "type": "rotor_float", "low": 0.0, "high": 1.0, "seed": 1}]))
    inner = {"type": "rotor_failure", "rotors": [1]}
    faults.append(
        (
            "intermittent failure",
            [{"time": 5.0, "type": "intermittent", "fault": inner, "period": 1.0, "duty": 0.5, "until": 15.0}],
        )
    )
    return faults


def _compare_one(case):
    vehicle, label, events, scheme = case
    base = load_scenario(VEHICLES[vehicle])
    ctrl = dict(base.raw["controller"])
    position = ctrl.get("position")
    if scheme == "adaptive":
        ctrl = dict(ADAPTIVE, position=position)
    ctrl["fault_source"] = "detector" if scheme == "active" else "none"
    over = {"duration": 20.0, "events": events, "controller": ctrl, "sensor": dict(load_scenario(BASE).raw["sensor"])}
    if scheme == "active":
        over["detector"] = {}
    sc = load_scenario(VEHICLES[vehicle], over)
    result, trace = run_offline(sc)
    pos = result["position"]
    err = [
        math.dist(
            (trace["x"][k], trace["y"][k], trace["z"][k]), (trace["x_ref"][k], trace["y_ref"][k], trace["z_ref"][k])
        )
        for k in range(len(trace))
    ]
    k0 = int(5.0 * sc.control_rate)
    recover = None
    if not result["diverged"] and len(err) > k0:
        last_bad = max((k for k in range(k0, len(err)) if err[k] >= RECOVERED), default=None)
        if last_bad is None:
            recover = 0.0
        elif last_bad < len(err) - 1:
            recover = (last_bad + 1) / sc.control_rate - 5.0
    survived = not result["diverged"] and pos["final_error_m"] < SURVIVED
    return {
        "vehicle": vehicle,
        "fault": label,
        "scheme": scheme,
        "survived": survived,
        "diverged": result["diverged"],
        "peak_error_m": pos["peak_error_after_fault_m"],
        "final_error_m": pos["final_error_m"],
        "peak_tilt_deg": pos["peak_tilt_deg"],
        "recover_s": recover,
        "detections": (result.get("detection") or {}).get("detections"),
    }


def comparison(jobs=2):
    cases = [(v, label, ev, s) for v in VEHICLES for label, ev in comparison_faults() for s in SCHEMES]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(_compare_one, cases))


def comparison_table(rows):
    lines = [
        "| vehicle | fault (rotor 1, silent, 5 s) | scheme | survived | peak position error | at 20 s | peak tilt "
        "| back within 0.1 m after |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        surv = "yes" if r["survived"] else ("no: diverged" if r["diverged"] else "no")
        if r["diverged"]:
            rec = "-"
        elif r["recover_s"] is None:
            rec = "not by 20 s"
        elif r["recover_s"] == 0.0:
            rec = "never left it"
        else:
            rec = f"{r['recover_s']:.2f} s"
        peak = "-" if r["diverged"] else f"{r['peak_error_m']:.3f} m"
        final = "-" if r["diverged"] else f"{r['final_error_m']:.3f} m"
        tilt = f"{r['peak_tilt_deg']:.1f} deg"
        lines.append(f"| {r['vehicle']} | {r['fault']} | {r['scheme']} | {surv} | {peak} | {final} | {tilt} | {rec} |")
    return "\n".join(lines)
