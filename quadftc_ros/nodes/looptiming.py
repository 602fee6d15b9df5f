"""Timing of a periodic wall-clock loop (the realtime plant): jitter, missed deadlines, the real-time
factor and the age of the commands it steps with. Plain Python, fed with timestamps, so a test can
drive it with numbers whose answer is known.
"""

import math


def _percentile(sorted_values, q):
    if not sorted_values:
        return math.nan
    i = min(len(sorted_values) - 1, max(0, math.ceil(q * len(sorted_values)) - 1))
    return sorted_values[i]


class LoopTiming:
    """Ticks of a loop with period ``period`` s. A tick ``interval`` s after the previous one has
    jitter ``interval - period``. Missed deadlines are the periods the timer skipped: an rcl timer
    keeps its schedule, fires late rather than never while it is less than a period behind (the
    next tick then comes early), and skips the periods it fell a whole period behind. So the
    schedule is followed here: the period a tick belongs to is the last one due by then, anchored
    at the earliest a tick came (a tick can be late, never early); the periods between two ticks'
    are missed. A window that ends inside a stall takes those surely missed so far (their next
    period is due too). ``window()`` reports and restarts the current window; totals run on."""

    def __init__(self, period):
        if not period > 0:
            raise ValueError(f"period must be > 0 s, got {period}")
        self.period = period
        self.ticks = 0
        self.missed = 0
        self._last = None
        self._due = None  # when the period of the last tick was due (the schedule's phase)
        self._carried = 0  # missed deadlines a window reported before the tick that ends their stall
        self._reset(None)

    def _reset(self, now):
        self._w_start = now
        self._w_jitter = []
        self._w_missed = 0
        self._w_ticks = 0
        self._w_age = []

    def tick(self, now, command_age=None):
        """A tick at wall time ``now`` (s); ``command_age``: how old the command it used is, s."""
        if self._w_start is None:
            self._w_start = now
        if self._last is not None:
            self._w_jitter.append(now - self._last - self.period)
        n = self._skipped(now)
        if n < 0:  # earlier than the schedule as known: the schedule is this tick's (it was late before)
            self._due = now
        else:
            self.missed += n
            # (those the last window already reported, as it ended inside this stall, are its)
            self._w_missed += max(0, n - self._carried)
            self._due = now if self._due is None else self._due + (n + 1) * self.period
        self._carried = 0
        self._last = now
        self.ticks += 1
        self._w_ticks += 1
        if command_age is not None:
            self._w_age.append(command_age)

    def _skipped(self, now):
        """Periods after the last tick's that are surely missed at ``now`` (their successor is due
        too); -1 when ``now`` comes before the next period is due (0 before any tick)."""
        if self._due is None:
            return 0
        late = (now - (self._due + self.period)) / self.period
        return -1 if late < -1e-9 else math.floor(late + 1e-9)

    def window(self, now):
        """Figures of the window since the last call, then a new window."""
        wall = now - self._w_start if self._w_start is not None else 0.0
        # a window that ends inside a stall has the deadlines missed so far (the tick ending the
        # stall counts only the rest), so each window's ticks and missed deadlines fill its time
        pending = max(0, self._skipped(now))
        self._w_missed += pending
        jitter = sorted(abs(j) for j in self._w_jitter)
        age = sorted(self._w_age)
        out = {
            "ticks": self._w_ticks,
            "missed_deadlines": self._w_missed,
            "missed_deadlines_total": self.missed,
            "jitter_p99_ms": _percentile(jitter, 0.99) * 1e3,
            "jitter_max_ms": (jitter[-1] if jitter else math.nan) * 1e3,
            "real_time_factor": self._w_ticks * self.period / wall if wall > 0 else math.nan,
            "command_age_p50_ms": _percentile(age, 0.5) * 1e3,
            "command_age_max_ms": (age[-1] if age else math.nan) * 1e3,
        }
        self._reset(now)
        self._carried = pending
        return out
