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


def build_controller(kind, params, gains):
    """A controller of ``kind`` for nominal vehicle ``params`` with validated ``gains``."""
    if kind not in CONTROLLERS:
        raise ValueError(f"controller type must be one of {', '.join(CONTROLLER_TYPES)}, got {kind!r}")
    return CONTROLLERS[kind][0](params, gains)
