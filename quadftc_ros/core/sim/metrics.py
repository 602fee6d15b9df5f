"""Trial metrics: the thesis' (reference minus actual at the end, 5% criterion) and the usual
ones (overshoot, settling time, RMS error, peak error after a fault, divergence).

Errors are reference minus actual; altitude in m, angles in degrees.
"""

import bisect
import math
import operator

from ..control.base import CHANNELS
from ..control.failsafe import RAD_TO_DEG, tilt
from ..vehicle.frames import wrap_angle

# The accumulators of a trial's metrics (metrics_update), per channel (z, roll, pitch, yaw: 4 each)
# and for the position: the last error, the first, the largest overshoot past the reference, the
# sum and count of squares of the finite errors, the peak |error| since the fault (NaN: none), the
# time of the last step outside the settling band (-1: none); the distance to the setpoint at the
# last step and its peak since the fault, the peak tilt (deg).
FINAL, FIRST, OVER, SQUARES, COUNT, PEAK, LAST_OUT = 0, 4, 8, 12, 16, 20, 24
POS_FINAL, POS_PEAK, TILT_PEAK = 28, 29, 30
ACCUMULATORS = 31


def metrics_start(acc):
    """Accumulators before the first step."""
    for i in range(ACCUMULATORS):
        acc[i] = 0.0
    for i in range(4):
        acc[FINAL + i] = acc[PEAK + i] = math.nan
        acc[LAST_OUT + i] = -1.0
    acc[POS_FINAL] = acc[POS_PEAK] = acc[TILT_PEAK] = math.nan
    return acc


def step_errors(m, ref):
    """The step's errors, reference minus actual: z (m) and the angles the shorter way round (deg),
    of the state m (12 values) and the tracked reference ref (x, y, z, roll, pitch, yaw)."""
    return (
        ref[2] - m[2],
        RAD_TO_DEG * wrap_angle(ref[3] - m[6]),
        RAD_TO_DEG * wrap_angle(ref[4] - m[7]),
        RAD_TO_DEG * wrap_angle(ref[5] - m[8]),
    )


def _channel(acc, i, first, t, e, band, fault_t):
    acc[FINAL + i] = e
    if first:  # the overshoot is measured in the direction the first error points
        acc[FIRST + i] = e
        acc[OVER + i] = -(1.0 if e >= 0 else -1.0) * e
    else:
        over = -(1.0 if acc[FIRST + i] >= 0 else -1.0) * e
        if over > acc[OVER + i]:
            acc[OVER + i] = over
    if math.isfinite(e):
        acc[SQUARES + i] += e * e
        acc[COUNT + i] += 1.0
        if t >= fault_t - 1e-12 and (math.isnan(acc[PEAK + i]) or abs(e) > acc[PEAK + i]):
            acc[PEAK + i] = abs(e)
    if not abs(e) < band:
        acc[LAST_OUT + i] = t


def metrics_update(acc, first, t, m, ref, bands, fault_t, position):
    """One step of the trial's metrics: the state m (12 values, or the first 9) the trace keeps, the tracked
    reference ref (6), the settling bands (4), the first fault's time (NaN: none); ``position``:
    under position control (the distance to the setpoint and the tilt are followed)."""
    e0, e1, e2, e3 = step_errors(m, ref)
    _channel(acc, 0, first, t, e0, bands[0], fault_t)
    _channel(acc, 1, first, t, e1, bands[1], fault_t)
    _channel(acc, 2, first, t, e2, bands[2], fault_t)
    _channel(acc, 3, first, t, e3, bands[3], fault_t)
    if position:
        dx, dy, dz = m[0] - ref[0], m[1] - ref[1], m[2] - ref[2]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        acc[POS_FINAL] = dist
        if math.isnan(fault_t) or t >= fault_t - 1e-12:
            if first or math.isnan(acc[POS_PEAK]) or dist > acc[POS_PEAK]:
                acc[POS_PEAK] = dist
        tilt_deg = tilt(m[6], m[7]) * RAD_TO_DEG
        if first or tilt_deg > acc[TILT_PEAK]:
            acc[TILT_PEAK] = tilt_deg
    return acc


def _clean(x):
    return None if x is None or not math.isfinite(x) else x


def settling_bands(fraction, criterion_altitude, criterion_angle_deg):
    """{channel: band} of the 5% criterion: m for z, deg for the angles."""
    bands = {"z": fraction * criterion_altitude}
    for ch in CHANNELS[1:]:
        bands[ch] = fraction * criterion_angle_deg
    return bands


