"""What the rotors deliver for what they are commanded: their limits, the motor lag, the faults'
effectiveness (rotor and channel) and the rotors that stuck or float.

Plain functions over sequences, rotor vectors written into the caller's buffers: the plant runs
them as Python and the batch engine compiles these very functions. Limits are +-inf where a rotor
has none; a rotor without lag has time constant 0.
"""

import math

from ..faults.state import FLOAT, HELD, NORMAL, STUCK, unit_random
from .geometry import allocate_into, virtual


def clip(commands, lo, hi, out):
    """Each command clipped to its rotor's [lo, hi] into ``out``; True when any was."""
    saturated = False
    for i in range(len(commands)):
        c = commands[i]
        if c < lo[i]:
            c, saturated = lo[i], True
        elif c > hi[i]:
            c, saturated = hi[i], True
        out[i] = c
    return saturated


def lag_decay(tau, h, out):
    """exp(-h / tau) per rotor: how much of the gap to its command a lagged rotor keeps over a
    physics step of h s (0 for a rotor without lag)."""
    for i in range(len(tau)):
        out[i] = math.exp(-h / tau[i]) if tau[i] != 0.0 else 0.0
    return out


def lag(target, tau, decay, f):
    """Each rotor's thrust f (N) one physics step on towards ``target``: dF/dt = (F_cmd - F) / tau,
    integrated exactly (``decay`` from lag_decay)."""
    for i in range(len(f)):
        x = target[i]
        f[i] = x if tau[i] == 0.0 else x + (f[i] - x) * decay[i]
    return f


def apply_effectiveness(cmd, b, c, unit, allocation, out):
    """The rotor forces (N) the faults leave of ``cmd``: channel effectiveness c on the virtual
    control (for a quadrotor F = B_u^+ diag(c) B_u F_cmd; with more rotors the part of the command
    that makes no wrench is kept), then rotor effectiveness b per rotor."""
    n = len(cmd)
    if c[0] != 1.0 or c[1] != 1.0 or c[2] != 1.0 or c[3] != 1.0:
        u0, u1, u2, u3 = virtual(unit, cmd)
        if n == 4:
            allocate_into(allocation, (c[0] * u0, c[1] * u1, c[2] * u2, c[3] * u3), out)
        else:  # scale the wrench, keep the null-space part of the command
            allocate_into(allocation, ((c[0] - 1.0) * u0, (c[1] - 1.0) * u1, (c[2] - 1.0) * u2, (c[3] - 1.0) * u3), out)
            for i in range(n):
                out[i] = cmd[i] + out[i]
        for i in range(n):
            out[i] = b[i] * out[i]
        return out
    for i in range(n):
        out[i] = b[i] * cmd[i]
    return out


def latch_modes(new, old, first, latched, last_thrust):
    """The stuck and floating rotors of a new fault entry ``new`` (per rotor: mode, p1, p2, p3),
    after ``old``: ``latched`` per rotor (mode, p1, p2, p3) is what they deliver. A rotor stuck at
    HELD latches the thrust it delivered over the last physics step, unless it was stuck so before
    (it keeps what it latched). ``first``: the plant's first entry (nothing delivered yet)."""
    n = len(new)
    for i in range(n):
        mode = new[i][0]
        if mode == STUCK:
            if new[i][1] != HELD:
                latched[i][0], latched[i][1] = STUCK, new[i][1]
                latched[i][2] = latched[i][3] = 0.0
            elif first or not (
                old[i][0] == new[i][0] and old[i][1] == new[i][1] and old[i][2] == new[i][2] and old[i][3] == new[i][3]
            ):
                latched[i][0], latched[i][1] = STUCK, last_thrust[i]
                latched[i][2] = latched[i][3] = 0.0
        elif mode == FLOAT:
            latched[i][0], latched[i][1], latched[i][2], latched[i][3] = FLOAT, new[i][1], new[i][2], new[i][3]
        else:
            latched[i][0] = NORMAL
    return latched


def override(f, latched, step):
    """Stuck and floating rotors deliver their own thrust, whatever they were commanded: a stuck
    one its latched thrust, a floating one a seeded draw in its range for control step ``step``."""
    for i in range(len(f)):
        mode = latched[i][0]
        if mode == STUCK:
            f[i] = latched[i][1]
        elif mode == FLOAT:
            lo, hi = latched[i][1], latched[i][2]
            f[i] = lo + (hi - lo) * unit_random(latched[i][3], i, step)
    return f
