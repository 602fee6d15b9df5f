"""Figures in the thesis' style (matplotlib, PNG): altitude and altitude error, Euler angle
errors, control effort per rotor, adaptive estimates; fault onset marked."""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..core.paramspec import CHANNELS  # noqa: E402
from ..core.vehicle.frames import wrap_angle  # noqa: E402

DEG = 180.0 / math.pi
STYLES = [dict(lw=2.2, ls="-"), dict(lw=1.4, ls="-."), dict(lw=0.9, ls="-"), dict(lw=1.2, ls=":")]
NAMED_STYLES = {"dotted": dict(lw=1.6, ls=":")}


def _style(i, run):
    """A run is (label, series) or (label, series, style name): a figure that copies one of the
    thesis' says which line is which the way the thesis does."""
    return NAMED_STYLES[run[2]] if len(run) > 2 else STYLES[i % len(STYLES)]


def _fault_lines(ax, fault_times):
    for i, t in enumerate(fault_times or []):
        ax.axvline(t, color="tab:red", lw=0.8, ls="--", label="fault / uncertainty onset" if i == 0 else None)


def _decimate(col, n):
    step = max(1, len(col) // n)
    return list(col[::step])


def series(trace, points=3000):
    """The plotted data: a dict of decimated columns (tests check these, not pixels)."""
    t = _decimate(trace["t"], points)
    out = {"t": t, "rotors": trace.n_rotors}
    n = range(1, trace.n_rotors + 1)
    for name in (
        "x",
        "y",
        "x_ref",
        "y_ref",
        "n_saturated",
        "z",
        "z_ref",
        "alpha1",
        "alpha2",
        "alpha3",
        "alpha4",
        "voltage",
        *(f"{p}{i}" for p in ("f", "pwm", "beq") for i in n),
    ):
        out[name] = _decimate(trace[name], points)
    out["z_error"] = [r - z for r, z in zip(out["z_ref"], out["z"])]
    for ch in ("roll", "pitch", "yaw"):
        a, r = _decimate(trace[ch], points), _decimate(trace[ch + "_ref"], points)
        # the short way round, as the metrics take it (an error of 359 deg is one of -1 deg)
        out[ch + "_error_deg"] = [DEG * wrap_angle(rv - av) for av, rv in zip(a, r)]
    return out


def altitude_figure(runs, path, fault_times=None, title=None):
    """runs: [(label, series)]. Altitude with reference, and altitude error."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for i, (label, s, *_) in enumerate(runs):
        st = _style(i, runs[i])
        a1.plot(s["t"], s["z"], label=label, **st)
        a2.plot(s["t"], s["z_error"], label=label, **st)
    a1.plot(runs[0][1]["t"], runs[0][1]["z_ref"], color="k", lw=0.8, ls="--", label="reference $z_r$")
    for ax in (a1, a2):
        _fault_lines(ax, fault_times)
        ax.grid(alpha=0.3)
    a1.set_ylabel("altitude z [m]")
    a2.set_ylabel("altitude error $z_r - z$ [m]")
    a2.set_xlabel("time [s]")
    a1.legend(loc="best", fontsize=8)
    a1.set_title(title or "Altitude and altitude error")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def attitude_figure(runs, path, fault_times=None, title=None):
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for ax, ch in zip(axes, ("roll", "pitch", "yaw")):
        for i, (label, s, *_) in enumerate(runs):
            ax.plot(s["t"], s[ch + "_error_deg"], label=label, **_style(i, runs[i]))
        _fault_lines(ax, fault_times)
        ax.set_ylabel(f"{ch} error [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(title or "Euler angle errors (reference - actual)")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def robust_limits(columns, keep=0.995):
    """y limits that show ``keep`` of the samples of every column (a start-up spike of a few steps
    must not flatten the rest), padded by 10%; None when nothing is finite."""
    import numpy as np

    v = np.concatenate([np.asarray(c, dtype=float) for c in columns])
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = np.quantile(v, 1.0 - keep), np.quantile(v, keep)
    lo, hi = min(lo, 0.0) if lo >= 0.0 and lo < 0.2 * hi else lo, hi  # thrust from 0 reads better
    pad = 0.1 * (hi - lo) or 0.1 * abs(hi) or 1.0
    return lo - pad, hi + pad


def _four_lines(s, keys, labels, ylabel, title, path, fault_times, robust=False):
    fig, ax = plt.subplots(figsize=(8, 4))
    for key, label in zip(keys, labels):
        ax.plot(s["t"], s[key], label=label, lw=1.0)
    if robust:  # what is off the scale is said, not hidden
        import numpy as np

        lim = robust_limits([s[k] for k in keys])
        if lim is not None:
            peak = max(np.nanmax(np.asarray(s[k], dtype=float)) for k in keys)
            ax.set_ylim(*lim)
            if peak > lim[1]:
                k = max(keys, key=lambda k: np.nanmax(np.asarray(s[k], dtype=float)))
                at = float(np.asarray(s["t"])[int(np.nanargmax(np.asarray(s[k], dtype=float)))])
                ax.annotate(f"peak {peak:.3g} at t={at:.3g} s (off the scale)", xy=(0.01, 0.97),
                            xycoords="axes fraction", va="top", fontsize=8)  # fmt: skip
    _fault_lines(ax, fault_times)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def effort_figure(s, path, fault_times=None, title=None):
    n = range(1, s["rotors"] + 1)
    return _four_lines(
        s,
        [f"f{i}" for i in n],
        [f"rotor {i}" for i in n],
        "rotor thrust produced [N]",
        title or "Control effort per rotor",
        path,
        fault_times,
        robust=True,
    )


def estimates_figure(s, path, fault_times=None, title=None):
    return _four_lines(
        s,
        [f"alpha{i}" for i in range(1, 5)],
        [f"$\\hat\\alpha$ {ch}" for ch in CHANNELS],
        "estimate of 1/b* [-]",
        title or "Adaptive estimates",
        path,
        fault_times,
    )


def qball_figure(s, path, title=None):
    """Battery voltage, PWM per rotor and equivalent effectiveness (Ch. 6, Fig. 6-4..6-6)."""
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    a1.plot(s["t"], s["voltage"], lw=0.8, color="tab:purple")
    a1.set_ylabel("battery voltage [V]")
    for i in range(1, 5):
        a2.plot(s["t"], s[f"pwm{i}"], lw=0.9, label=f"rotor {i}")
        a3.plot(s["t"], s[f"beq{i}"], lw=0.9, label=f"rotor {i}")
    a2.set_ylabel("PWM duty [-]")
    a3.set_ylabel("equivalent effectiveness [-]")
    a3.set_xlabel("time [s]")
    a2.legend(loc="best", fontsize=8)
    for ax in (a1, a2, a3):
        ax.grid(alpha=0.3)
    a1.set_title(title or "Qball-X4: battery, PWM and equivalent effectiveness")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def flight_figure(s, path, limits=None, fault_times=None, title=None):
    """Position control: top-down path with the setpoints, distance to the setpoint, rotor thrust
    with its limits, and how many rotors sit at a limit."""
    fig = plt.figure(figsize=(11, 8))
    ax_path = fig.add_subplot(2, 2, 1)
    ax_path.plot(s["y"], s["x"], lw=1.2, label="path")
    ax_path.plot(s["y_ref"], s["x_ref"], "k--", lw=0.8, label="setpoint")
    ax_path.set_xlabel("y [m] (left)")
    ax_path.set_ylabel("x [m] (forward)")
    ax_path.invert_xaxis()  # seen from above: x up the page, y to the left
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.legend(fontsize=8)
    ax_path.set_title("top-down path")
    ax_err = fig.add_subplot(2, 2, 2)
    for axis in ("x", "y", "z"):
        ax_err.plot(s["t"], [r - v for r, v in zip(s[axis + "_ref"], s[axis])], lw=1.0, label=f"{axis}_ref - {axis}")
    ax_err.set_ylabel("position error [m]")
    ax_err.legend(fontsize=8)
    ax_f = fig.add_subplot(2, 2, 3)
    for i in range(1, s["rotors"] + 1):
        ax_f.plot(s["t"], s[f"f{i}"], lw=0.9, label=f"rotor {i}")
    for lim in limits or ():
        if lim is not None:
            ax_f.axhline(lim, color="k", lw=0.8, ls=":")
    ax_f.set_ylabel("rotor thrust produced [N] (limits dotted)")
    ax_f.set_xlabel("time [s]")
    ax_f.legend(fontsize=7, ncol=2)
    ax_s = fig.add_subplot(2, 2, 4)
    ax_s.step(s["t"], s["n_saturated"], where="post", lw=1.0, color="tab:red")
    ax_s.set_ylabel("rotors at a limit")
    ax_s.set_xlabel("time [s]")
    for ax in (ax_err, ax_f, ax_s):
        _fault_lines(ax, fault_times)
        ax.grid(alpha=0.3)
    ax_path.grid(alpha=0.3)
    fig.suptitle(title or "Position control")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trial_figures(trace, out_dir, fault_times=None, label="trial", adaptive=False, qball=False, flight=None, workers=1):
    """The standard figures of one trial; returns {name: path}. ``flight``: the rotor thrust limits
    (min, max) of a position-controlled trial, which adds the flight figure. ``workers`` > 1 draws
    them in that many forked processes (only where this process runs no threads of its own: a
    fork copies a lock another thread holds)."""
    s = series(trace)
    jobs = []  # (name, function, arguments), the slowest first
    if flight is not None:
        jobs.append(("flight", flight_figure, (s, out_dir / "flight.png", flight, fault_times, label)))
    jobs += [
        ("altitude", altitude_figure, ([(label, s)], out_dir / "altitude.png", fault_times)),
        ("attitude_errors", attitude_figure, ([(label, s)], out_dir / "attitude_errors.png", fault_times)),
        ("rotor_thrust", effort_figure, (s, out_dir / "rotor_thrust.png", fault_times)),
    ]
    if adaptive:
        jobs.append(("estimates", estimates_figure, (s, out_dir / "estimates.png", fault_times)))
    if qball:
        jobs.append(("qball", qball_figure, (s, out_dir / "qball.png")))
    if workers > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=multiprocessing.get_context("fork")) as pool:
            futures = [(name, pool.submit(fn, *args)) for name, fn, args in jobs]
            drawn = {name: f.result() for name, f in futures}
    else:
        drawn = {name: fn(*args) for name, fn, args in jobs}
    order = ("altitude", "attitude_errors", "rotor_thrust", "estimates", "qball", "flight")
    return {name: drawn[name] for name in order if name in drawn}
