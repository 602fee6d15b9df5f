"""The rule for gains changed while a controller flies (``ros2 param set``): a jump can
destabilise (a gain of 1e6 set from outside diverged the vehicle in 0.18 s), so each change of a
gain may scale it by at most ``step`` (default 2: from half to double) and a gain may change again
only ``interval`` s of sim time after its last change (default 0.5 s: at most 4x a second). Gains
are the feedback gains; limits, bounds and switches are not. Plain Python: the controller node
applies it to every set after start-up, and records every change it accepts."""

GAIN_PREFIXES = ("lyapunov.ka", "lyapunov.kb", "adaptive.c1", "adaptive.c2", "adaptive.gamma")
GAIN_NAMES = ("position.kp", "position.kd", "position.ki")


def is_gain(name):
    return name.startswith(GAIN_PREFIXES) or name in GAIN_NAMES


def change_problem(name, old, new, t, last_change_t, step, interval):
    """Why the change of gain ``name`` from ``old`` to ``new`` at sim time ``t`` is refused, or None.
    ``last_change_t``: the sim time of its last accepted change (None: never changed)."""
    if not is_gain(name) or new == old:
        return None
    if old > 0.0 and not (old / step <= new <= old * step):
        return (
            f"{name}: {old:g} -> {new:g} is a jump of {new / old:.3g}x; a live change may scale a gain by "
            f"{1 / step:g}..{step:g}x (live_gain_step; change it in steps)"
        )
    if last_change_t is not None and t is not None and t - last_change_t < interval - 1e-12:
        return (
            f"{name}: changed {t - last_change_t:.3f} s of sim time ago; a gain may change again after "
            f"{interval:g} s (live_gain_interval)"
        )
    return None
