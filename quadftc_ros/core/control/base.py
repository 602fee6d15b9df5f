"""The controller contract."""

from typing import NamedTuple

from ..paramspec import CHANNELS  # noqa: F401  (the control channels, declared once)


class ControlOutput(NamedTuple):
    """One control decision.

    u          virtual control (u1..u4), N: total thrust and the body moments over the geometry's
               scales (moments = s_x u2, s_y u3, s_z u4; Geometry.wrench gives them)
    lyapunov   value of the controller's Lyapunov function at this instant (see each class)
    estimates  adaptive estimates alpha_hat (1/b*) per channel, or None
    reference  what was tracked, (x, y, z [m, world], roll, pitch, yaw [rad]), when the controller
               makes its own attitude references (position control); None: the given reference
    """

    u: tuple
    lyapunov: float
    estimates: tuple = None
    reference: tuple = None


def new_output(u, lyapunov, estimates, reference):
    """ControlOutput(u, lyapunov, estimates, reference), made as a tuple is (once every step)."""
    return tuple.__new__(ControlOutput, (u, lyapunov, estimates, reference))


class Controller:
    """Base class: subclasses implement ``update`` and, if stateful, ``reset``."""

    controller_type = "base"

    def reset(self):
        pass

    def update(self, t, state, reference):  # pragma: no cover - interface
        raise NotImplementedError
