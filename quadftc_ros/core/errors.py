"""Domain exceptions. They subclass ValueError so callers can catch either."""


class QuadFTCError(ValueError):
    """Base class of every validation error raised by the core."""


class FaultError(QuadFTCError):
    """A fault or uncertainty event (or command) is malformed or out of range."""


class ScenarioError(QuadFTCError):
    """A scenario file is malformed. The message names the file, the key and the reason."""

    def __init__(self, source, key, reason):
        from .textio import printable  # control characters never reach a log or terminal raw

        self.source = printable(source)
        self.key = printable(key)[:120]
        self.reason = printable(reason)
        super().__init__(f"{self.source}: {self.key}: {self.reason}")


class ParameterError(QuadFTCError):
    """A gain, limit or vehicle parameter is out of its valid range."""


class DivergenceError(QuadFTCError):
    """The simulated vehicle left the states a trial can continue from (non-finite, inverted).
    Returned (not raised) by Plant.divergence; ``reason`` is the short text the metrics carry."""

    def __init__(self, reason):
        self.reason = str(reason)
        super().__init__(self.reason)
