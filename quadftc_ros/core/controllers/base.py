"""The controller contract."""

from dataclasses import dataclass

CHANNELS = ("z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class ControlOutput:
    """One control decision.

    u          virtual control (u1..u4), N: total thrust and the roll/pitch/yaw thrust
               differences (moments are l*u2, l*u3, yaw_moment_arm*u4)
    lyapunov   value of the controller's Lyapunov function at this instant (see each class)
    estimates  adaptive estimates alpha_hat (1/b*) per channel, or None
    """

    u: tuple
    lyapunov: float
    estimates: tuple = None


class Controller:
    """Base class: subclasses implement ``update`` and, if stateful, ``reset``."""

    kind = "base"

    def reset(self):
        pass

    def update(self, t, state, reference):  # pragma: no cover - interface
        raise NotImplementedError
