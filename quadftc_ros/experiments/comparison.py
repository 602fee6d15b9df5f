"""A fair comparison of the fault-tolerant schemes, from a study folder (e.g.
config/studies/quad_x_ftc_comparison.yaml): the members grouped by scheme and fault, each cell
with its number of flights, the share that survived with its 95% Wilson interval, and the mean
peak and final position error and peak tilt with 95% intervals (mean +- 1.96 s / sqrt(n), over the
flights that did not diverge). No rclpy, no numba: rows in, rows and text out."""

import json
import math

Z95 = 1.959963984540054  # the normal distribution's 97.5% quantile


def scheme_of(controller):
    """The scheme a member's controller section stands for: passive, active (the detector's
    verdicts reach the allocator), or adaptive, labelled by whether its inner gains are the
    passive law's (c1 = ka, c2 = kb of the comparison's flight gains) or its own tuning."""
    c = json.loads(controller) if isinstance(controller, str) else dict(controller)
    if c.get("type") == "adaptive":
        same = c.get("c1") == [5.0, 15.0, 15.0, 15.0] and c.get("c2") == [30.0, 15.0, 15.0, 15.0]
        return "adaptive (same gains)" if same else "adaptive (own tuning)"
    return "active" if c.get("fault_source") == "detector" else "passive"


def fault_of(events):
    """A member's faults in words: '30% loss', 'failure', 'stuck', 'float 0..1 N', 'intermittent failure'."""
    evs = json.loads(events) if isinstance(events, str) else list(events)
    words = []
    for e in evs:
        kind = e.get("type")
        if kind == "rotor_loss":
            words.append(f"{round(100 * (1 - e['effectiveness']))}% loss")
        elif kind == "rotor_failure":
            words.append("failure")
        elif kind == "rotor_stuck":
            words.append("stuck")
        elif kind == "rotor_float":
            words.append(f"float {e.get('low', 0):g}..{e.get('high', 0):g} N")
        elif kind == "intermittent":
            words.append(f"intermittent {fault_of([e['fault']])}")
        else:
            words.append(str(kind))
    return ", ".join(words) or "none"


def wilson(k, n):
    """The 95% Wilson score interval of k successes in n (0..1)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / (1 + Z95**2 / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def mean_interval(values):
    """(mean, half width of its 95% interval, n) of the finite values; NaNs where none."""
    v = [x for x in values if x is not None and math.isfinite(x)]
    n = len(v)
    if n == 0:
        return (math.nan, math.nan, 0)
    m = sum(v) / n
    if n == 1:
        return (m, math.nan, 1)
    s = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1))
    return (m, Z95 * s / math.sqrt(n), n)


def cells(rows):
    """Per (fault, scheme), in the order they first appear: n, survived (k, interval), and the
    mean intervals of peak_position_error_m, final_position_error_m and peak_tilt_deg over the
    members that did not diverge."""
    groups = {}
    for r in rows:
        groups.setdefault((fault_of(r["events"]), scheme_of(r["controller"])), []).append(r)
    out = []
    for (fault, scheme), mine in groups.items():
        flown = [r for r in mine if not r["diverged"]]
        k = sum(1 for r in mine if r["survived"])
        out.append(
            {
                "fault": fault,
                "scheme": scheme,
                "n": len(mine),
                "survived": k,
                "survived_interval": wilson(k, len(mine)),
                "diverged": len(mine) - len(flown),
                **{
                    key: mean_interval([r[key] for r in flown])
                    for key in ("peak_position_error_m", "final_position_error_m", "peak_tilt_deg")
                },
            }
        )
    return out


def table(rows):
    """The cells as a markdown table."""

    def interval(mi, unit, digits=4):
        m, h, _ = mi
        if not math.isfinite(m):
            return "-"
        return f"{m:.{digits}f} +- {h:.{digits}f} {unit}" if math.isfinite(h) else f"{m:.{digits}f} {unit}"

    lines = [
        "| fault (rotor 1, silent, 5 s) | scheme | flights | survived (95% interval) | peak position error "
        "| at 20 s | peak tilt |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in cells(rows):
        lo, hi = c["survived_interval"]
        surv = f"{100 * c['survived'] / c['n']:.0f}% ({100 * lo:.0f}-{100 * hi:.0f}%)"
        lines.append(
            f"| {c['fault']} | {c['scheme']} | {c['n']} | {surv} | {interval(c['peak_position_error_m'], 'm')} "
            f"| {interval(c['final_position_error_m'], 'm')} | {interval(c['peak_tilt_deg'], 'deg', 1)} |"
        )
    return "\n".join(lines)
