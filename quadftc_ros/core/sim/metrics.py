"""Trial metrics: the thesis' (reference minus actual at the end, 5% criterion) and the usual
ones (overshoot, settling time, RMS error, peak error after a fault, divergence).

Errors are reference minus actual; altitude in m, angles in degrees.
"""

import math

from ..vehicle.frames import wrap_angle

CHANNELS = ("z", "roll", "pitch", "yaw")
_COLS = {"z": ("z", "z_ref"), "roll": ("roll", "roll_ref"), "pitch": ("pitch", "pitch_ref"), "yaw": ("yaw", "yaw_ref")}


def _scale(ch):
    return 1.0 if ch == "z" else 180.0 / math.pi


def _clean(x):
    return None if x is None or not math.isfinite(x) else x


def channel_errors(trace, ch):
    a, r = _COLS[ch]
    if ch == "z":
        return [rv - av for av, rv in zip(trace[a], trace[r])]
    k = _scale(ch)
    return [k * wrap_angle(rv - av) for av, rv in zip(trace[a], trace[r])]


def settling_bands(fraction, criterion_altitude, criterion_angle_deg):
    """{channel: band} of the 5% criterion: m for z, deg for the angles."""
    bands = {"z": fraction * criterion_altitude}
    for ch in CHANNELS[1:]:
        bands[ch] = fraction * criterion_angle_deg
    return bands


def compute_metrics(
    trace,
    *,
    criterion_altitude,
    criterion_angle_deg,
    fraction=0.05,
    fault_time=None,
    diverged=False,
    divergence_reason=None,
):
    """Metrics of a trace (a Trace or any mapping of column name -> sequence)."""
    t = list(trace["t"])
    out = {
        "final_error": {},
        "meets_5pct": {},
        "overshoot": {},
        "settling_time": {},
        "rms_error": {},
        "peak_error_after_fault": {},
    }
    bands = settling_bands(fraction, criterion_altitude, criterion_angle_deg)
    for ch in CHANNELS:
        e = channel_errors(trace, ch)
        final = e[-1] if e else float("nan")
        out["final_error"][ch] = _clean(final)
        out["meets_5pct"][ch] = bool(not diverged and math.isfinite(final) and abs(final) < bands[ch])
        # Overshoot: how far the output went past the reference in the direction it was moving.
        direction = 1.0 if (e and e[0] >= 0) else -1.0
        overs = max((-direction * x for x in e), default=0.0)
        out["overshoot"][ch] = _clean(max(0.0, overs)) if not diverged else None
        settle = None
        if not diverged and e and abs(final) < bands[ch]:
            settle = 0.0
            for ti, x in zip(reversed(t), reversed(e)):
                if not abs(x) < bands[ch]:
                    settle = ti
                    break
        out["settling_time"][ch] = settle
        finite = [x for x in e if math.isfinite(x)]
        out["rms_error"][ch] = (
            _clean(math.sqrt(sum(x * x for x in finite) / len(finite))) if finite and not diverged else None
        )
        if fault_time is not None:
            after = [abs(x) for ti, x in zip(t, e) if ti >= fault_time - 1e-12 and math.isfinite(x)]
            out["peak_error_after_fault"][ch] = max(after) if after else None
        else:
            out["peak_error_after_fault"][ch] = None
    out["altitude_step"] = altitude_step(trace) if not diverged else None
    out["position"] = position_metrics(trace, fault_time)
    out["settling_band"] = bands
    out["diverged"] = bool(diverged)
    out["divergence_reason"] = divergence_reason
    return out


def position_metrics(trace, fault_time=None):
    """Under position control (x_ref set): distance to the setpoint (m) at the end and its peak
    after the fault (or over the trial), and the peak tilt from level (deg) over the trial;
    None under the thesis' reference."""
    if not len(trace["t"]) or not math.isfinite(trace["x_ref"][0]):
        return None
    t = trace["t"]
    dist = [
        math.dist((x, y, z), (xr, yr, zr))
        for x, y, z, xr, yr, zr in zip(
            trace["x"], trace["y"], trace["z"], trace["x_ref"], trace["y_ref"], trace["z_ref"]
        )
    ]
    after = [d for ti, d in zip(t, dist) if fault_time is None or ti >= fault_time - 1e-12]
    tilt = [
        math.degrees(math.acos(max(-1.0, min(1.0, math.cos(r) * math.cos(p)))))
        for r, p in zip(trace["roll"], trace["pitch"])
    ]
    return {
        "final_error_m": _clean(dist[-1]),
        "peak_error_after_fault_m": _clean(max(after)) if after else None,
        "peak_tilt_deg": _clean(max(tilt)),
    }


def altitude_step(trace):
    """Step-response figures of the altitude when its reference is constant (Ch. 6), else None.

    rise_time         10% to 90% of the step (s)
    peak              highest altitude (m) and its time
    lowest_after_peak lowest altitude after the peak (m)
    steady_state_error_pct  final error / reference * 100 (%)
    """
    zr = trace["z_ref"]
    if not len(zr) or max(zr) - min(zr) > 1e-12 or zr[0] == 0:
        return None
    t, z = list(trace["t"]), list(trace["z"])
    r, z0 = zr[0], z[0]
    span = r - z0

    def first(level):
        for ti, zi in zip(t, z):
            if (zi - z0) >= level * span:
                return ti
        return None

    t10, t90 = first(0.1), first(0.9)
    i_peak = max(range(len(z)), key=z.__getitem__)
    after = z[i_peak:]
    return {
        "reference": r,
        "rise_time": None if t10 is None or t90 is None else t90 - t10,
        "peak": z[i_peak],
        "peak_time": t[i_peak],
        "lowest_after_peak": min(after),
        "steady_state_error_pct": 100.0 * (r - z[-1]) / r,
    }
