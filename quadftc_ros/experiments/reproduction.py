"""The reproduction report: every thesis table cell beside ours, the Ch. 5 claims, the adaptive
law's step sensitivity, and a note on each difference. Regenerated from a campaign:

    quadftc reproduce            (writes docs/reproduction.md and docs/figures/)
"""

import math
import shutil
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..core.scenario import load_scenario
from ..core.sim.engine import run_offline
from .campaign import fmt, run_campaign

G = 9.81
CH = ("roll", "pitch", "yaw", "z")
ROTOR_TABLES = [
    ("4-3", "rotor_1", "actuator 1"),
    ("4-4", "rotor_2", "actuator 2"),
    ("4-5", "rotor_3", "actuator 3"),
    ("4-6", "rotor_4", "actuator 4"),
    ("4-7", "rotors_14", "actuators 1 & 4"),
    ("4-8", "rotors_23", "actuators 2 & 3"),
    ("4-9", "rotors_34", "actuators 3 & 4"),
    ("4-10", "rotors_234", "actuators 2, 3 & 4"),
]
STEP_RATES = (1000.0, 2000.0, 2500.0, 4000.0, 5000.0, 10000.0)


def e_ss(beta, ka, kb):
    return G * (1.0 / beta - 1.0) / (1.0 + ka * kb)


def harmonic(bs):
    return len(bs) / sum(1.0 / b for b in bs)


def _thesis(name):
    return (load_scenario(name).thesis or {}).get("final_error", {})


def _row(label, name, results, extra=None):
    r = results[name]
    th = _thesis(name)
    cells = [label]
    for ch in CH:
        ours = r["final_error"][ch]
        # a trial that lost its attitude is marked in its row, not cell by cell (its cells are read at
        # the instant of divergence, where a criterion of the steady state means nothing)
        mark = "" if r["meets_5pct"][ch] or r["diverged"] else " (!)"
        cells.append(f"{fmt(th.get(ch))} / {fmt(ours)}{mark}")
    if extra is not None:
        cells.append(extra)
    if r["diverged"]:
        cells[0] += f" — diverged at {r['final_time']:.2f} s ({r['divergence_reason']})"
    return "| " + " | ".join(cells) + " |"


def _header(extra=None):
    cols = [
        "case",
        "roll [deg] thesis / ours",
        "pitch [deg] thesis / ours",
        "yaw [deg] thesis / ours",
        "z [m] thesis / ours",
    ] + ([extra] if extra else [])
    return ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]


def _printed(name):
    r, _ = run_offline(load_scenario(name, {"uncertainty_reading": "printed"}))
    return name, r


def _step(rate):
    r, tr = run_offline(load_scenario("ch5_adaptive_loss80", {"control_rate": rate}))
    return rate, r, max(tr["thrust"]), max(tr["alpha1"])


def write_report(out="docs/reproduction.md", engine="offline", jobs=2, figures=True):
    out = Path(out)
    work = out.parent / "campaign"
    results, figs, series = run_campaign("all", engine=engine, out=work, jobs=jobs, names=_all_names())
    ch3 = [f"ch3_gains_{g}_uncertainty{p}" for g in ("1_3", "5_30") for p in (50, 80)]
    with ProcessPoolExecutor(max(1, jobs)) as pool:
        printed = dict(pool.map(_printed, ch3))
        steps = list(pool.map(_step, STEP_RATES))
    fig_dir = out.parent / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    if figures:
        for p in figs.values():
            shutil.copy(p, fig_dir / Path(p).name)
    shutil.rmtree(work / "figures", ignore_errors=True)
    out.write_text(render(results, printed, steps, figs if figures else {}, engine, series))
    return out


def _all_names():
    from .campaign import group_scenarios

    return group_scenarios("all")


def _mean(xs):
    xs = [x for x in xs if x == x]
    return sum(xs) / len(xs) if xs else float("nan")


