"""Gaps in a recording: per per-step topic, its first stamp and the stretches of steps it skipped.
A topic's messages arrive in order (reliable, one writer), so a gap is a jump of more than one
control period between two consecutive stamps; the same stamp again is a re-sent step, not a gap."""


class StepGaps:
    def __init__(self, dt_ns):
        self.dt_ns = int(dt_ns)
        self.first = {}  # topic -> first stamp seen
        self._last = {}
        self._gaps = []  # (topic, first step missing, steps missing)

    def see(self, topic, stamp):
        last = self._last.get(topic)
        if last is None:
            self.first[topic] = stamp
        elif stamp > last + self.dt_ns:
            self._gaps.append((topic, last // self.dt_ns + 1, (stamp - last) // self.dt_ns - 1))
        if last is None or stamp > last:
            self._last[topic] = stamp

    def gaps(self):
        """[{topic, first_step, steps}], by topic and step."""
        return [{"topic": t, "first_step": s, "steps": n} for t, s, n in sorted(self._gaps)]
