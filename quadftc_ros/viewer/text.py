"""The text view of a running trial (`quadftc watch`), as plain numbers: one line per period of
sim time (state, error to the reference, tilt, rotor thrusts) and one per event (a change of the
true effectiveness, of the controller's modes, a detector verdict, the trial's end). Each line is
a dict too (``--json``: one JSON object a line)."""

import math

from ..core.vehicle.frames import euler_of_quaternion
from .scene import Decimator

END_STATES = ("finished", "diverged", "failed")


def tilt_deg(quaternion):
    """Angle between the body z axis and the world's, deg (R33 = 1 - 2 (x^2 + y^2))."""
    x, y, _, _ = quaternion
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))


def error(position, reference):
    """Distance to the reference, m: over x, y, z where the controller has them, else |z error|
    (the thesis' laws hold altitude only); None without a reference."""
    if reference is None:
        return None
    pairs = [(p, r) for p, r in zip(position, reference) if math.isfinite(r)]
    if not pairs:
        return None
    return math.sqrt(sum((p - r) ** 2 for p, r in pairs))


class TextView:
    """Keeps the newest thrusts, reference and effectiveness; ``state`` gives the period's line
    (or None between periods), the ``on_*`` methods the event lines."""

    def __init__(self, every=1.0):
        self.decimator = Decimator(1.0 / every)
        self.thrust = self.reference = self.effectiveness = None
        self.modes = {}
        self._verdict = None
        self.t = 0.0

    def set_thrust(self, thrust):
        self.thrust = [float(f) for f in thrust]

    def set_reference(self, position):
        self.reference = tuple(float(v) for v in position)

    def state(self, t, position, quaternion):
        self.t = t
        if not self.decimator.keep(t):
            return None
        yaw = math.degrees(euler_of_quaternion(*quaternion)[2])
        e = error(position, self.reference)
        d = {
            "kind": "state",
            "t": t,
            "position": list(position),
            "error": e,
            "tilt_deg": tilt_deg(quaternion),
            "yaw_deg": yaw,
            "thrust": self.thrust,
        }
        pos = " ".join(f"{v:+8.3f}" for v in position)
        text = f"t={t:8.3f} s  position {pos} m  error {'-' if e is None else f'{e:.3f}'} m"
        text += f"  tilt {d['tilt_deg']:5.1f} deg  yaw {yaw:+7.1f} deg"
        if self.thrust is not None:
            text += "  thrust " + " ".join(f"{f:5.2f}" for f in self.thrust) + " N"
        return d, text

    def on_effectiveness(self, values):
        """A line when the true effectiveness changes (the first one only where it is not nominal)."""
        new = [float(b) for b in values]
        old, self.effectiveness = self.effectiveness, new
        if old is None and all(b == 1.0 for b in new) or old == new:
            return None
        changed = [i for i, b in enumerate(new) if old is None or old[i] != b]
        said = ", ".join(f"rotor {i + 1} {'' if old is None else f'{old[i]:g} -> '}{new[i]:g}" for i in changed)
        return {"kind": "effectiveness", "t": self.t, "effectiveness": new}, f"t={self.t:8.3f} s  effectiveness: {said}"

    def on_modes(self, modes):
        """A line per controller mode that engaged or changed (the failsafe, the spin recovery)."""
        out = []
        for name, d in (modes or {}).items() if isinstance(modes, dict) else ():
            if self.modes.get(name) != d:
                self.modes[name] = d
                if d is not None:
                    out.append(
                        ({"kind": "mode", "t": self.t, "mode": name, "state": d}, f"t={self.t:8.3f} s  {name}: {d}")
                    )
        return out

    def on_detection(self, verdict):
        """A line when the detector's verdicts change (they are re-sent while they stand)."""
        if verdict == self._verdict:
            return None
        self._verdict = verdict
        return {"kind": "detection", "t": self.t, "verdict": verdict}, f"t={self.t:8.3f} s  detector: {verdict}"

    def on_status(self, status):
        """The trial's end, or None while it runs."""
        state = status.get("state") if isinstance(status, dict) else None
        if state not in END_STATES:
            return None
        reason = f": {status['reason']}" if status.get("reason") else ""
        return {"kind": "end", **status}, f"t={status.get('t', self.t):8.3f} s  trial {state}{reason}"