def render_ch6(w, results, series):
    w("## Chapter 6: the Qball-X4 and its battery")
    w("")
    w(
        "Altitude hold at z_r = 0.4 m from the floor, ka = 1.8, kb = 0.9, PWM-commanded rotors "
        "(F = K(V) omega/(s + omega) u, K(V) = 120 N (V/11.3 V)^2, omega = 15 rad/s), a 3-cell LiPo "
        "(2 x 2500 mAh, 0.02 ohm) whose voltage sets the thrust per unit PWM. Battery presets are terminal "
        "voltages at hover: full 12.2 V with 0.25 V ripple, stable 11.3 V, low 10.9 V. 'Compensated': the "
        "mapper scales PWM by the measured voltage."
    )
    w("")
    w(
        "| scenario | rise time [s] | peak [m] | lowest after peak [m] | steady-state error [%] | mean voltage [V] "
        "| mean equivalent effectiveness |"
    )
    w("|---|---|---|---|---|---|---|")
    for name in sorted(n for n in results if n.startswith("ch6")):
        st = results[name].get("altitude_step") or {}
        s = series.get(name, {})
        w(
            f"| {name} | {fmt(st.get('rise_time'))} | {fmt(st.get('peak'))} | {fmt(st.get('lowest_after_peak'))} | "
            f"{fmt(st.get('steady_state_error_pct'))} | {fmt(_mean(s.get('voltage', [])))} | "
            f"{fmt(_mean(s.get('beq1', [])))} |"
        )
    w("")
    w(
        "Thesis (Sec. 6.2): stable battery: rise time about 3 s, peak 0.4091 m (2.2%), lowest after it "
        "0.3869 m (3.2%); low battery (10.9 V): steady-state error 7.5%; full charge: larger overshoot and a "
        "long time to settle."
    )
    w("")
    w("**Notes.**")
    w("")
    w(
        "- The ordering reproduces in part: without compensation the low battery gives a much larger altitude "
        f"error than the stable one, and compensation removes the difference. {_full_battery(results)} The "
        "magnitudes do not: with ka kb = 1.62 the fixed law has e_ss = g (1/b - 1)/(1 + ka kb) = 3.7 m x "
        "(1/b - 1), so a 1% thrust deficit costs 3.7 cm (9% of 0.4 m). The thesis' 2.2-7.5% therefore needs "
        "the thrust per unit PWM to be right within about 0.25-0.8%; the equivalent effectiveness of a "
        "10.9 V battery under the V^2 law is far lower. The thesis does not say how the Qball's software "
        "scales thrust with voltage."
    )
    w(
        "- Rise time: ours about 1.5 s (the loop s^2 + 2.7 s + 2.62 with a 15 rad/s rotor lag); the thesis "
        "measured about 3 s on the vehicle (sensor and radio delays, not modelled here)."
    )
    w(
        "- V_nom = 11.3 V (where K applies) is set to the stable preset because the thesis treats that "
        "condition as the healthy one; it is a configurable assumption (`motor.nominal_voltage`)."
    )
    w(
        "- **This package's assumptions, not the thesis' values**: the 12.2 V (full) and 11.3 V (stable) presets, "
        "the voltage ripple and measurement noise, the open-circuit voltage curve of the battery model and its "
        "current draw of 0.6 A per N^1.5 of thrust have no source in the thesis (which gives only the 10.9 V of "
        "the low battery); they are chosen to be plausible for a 3-cell LiPo and can be changed (`battery.*`)."
    )
    w("")


def _full_battery(results):
    """What the full-charge run does, from its numbers (the thesis says it overshoots)."""
    r = results.get("ch6_battery_full")
    st = (r or {}).get("altitude_step") or {}
    if not st:
        return ""
    final = 0.4 * (1 - st["steady_state_error_pct"] / 100) if st.get("steady_state_error_pct") is not None else None
    if final is None or st.get("peak") is None:
        return ""
    return (
        f"The full battery climbs to {fmt(st['peak'])} m and settles at {fmt(final)} m (steady-state error "
        f"{fmt(st['steady_state_error_pct'])}%): mostly an offset above the 0.4 m reference, with "
        f"{fmt(st['peak'] - final)} m of transient over its own final value; the thesis describes a larger "
        "overshoot and a long settling instead."
    )