def metrics_of(acc, bands, diverged=False, divergence_reason=None, position=False, fault_time=None):
    """The metrics a trial's accumulators give (both engines' result keys): final, RMS and peak
    errors, the 5% criterion, overshoot and settling time per channel, the position figures."""
    out = {
        "final_error": {},
        "meets_5pct": {},
        "overshoot": {},
        "settling_time": {},
        "rms_error": {},
        "peak_error_after_fault": {},
        "altitude_step": None,
    }
    for i, ch in enumerate(CHANNELS):
        final, band = acc[FINAL + i], bands[ch]
        out["final_error"][ch] = _clean(final)
        out["meets_5pct"][ch] = bool(not diverged and math.isfinite(final) and abs(final) < band)
        over = acc[OVER + i]
        out["overshoot"][ch] = None if diverged else _clean(over if over > 0.0 else 0.0)
        settled = not diverged and abs(final) < band
        out["settling_time"][ch] = (acc[LAST_OUT + i] if acc[LAST_OUT + i] >= 0.0 else 0.0) if settled else None
        n = acc[COUNT + i]
        out["rms_error"][ch] = _clean(math.sqrt(acc[SQUARES + i] / n)) if n > 0 and not diverged else None
        out["peak_error_after_fault"][ch] = _clean(acc[PEAK + i]) if fault_time is not None else None
    out["position"] = (
        {
            "final_error_m": _clean(acc[POS_FINAL]),
            "peak_error_after_fault_m": _clean(acc[POS_PEAK]),
            "peak_tilt_deg": _clean(acc[TILT_PEAK]),
        }
        if position
        else None
    )
    out["settling_band"] = bands
    out["diverged"] = bool(diverged)
    out["divergence_reason"] = divergence_reason
    return out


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
    """Metrics of a trace (a Trace or any mapping of column name -> sequence): metrics_update over
    its rows, as the batch engine runs it step by step."""
    bands = settling_bands(fraction, criterion_altitude, criterion_angle_deg)
    acc = metrics_start([0.0] * ACCUMULATORS)
    t = trace["t"]
    position = bool(len(t)) and math.isfinite(trace["x_ref"][0])  # a setpoint: under position control
    names = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "x_ref", "y_ref", "z_ref", "roll_ref")
    band = tuple(bands[ch] for ch in CHANNELS)
    fault_t = math.nan if fault_time is None else fault_time
    if not _from_columns(acc, trace, band, fault_t, position):
        _from_rows(metrics_start(acc), trace, names, band, fault_t, position)
    out = metrics_of(acc, bands, diverged, divergence_reason, position, fault_time)
    out["altitude_step"] = altitude_step(trace) if not diverged else None
    return out


def _from_rows(acc, trace, names, band, fault_t, position):
    first = True
    t = trace["t"]
    for row in zip(t, *(trace[c] for c in (*names, "pitch_ref", "yaw_ref"))):
        # the state's position and angles at their places (metrics_update reads no rates), the reference
        metrics_update(acc, first, row[0], row[1:10], row[10:16], band, fault_t, position)
        first = False


def _angle_errors(ref, actual):
    """RAD_TO_DEG * wrap_angle(r - a) down two columns (wrap_angle's in-range case inline)."""
    lo, hi = -math.pi, math.pi
    return [RAD_TO_DEG * (d if lo < d <= hi else wrap_angle(d)) for d in map(operator.sub, ref, actual)]


def _from_columns(acc, trace, band, fault_t, position):
    """The accumulators metrics_update leaves after the trace's rows, reached a column at a time:
    the same operations on the same numbers (a sequential sum of squares, the same comparisons), so
    the same bits, at a fraction of a call per row. Only for a trace whose errors are all finite;
    False otherwise (the rows are then taken one by one)."""
    t = trace["t"]
    n = len(t)
    if n == 0:
        return False
    errors = (
        list(map(operator.sub, trace["z_ref"], trace["z"])),
        _angle_errors(trace["roll_ref"], trace["roll"]),
        _angle_errors(trace["pitch_ref"], trace["pitch"]),
        _angle_errors(trace["yaw_ref"], trace["yaw"]),
    )
    # the first step at or after the fault (metrics_update's t >= fault_t - 1e-12); n: none
    i_fault = n if math.isnan(fault_t) else bisect.bisect_left(t, fault_t - 1e-12)
    for i, e in enumerate(errors):
        squares = 0.0
        for x in e:
            squares += x * x
        if not math.isfinite(squares):
            return False  # a NaN or an infinity among them (or squares past the double range)
        acc[FINAL + i], acc[FIRST + i] = e[-1], e[0]
        # the overshoot in the direction of the first error: the largest of -sign * e, ties to the first
        acc[OVER + i] = -min(e) if e[0] >= 0 else max(e)
        acc[SQUARES + i], acc[COUNT + i] = squares, float(n)
        acc[PEAK + i] = max(map(abs, e[i_fault:])) if i_fault < n else math.nan
        b = band[i]
        for k in range(n - 1, -1, -1):
            if not abs(e[k]) < b:
                acc[LAST_OUT + i] = t[k]
                break
    if position:
        x, y, z = trace["x"], trace["y"], trace["z"]
        xr, yr, zr = trace["x_ref"], trace["y_ref"], trace["z_ref"]
        dist = [
            math.sqrt(dx * dx + dy * dy + dz * dz)
            for dx, dy, dz in zip(map(operator.sub, x, xr), map(operator.sub, y, yr), map(operator.sub, z, zr))
        ]
        tilts = [tilt(r, p) * RAD_TO_DEG for r, p in zip(trace["roll"], trace["pitch"])]
        if not (math.isfinite(sum(dist)) and math.isfinite(sum(tilts))):
            return False
        acc[POS_FINAL] = dist[-1]
        i0 = 0 if math.isnan(fault_t) else i_fault
        acc[POS_PEAK] = max(dist[i0:]) if i0 < n else math.nan
        acc[TILT_PEAK] = max(tilts)
    return True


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
