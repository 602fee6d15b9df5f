"""The simulated vehicle: model + actuator faults + limits, advanced one control period at a time.

Used unchanged by the offline engine and by the ROS plant node.
"""

import math

from .faults import FaultState, TimelineCursor
from .model import Dynamics, rk4_step, initial_state, STATE_SIZE
from .params import check_finite

ATTITUDE_LIMIT = math.radians(90.0)  # beyond this roll or pitch the trial counts as diverged


class Plant:
    """Integrates the vehicle over one control period with the rotor commands held constant.

    rotor commands  thrust each rotor is asked for, N (b_i w_i^2 with the nominal b_i)
    thrust_min/max  per-rotor saturation of the command, N; None = unlimited (the thesis)
    substeps        RK4 steps per control period
    """

    def __init__(self, params, model="simplified", substeps=1, uncertainty_reading="physical",
                 thrust_min=None, thrust_max=None, state=None, ground=False, powertrain=None):
        if not isinstance(substeps, int) or isinstance(substeps, bool) or not 1 <= substeps <= 1000:
            raise ValueError(f"physics_substeps must be an integer in 1..1000, got {substeps!r}")
        self.params = params
        self.model = model
        self.uncertainty_reading = uncertainty_reading
        self.substeps = substeps
        self.thrust_min = None if thrust_min is None else check_finite("thrust_min", thrust_min)
        self.thrust_max = None if thrust_max is None else check_finite("thrust_max", thrust_max)
        if self.thrust_min is not None and self.thrust_max is not None and self.thrust_min >= self.thrust_max:
            raise ValueError(f"thrust_min ({thrust_min}) must be below thrust_max ({thrust_max})")
        self.state = list(state) if state is not None else initial_state()
        if len(self.state) != STATE_SIZE:
            raise ValueError(f"state must have {STATE_SIZE} values")
        self.fault = FaultState()
        self._dyn = Dynamics(params, model, uncertainty_reading=uncertainty_reading)
        self.last_thrust = (0.0, 0.0, 0.0, 0.0)
        self.saturated = False
        self.ground = bool(ground)  # z >= 0: the vehicle rests on the floor until it lifts off
        self.powertrain = powertrain  # None: commands are thrusts; else PWM duties (Qball-X4)

    def set_fault(self, fault: FaultState):
        if (fault.mass_scale, fault.inertia_scale) != (self.fault.mass_scale, self.fault.inertia_scale):
            self._dyn = Dynamics(self.params, self.model, fault.mass_scale, fault.inertia_scale,
                                 self.uncertainty_reading)
        self.fault = fault

    def limit(self, commands):
        lo, hi = self.thrust_min, self.thrust_max
        if lo is None and hi is None:
            self.saturated = False
            return tuple(commands)
        out = []
        sat = False
        for c in commands:
            if lo is not None and c < lo:
                c, sat = lo, True
            elif hi is not None and c > hi:
                c, sat = hi, True
            out.append(c)
        self.saturated = sat
        return tuple(out)

    def step(self, commands, dt, t_next=0.0):
        """Advance by dt seconds under rotor thrust commands (N), or PWM duties with a powertrain."""
        h = dt / self.substeps
        s = self.state
        pt = self.powertrain
        f = None if pt else self.fault.applied_thrust(self.limit(commands))
        for _ in range(self.substeps):
            if pt:
                f = self.fault.applied_thrust(pt.thrust(commands, h))
            s = rk4_step(self._dyn, s, f, h)
            if self.ground and s[2] < 0.0:
                s[2] = 0.0
                s[5] = max(s[5], 0.0)
        if pt:
            pt.end_step(t_next, dt)
        self.state = s
        self.last_thrust = f
        return s

    def divergence(self):
        """None while the state is sane, else a short reason."""
        s = self.state
        if not all(math.isfinite(v) for v in s):
            return "non-finite state"
        if abs(s[6]) > ATTITUDE_LIMIT or abs(s[7]) > ATTITUDE_LIMIT:
            return "attitude beyond 90 deg"
        return None


class SteppedPlant:
    """A Plant with its fault timeline and integer-nanosecond clock: the lockstep core.

    ``advance(commands)`` applies the fault state in force at the current step time, then
    integrates one control period. The ROS plant node and the offline engine both use it, so
    faults switch on the same step in both.
    """

    def __init__(self, plant: Plant, dt_ns: int, timeline=((0, FaultState()),)):
        if dt_ns <= 0:
            raise ValueError("control period must be positive")
        self.plant = plant
        self.dt_ns = int(dt_ns)
        self.step_index = 0
        self.cursor = TimelineCursor(timeline)
        self.plant.set_fault(self.cursor.advance(0))

    @property
    def t_ns(self):
        return self.step_index * self.dt_ns

    def set_timeline(self, timeline):
        self.cursor.reset(timeline, self.t_ns)
        self.plant.set_fault(self.cursor.state)

    def advance(self, commands):
        self.plant.set_fault(self.cursor.advance(self.t_ns))
        self.plant.step(commands, self.dt_ns * 1e-9, (self.step_index + 1) * self.dt_ns * 1e-9)
        self.step_index += 1
        return self.plant.state
