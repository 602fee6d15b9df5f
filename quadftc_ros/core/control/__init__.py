"""Controllers behind one contract: ``update(t, state, reference) -> ControlOutput``.

Time, state and reference are passed in; the controller keeps only its own internal state
(the adaptive estimates), so it can run against any state source.
"""

from .adaptive import AdaptiveController, AdaptiveGains
from .base import Controller, ControlOutput
from .lyapunov import LyapunovController, LyapunovGains

CONTROLLER_TYPES = ("lyapunov", "adaptive")

__all__ = [
    "ControlOutput",
    "Controller",
    "LyapunovController",
    "LyapunovGains",
    "AdaptiveController",
    "AdaptiveGains",
    "CONTROLLER_TYPES",
    "CONTROLLERS",
    "build_controller",
]

CONTROLLERS = {"lyapunov": (LyapunovController, LyapunovGains), "adaptive": (AdaptiveController, AdaptiveGains)}


def build_controller(controller_type, params, gains):
    """A controller of type ``controller_type`` for nominal vehicle ``params`` with validated ``gains``."""
    if controller_type not in CONTROLLERS:
        raise ValueError(f"controller type must be one of {', '.join(CONTROLLER_TYPES)}, got {controller_type!r}")
    return CONTROLLERS[controller_type][0](params, gains)
