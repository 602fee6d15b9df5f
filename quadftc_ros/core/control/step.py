"""One control step: the law, then the allocation, with the allocator's saturation fed back to the
laws that take it (the position loop's anti-windup, the adaptive law's freeze). The one composition
the offline engine and the controller node both run."""

import math

from ..faults.state import HELD, STUCK
from .allocation import Allocator

NAN = math.nan


class ControlStep:
    """control -> allocate for one controller (a law, or the position loop around one) and one
    geometry; ``known`` tells the allocator of faults as they become known."""

    def __init__(self, controller, geometry):
        self.controller = controller
        self.allocator = Allocator(geometry)
        self._known = None
        self._stuck = None  # the stuck rotors as told ({index: N or HELD})
        self._last = None  # the last step's rotor commands (what a rotor stuck at HELD holds)
        # the laws that take the allocator's saturation back (the position loop, the adaptive law)
        self._feedback = [law for law in (controller, getattr(controller, "inner", None)) if hasattr(law, "saturated")]

    def __call__(self, t, state, reference, known=None, controller=None):
        """``known``: the rotor effectiveness annunciated so far (None or all 1: healthy);
        ``controller``: another law to run this step (the failsafe's attitude law)."""
        if known is not self._known:
            stuck = getattr(known, "stuck", None)
            if stuck != self._stuck:
                self.allocator.set_stuck(None)
            if known is not None and known != self.allocator.effectiveness:
                self.allocator.set_effectiveness(known)
            if stuck != self._stuck:
                self._stuck = stuck
                if stuck:  # a rotor stuck as it was holds about what it was last commanded
                    last = self._last or [0.0] * len(known)
                    self.allocator.set_stuck({i: (last[i] if f == HELD else f) for i, f in stuck.items()})
            self._known = known
        out = (controller or self.controller).update(t, state, reference)
        alloc = self.allocator.allocate(out.u)
        self._last = alloc.thrust
        if self._feedback:
            sat = alloc.any_saturated
            for law in self._feedback:
                law.saturated = sat
        return out, alloc


class Belief(tuple):
    """The rotor effectiveness the allocator is told of, with ``stuck``: {rotor index: thrust N, or
    HELD for the thrust it had} of the rotors annunciated as stuck (unusable, effectiveness 0, but
    delivering that thrust: the allocator takes it off what the others must give)."""

    def __new__(cls, values, stuck=None):
        self = super().__new__(cls, values)
        self.stuck = stuck
        return self


def annunciated_belief(fault):
    """The annunciated part of a fault state: its known effectiveness, and which rotors it says
    are stuck (a Belief) when any is."""
    known = fault.known_effectiveness
    if not fault.modes:
        return known
    stuck = {i: m[1] for i, m in enumerate(fault.modes) if m[0] == STUCK and known[i] == 0.0}
    return Belief(known, stuck) if stuck else known


def allocator_belief(fault_source, fault, detector):
    """The rotor effectiveness the allocator is told of: the annunciated faults (of ``fault``, None
    before a schedule is known), the detector's beliefs, or nothing (None: healthy). The offline
    engine and the controller node both decide here."""
    if fault_source == "annunciated":
        return None if fault is None else annunciated_belief(fault)
    if fault_source == "detector":
        known, stuck = detector.believed_effectiveness()
        return Belief(known, stuck) if stuck else known
    return None


def rotor_health(names, values, rotor_names):
    """{rotor index: effectiveness} of a rotor health report (an outside FDI's belief: names of
    rotors and their effectiveness 0..1); ValueError naming what is wrong."""
    if len(names) != len(values):
        raise ValueError(f"rotor health: {len(names)} name(s) but {len(values)} value(s)")
    if not names:
        raise ValueError("rotor health: no rotor named")
    out = {}
    for name, v in zip(names, values):
        if name not in rotor_names:
            raise ValueError(f"rotor health: unknown rotor {name!r} (this vehicle has {', '.join(rotor_names)})")
        if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
            raise ValueError(f"rotor health: {name} must be an effectiveness in [0, 1], got {v!r}")
        out[rotor_names.index(name)] = float(v)
    return out


def with_health(known, health):
    """The allocator's belief with the rotor health reports applied: per rotor the lower of the
    two (``known`` None: healthy; ``health`` None or all 1: nothing reported)."""
    if health is None:
        return known
    if known is None:
        return health
    lower = tuple(k if k < h else h for k, h in zip(known, health))
    stuck = getattr(known, "stuck", None)
    return Belief(lower, stuck) if stuck else lower


def tracked(out, ref):
    """(x_ref, y_ref, z_ref, roll_ref, pitch_ref, yaw_ref) of a step, for the trace."""
    if out.reference is not None:
        return out.reference
    return (NAN, NAN, *ref.value)


def control_finite(u):
    """Whether the virtual control is finite (a non-finite one ends the trial as diverged)."""
    return math.isfinite(u[0] + u[1] + u[2] + u[3])
