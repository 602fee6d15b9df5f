"""compute_metrics reads a trace a column at a time; the batch engine runs metrics_update row by row.
Both must leave the same accumulators, bit for bit, whatever the trace holds."""

import json
import math
import random

import pytest

from quadftc_ros.core.sim import metrics as M

NAMES = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "x_ref", "y_ref", "z_ref", "roll_ref")


def synthetic_trace(n, seed, position, poison=None):
    """A trace of n rows at 1 kHz: errors of both signs, angles that cross +-pi (so wrap_angle's
    slow path is taken), repeated values (ties in the extremes); ``poison``: (column, row, value)."""
    rng = random.Random(seed)
    cols = {c: [] for c in ("t", *NAMES, "pitch_ref", "yaw_ref")}
    for k in range(n):
        cols["t"].append(k * 1e-3)
        for c in ("x", "y", "z", "vx", "vy", "vz"):
            cols[c].append(rng.choice((0.25, -0.5, rng.uniform(-2.0, 2.0))))
        for c in ("roll", "pitch", "yaw"):
            cols[c].append(rng.uniform(-3.2, 3.2))
        for c in ("x_ref", "y_ref"):
            cols[c].append(rng.uniform(-1.0, 1.0) if position else math.nan)
        cols["z_ref"].append(1.0 + 0.1 * k * 1e-3)
        for c in ("roll_ref", "pitch_ref", "yaw_ref"):
            cols[c].append(rng.choice((3.1, -3.1, 0.0)))
    if poison is not None:
        c, k, v = poison
        cols[c][k] = v
    return cols


def row_by_row(trace, fault_time, position, bands):
    """The batch engine's way: metrics_update over each row."""
    acc = M.metrics_start([0.0] * M.ACCUMULATORS)
    fault_t = math.nan if fault_time is None else fault_time
    band = tuple(bands[ch] for ch in ("z", "roll", "pitch", "yaw"))
    for k in range(len(trace["t"])):
        m = [trace[c][k] for c in NAMES[:9]]
        ref = [trace[c][k] for c in ("x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref")]
        M.metrics_update(acc, k == 0, trace["t"][k], m, ref, band, fault_t, position)
    return acc


@pytest.mark.parametrize("position", [False, True])
@pytest.mark.parametrize("fault_time", [None, 0.0, 0.5, 0.7005, 99.0])
@pytest.mark.parametrize(
    "poison",
    [
        None,
        ("z", 500, -5.0),  # the peak at the fault's own step
        ("z", 17, math.nan),
        ("roll", 1500, math.nan),
        ("z", 1500, -math.inf),
        ("x", 3, math.nan),
        ("z", 1999, 1e200),
    ],
)
def test_columns_leave_the_accumulators_metrics_update_leaves(position, fault_time, poison):
    trace = synthetic_trace(2000, seed=7, position=position, poison=poison)
    bands = M.settling_bands(0.05, 1.0, 30.0)
    kw = dict(criterion_altitude=1.0, criterion_angle_deg=30.0, fault_time=fault_time)
    want = M.metrics_of(row_by_row(trace, fault_time, position, bands), bands, position=position, fault_time=fault_time)
    got = M.compute_metrics(trace, **kw)
    got.pop("altitude_step")
    want.pop("altitude_step")
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)


def test_a_column_of_nan_takes_the_rows_and_says_so():
    trace = synthetic_trace(50, seed=1, position=False, poison=("pitch", 10, math.nan))
    acc = M.metrics_start([0.0] * M.ACCUMULATORS)
    assert not M._from_columns(acc, trace, (0.05, 1.5, 1.5, 1.5), math.nan, False)
    clean = synthetic_trace(50, seed=1, position=False)
    assert M._from_columns(acc, clean, (0.05, 1.5, 1.5, 1.5), math.nan, False)