def render(results, printed, steps, figs, engine, series=None):
    L = []
    w = L.append
    w("# Reproduction of the thesis' simulations")
    w("")
    w(
        f"Generated by `quadftc reproduce` ({engine} engine). Each cell is *thesis / ours*; (!) marks our "
        "value outside the thesis' 5% criterion (0.2 m of altitude, 0.5 deg of attitude). Errors are reference "
        "minus actual at t = 30 s, except in the rows marked 'diverged at': those trials lose their attitude and "
        "are read at that instant, without (!) marks. Plant: the simplified model of Eq. 3-3 (what the thesis "
        "simulates), RK4, 1 kHz control for the fixed-gain laws and 5 kHz for the adaptive law, control held "
        "over each period."
    )
    w("")
    w(
        "Numbers are never tuned toward the tables: where the printed equations give something else, the "
        "difference stays and is explained."
    )
    w("")
    # ---- Chapter 3 ---------------------------------------------------------------------------
    w("## Chapter 3: gains and parameter uncertainty (Tables 3-2, 3-3)")
    w("")
    w(
        "Uncertainty reading used: **physical** — from t = 5 s the plant's mass and inertias are 0.5x / 0.2x "
        "nominal while the controller keeps the nominal values. The last column runs Eq. 3-14 **as printed** "
        "(only the gyroscopic terms use J'; the altitude equation keeps m), given as z [m]."
    )
    w("")
    for table, g, (ka, kb) in (("3-2", "1_3", (1, 3)), ("3-3", "5_30", (5, 30))):
        w(f"### Table {table} (ka = {ka}, kb = {kb})")
        w("")
        L.extend(_header("z [m], Eq. 3-14 as printed"))
        L.append(_row("no uncertainty", f"ch3_gains_{g}_nominal", results, "-"))
        for p in (50, 80):
            name = f"ch3_gains_{g}_uncertainty{p}"
            L.append(_row(f"{p}% uncertainty", name, results, fmt(printed[name]["final_error"]["z"])))
        w("")
    r = results
    w("**Notes.**")
    w("")
    for g, ka, kb in (("1_3", 1, 3), ("5_30", 5, 30)):
        th = _thesis(f"ch3_gains_{g}_nominal")["z"]
        w(
            f"- Fault free, ka = {ka}, kb = {kb}: ours {fmt(r[f'ch3_gains_{g}_nominal']['final_error']['z'])} m "
            f"(the error dynamics z1'' + (ka+kb) z1' + (1+ka kb) z1 = 0 drive it to zero on the ramp); the thesis "
            f"prints {fmt(th)} m = {fmt(th * (1 + ka * kb))} / (1 + ka kb)."
        )
    w(
        "  Both thesis values equal -0.125 m/s^2 / (1 + ka kb): a constant excess vertical acceleration that "
        "the printed equations do not contain (its cause is not stated)."
    )
    for g, ka, kb in (("1_3", 1, 3), ("5_30", 5, 30)):
        for p, s in ((50, 0.5), (80, 0.2)):
            name = f"ch3_gains_{g}_uncertainty{p}"
            w(
                f"- {p}% uncertainty, ka = {ka}, kb = {kb}: a plant lighter by s = {s} climbs above the ramp: "
                f"analytic g (s - 1)/(1 + ka kb) = {fmt(e_ss(1 / s, ka, kb))} m, ours "
                f"{fmt(r[name]['final_error']['z'])} m. The thesis prints {fmt(_thesis(name)['z'])} m, positive; "
                f"a plant *heavier* by 1/s would give {fmt(e_ss(s, ka, kb))} m."
            )
    devs = []
    for g, ka, kb in (("1_3", 1, 3), ("5_30", 5, 30)):
        for p, s in ((50, 0.5), (80, 0.2)):
            th_z, heavy = _thesis(f"ch3_gains_{g}_uncertainty{p}")["z"], e_ss(s, ka, kb)
            devs.append(100 * abs(th_z - heavy) / abs(th_z))
    close = sum(d <= 3.0 for d in devs)
    w(
        f"  So the thesis' sign, and {close} of its four magnitudes within 3% (the heavier-plant values differ "
        f"from the thesis' by {', '.join(f'{d:.1f}%' for d in devs)}), match a plant whose thrust "
        "per unit command is s times nominal — the opposite of the stated m' = s m. Eq. 3-14 as printed "
        "leaves the altitude untouched (last column), so neither reading of the text reproduces the table. "
        "The 80% case with ka = 5, kb = 30 (1.5369 m) matches no reading we found."
    )
    w("- Attitude: the thesis' angle errors are round-off (1e-13); ours are too, in both readings.")
    w("")
    # ---- Chapter 4 ---------------------------------------------------------------------------
    w("## Chapter 4: passive fault tolerance with ka = 5, kb = 30 (Tables 4-2 to 4-12)")
    w("")
    w("Rotor faults at 10 s, physical order U_A = P_A(b) P_A^-1 U (the rotor delivers b_i times its command).")
    w("")
    w("### Table 4-2 (all four rotors)")
    w("")
    L.extend(_header("z analytic g(1/b-1)/(1+ka kb)"))
    L.append(_row("fault free", "ch4_fault_free", r, fmt(0.0)))
    for p, b in ((50, 0.5), (80, 0.2)):
        L.append(_row(f"{p}% loss", f"ch4_rotors_1234_loss{p}", r, fmt(e_ss(b, 5, 30))))
    w("")
    for table, key, what in ROTOR_TABLES:
        rotors = [int(c) for c in key.split("_")[1]]
        w(f"### Table {table} ({what})")
        w("")
        L.extend(_header("z analytic (harmonic mean of b)"))
        L.append(_row("fault free", "ch4_fault_free", r, fmt(0.0)))
        for p, b in ((50, 0.5), (80, 0.2)):
            bs = [b if i in rotors else 1.0 for i in range(1, 5)]
            L.append(_row(f"{p}% loss", f"ch4_{key}_loss{p}", r, fmt(e_ss(harmonic(bs), 5, 30))))
        w("")
    w("### Tables 4-11 and 4-12 (summaries of Tables 4-3..4-9)")
    w("")
    w(
        'The same cells regrouped as the thesis does: the two "changed" angle errors and the altitude error. '
        "The thesis contradicts itself for rotor 2 at 80%: Table 4-11 prints the changed angle errors with the "
        "opposite signs of Table 4-4; the thesis column below is Table 4-4's (the scenario files hold it)."
    )
    w("")
    w("| table | fault | loss | changed angle 1 thesis / ours | changed angle 2 thesis / ours | z [m] thesis / ours |")
    w("|---|---|---|---|---|---|")
    changed = {
        "rotor_1": ("pitch", "yaw"),
        "rotor_2": ("roll", "yaw"),
        "rotor_3": ("pitch", "yaw"),
        "rotor_4": ("roll", "yaw"),
        "rotors_14": ("roll", "pitch"),
        "rotors_23": ("roll", "pitch"),
        "rotors_34": ("roll", "pitch"),
    }
    for key, (a, b) in changed.items():
        table = "4-11" if key.startswith("rotor_") else "4-12"
        for p in (50, 80):
            name = f"ch4_{key}_loss{p}"
            th, fe = _thesis(name), r[name]["final_error"]
            div = " (diverged)" if r[name]["diverged"] else ""
            w(
                f"| {table} | {key.replace('_', ' ')} | {p}%{div} | {a}: {fmt(th[a])} / {fmt(fe[a])} | "
                f"{b}: {fmt(th[b])} / {fmt(fe[b])} | {fmt(th['z'])} / {fmt(fe['z'])} |"
            )
    w("")
    w("**Notes.**")
    w("")
    for p, b in ((50, 0.5), (80, 0.2)):
        runs = [r[f"ch4_rotor_{i}_loss{p}"] for i in range(1, 5)]
        single = [x["final_error"]["z"] for x in runs]
        th = _thesis(f"ch4_rotor_1_loss{p}")["z"]
        text = (
            f"- Altitude, one rotor at {p}% loss: ours {', '.join(fmt(x) for x in single)} m for rotors 1-4; "
            f"analytic {fmt(e_ss(harmonic([b, 1, 1, 1]), 5, 30))} m (the attitude loops rebalance the moments, "
            f"so the thrust factor is the harmonic mean of the b_i); thesis {fmt(th)} m."
        )
        if any(x["diverged"] for x in runs):
            text += " Here the vehicle loses its attitude, so the altitude error is the one at that instant."
        elif max(single) - min(single) <= 1e-6 * abs(max(single)):
            text += (
                f" The same for every rotor, as the thesis observes; the thesis value is "
                f"{100 * (1 - th / single[0]):.1f}% below ours."
            )
        w(text)
    w(
        "- The thesis' altitude errors run 2-7% below the analytic values throughout Ch. 4 (e.g. 0.0632 vs "
        f"{fmt(e_ss(0.5, 5, 30))} m for all four rotors at 50%); the cause is not stated. Ours sit on the analytic "
        "values where the vehicle stays upright."
    )
    worst = [(n, r[n]) for n in r if n.startswith("ch4_rotor") and r[n]["diverged"]]
    w(
        "- Attitude under rotor loss: the printed model with fixed gains gives steady attitude errors of about "
        "ten degrees at 50% loss of a single rotor (the fixed law has no integral action and the yaw channel "
        "shares its thrust differences with roll and pitch), and at 80% loss it loses the attitude in "
        f"{len(worst)} case(s): {', '.join(n for n, _ in worst) or 'none'}. Tables 4-3..4-10 print errors under "
        "ten degrees; the printed equations do not produce those tables, and the model is not tuned to match."
    )
    w(
        "- Cells marked *diverged* hold the error at the instant roll or pitch passed 90 deg, with the "
        "attitude in canonical ZYX form (as an Odometry quaternion gives it: once pitch passes 90 deg, roll and "
        "yaw jump by 180 deg). Read them as 'attitude lost', not as steady values."
    )
    w(
        '- Table 4-1 prints "decrease" for u_A2 under a loss of rotors 3 & 4; with F4 reduced, u_A2 = F2 - F4 '
        "increases (test/core/test_geometry.py checks every cell of the table at hover)."
    )
    w("")
    # ---- Chapter 5 ---------------------------------------------------------------------------
    w("## Chapter 5: adaptive control (Fig. 5-2 to 5-9)")
    w("")
    w(
        "Channel-level effectiveness B* (Eq. 5-1) on all four channels at 5 s; uncertainty at 5 s; thesis "
        "constants (gamma = 0.01/0.015/0.0146/0.013, c_i1 = 302/416/408/390, c_i2 = 18/14/15/12.8), "
        "alpha_hat(0) = 1, no projection, 5 kHz control."
    )
    w("")
    w("| scenario | z [m] | roll [deg] | pitch [deg] | yaw [deg] | final alpha_hat (z, roll, pitch, yaw) |")
    w("|---|---|---|---|---|---|")
    ch5 = [n for n in r if n.startswith("ch5")]
    for n in ch5:
        fe = r[n]["final_error"]
        est = r[n].get("final_estimates")
        w(
            f"| {n}{' (diverged)' if r[n]['diverged'] else ''} | {fmt(fe['z'])} | {fmt(fe['roll'])} | "
            f"{fmt(fe['pitch'])} | {fmt(fe['yaw'])} | {', '.join(fmt(x, 3) for x in est) if est else '-'} |"
        )
    w("")
    a0, a80, f80 = r["ch5_adaptive_nominal"], r["ch5_adaptive_loss80"], r["ch5_fixed_loss80"]
    claim1 = abs(a80["final_error"]["z"]) < 5e-3 and abs(a80["final_error"]["z"] - a0["final_error"]["z"]) < 5e-3
    w("**Claims.**")
    w("")
    w(
        f"- *80% loss: altitude error close to fault-free (Fig. 5-7)*: fault free {fmt(a0['final_error']['z'])} m, "
        f"80% loss {fmt(a80['final_error']['z'])} m, peak after the fault {fmt(a80['peak_error_after_fault']['z'])} m. "
        f"**{'Reproduced' if claim1 else 'Not reproduced'}.**"
    )
    better = abs(a80["final_error"]["z"]) < abs(f80["final_error"]["z"]) and (
        a80["peak_error_after_fault"]["z"] or 0
    ) <= (f80["peak_error_after_fault"]["z"] or math.inf)
    w(
        f"- *Adaptive better than fixed gains under 80% loss (Fig. 5-8)*: final altitude error adaptive "
        f"{fmt(a80['final_error']['z'])} m vs fixed {fmt(f80['final_error']['z'])} m (analytic fixed "
        f"{fmt(e_ss(0.2, 5, 30))} m); peak after the fault {fmt(a80['peak_error_after_fault']['z'])} vs "
        f"{fmt(f80['peak_error_after_fault']['z'])} m. **{'Reproduced' if better else 'Not reproduced'}.**"
    )
    w(
        "- The estimates do not converge to 1/b*: alpha_hat ends near the value the initial transient pushed it "
        "to (about 9 for altitude with or without a fault), because nothing excites the estimator afterwards. "
        "Tracking still converges, which is all the Lyapunov argument of Eq. 5-9..5-13 promises."
    )
    w("")
    w("### Sensitivity to the control step (ch5_adaptive_loss80)")
    w("")
    w("| control rate | step | outcome | final z error [m] | peak commanded u1 [N] | peak alpha_hat_z |")
    w("|---|---|---|---|---|---|")
    for rate, res, umax, amax in steps:
        outcome = f"diverged at {res['final_time']:.3f} s" if res["diverged"] else "stable"
        w(
            f"| {rate:.0f} Hz | {1000 / rate:.2f} ms | {outcome} | {fmt(res['final_error']['z'])} | {fmt(umax)} | "
            f"{fmt(amax)} |"
        )
    w("")
    w(
        "ch5_adaptive_uncertainty80 runs at 10 kHz: at 5 kHz it diverges 5 ms after the plant becomes 0.2x as "
        "heavy (the loop gain grows 5x); at 10 kHz and 20 kHz it ends at -1.76e-3 m. The thesis does not give "
        "its step; these rates are chosen so the discrete law approximates the continuous one, not to match a "
        "figure."
    )
    w("")
    w(
        "With the thesis constants and initial conditions the law is very stiff: c_11 c_12 gains with the "
        "30 deg initial attitude error command thrusts of order 10^4 N for a 0.6 kg vehicle in the first "
        "instants. Evaluated once per control period it diverges at coarse steps; the thesis scenarios here "
        "run at 5 kHz. A real vehicle needs rotor limits (`actuators.thrust_limited`) and bounded estimates "
        "(`adaptive.projection`), which the thesis does not have."
    )
    w("")
    w(
        "Where the small steady error comes from: in closed loop the altitude channel acts as a PD law with "
        "gains c_11 c_12 + 1 = 5,437 1/s^2 and c_11 + c_12 = 320 1/s, so a thrust channel at b* leaves "
        "e_ss = -g (1 - 1/(b* alpha_hat_z)) / (1 + c_11 c_12): with alpha_hat_z near 8.8 (where 1/b* = 5 "
        "after an 80% loss) that is the -7.8e-4 m above. The estimate is not what makes the error small; "
        "the gain is, and that gain is what needs a 0.4 ms step. The flight tuning "
        "(`flight_quad_x_adaptive_channel_loss50`, docs/flight.md) keeps the law with gains for "
        "the vehicle and a 1 ms step, projection onto [0.5, 5] and adaptation held while a rotor is at a "
        "limit; its alpha_hat_z then goes to 1/b* = 2.000 after a 50% loss."
    )
    w("")
    if any(n.startswith("ch6") for n in results):
        render_ch6(w, results, series or {})
    if figs:
        w("## Figures")
        w("")
        for name in sorted(figs):
            w(f"![{name}](figures/{Path(figs[name]).name})")
            w("")
    return "\n".join(L) + "\n"
