"""What the live view draws, as plain numbers (no rerun, no rclpy): the vehicle's arms and rotors
in its body frame, each rotor's colour by its share of its thrust range, the thrust arrows, the
pose, and which samples of a stream the view keeps (decimation by sim time).

A rotor is drawn grey once it no longer answers its command (true effectiveness 0: failed, stuck
or floating; its thrust arrow still shows what it delivers), otherwise from green (at its lower
limit) through yellow to red (at its upper limit).
"""

import json
import math
from dataclasses import dataclass

from ..core.vehicle.frames import euler_to_quaternion
from ..core.vehicle.geometry import rotor_names

ARROW_M_PER_N = 0.05  # thrust arrows: metres of arrow per newton
FAILED = (128, 128, 128, 255)


@dataclass(frozen=True)
class Frame:
    """What the view needs of a rotor geometry: per rotor its position and thrust axis (body, m)
    and thrust limits (N; inf where unlimited). From a RotorGeometry, or from the JSON the plant
    publishes on /quadftc/vehicle (RotorGeometry.describe)."""

    positions: tuple
    axes: tuple
    lo: tuple
    hi: tuple

    @classmethod
    def of(cls, geometry):
        lo, hi = geometry.thrust_limits()
        rotors = geometry.rotors
        return cls(tuple(tuple(r.position) for r in rotors), tuple(tuple(r.axis) for r in rotors), tuple(lo), tuple(hi))

    @classmethod
    def from_description(cls, d):
        rotors = d["rotors"]

        def limit(v, default):
            return float(v) if v is not None else default

        return cls(
            tuple(tuple(map(float, r["position"])) for r in rotors),
            tuple(tuple(map(float, r.get("axis", (0.0, 0.0, 1.0)))) for r in rotors),
            tuple(limit(r.get("thrust_min"), -math.inf) for r in rotors),
            tuple(limit(r.get("thrust_max"), math.inf) for r in rotors),
        )

    @classmethod
    def from_json(cls, text):
        """The frame of /quadftc/vehicle's JSON text; ValueError saying what is wrong with it."""
        try:
            return cls.from_description(json.loads(text))
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{type(exc).__name__}: {exc}") from None

    @property
    def count(self):
        return len(self.positions)

    @property
    def names(self):
        return rotor_names(self.count)


def arms(frame):
    """One segment per rotor, from the body origin to the rotor (body frame, m)."""
    return [[(0.0, 0.0, 0.0), p] for p in frame.positions]


def rotor_positions(frame):
    return list(frame.positions)


def share(thrust, lo, hi):
    """Where ``thrust`` sits in [lo, hi] (0 .. 1; an unlimited rotor: against twice hover, given as hi)."""
    span = hi - lo
    if not span > 0.0 or not math.isfinite(span):
        return 0.0
    return max(0.0, min(1.0, (thrust - lo) / span))


def thrust_colour(s):
    """RGBA for a thrust share s in [0, 1]: green at 0, yellow at 0.5, red at 1."""
    s = max(0.0, min(1.0, s))
    if s <= 0.5:
        return (int(round(510 * s)), 200, 0, 255)
    return (255, int(round(200 * (2.0 - 2.0 * s))), 0, 255)


def rotor_colours(thrust, lo, hi, effectiveness):
    """Per rotor RGBA: FAILED where the true effectiveness is 0, else by thrust share."""
    out = []
    for i, f in enumerate(thrust):
        if effectiveness is not None and not effectiveness[i] > 0.0:
            out.append(FAILED)
        else:
            out.append(thrust_colour(share(f, lo[i], hi[i])))
    return out


def thrust_arrows(frame, thrust, scale=ARROW_M_PER_N):
    """(origins, vectors) in the body frame: from each rotor along its thrust axis, ``scale`` m/N."""
    origins, vectors = [], []
    for p, axis, f in zip(frame.positions, frame.axes, thrust):
        origins.append(p)
        f = f if math.isfinite(f) else 0.0
        vectors.append(tuple(a * f * scale for a in axis))
    return origins, vectors


def pose(x, y, z, roll, pitch, yaw):
    """(translation, quaternion x, y, z, w) of the body in the world frame."""
    return (x, y, z), euler_to_quaternion(roll, pitch, yaw)


def display_limits(frame, hover):
    """Per rotor (lo, hi) for the colours: the rotor limits, or 0 .. 2 x hover where unlimited."""
    lo = [a if math.isfinite(a) else 0.0 for a in frame.lo]
    hi = [b if math.isfinite(b) else 2.0 * hover for b in frame.hi]
    return lo, hi


class Decimator:
    """Keeps one sample per 1/rate of sim time (the first, then the first at or after each next
    tick), so a view gets at most ``rate`` samples per simulated second whatever the control rate."""

    def __init__(self, rate):
        if not rate > 0.0:
            raise ValueError(f"rate must be positive, got {rate}")
        self.period = 1.0 / rate
        self._next = None

    def due(self, t):
        """Whether ``keep(t)`` would keep t (without advancing)."""
        return self._next is None or t >= self._next - 1e-9

    def keep(self, t):
        if self.due(t):
            self._next = (math.floor(t / self.period + 1e-9) + 1) * self.period
            return True
        return False
