"""The simulated vehicle: model + actuator faults + rotor limits and lag, advanced one control
period at a time. Used unchanged by the offline engine and by the ROS plant node.
"""

import math

from ..errors import DivergenceError
from ..faults.state import FLOAT, HELD, STUCK, FaultState, unit_random
from ..faults.timeline import TimelineCursor, merge_late
from ..vehicle.model import PITCH, RATES_KIND, ROLL, VZ, Dynamics, PlantState, Z, rk4_step

ATTITUDE_LIMIT = math.radians(90.0)  # beyond this roll or pitch the trial counts as diverged
POSITION_BOX = 50.0  # m from the setpoint: beyond it a position-controlled trial counts as diverged


class Plant:
    """Integrates the vehicle over one control period with the rotor commands held constant.

    rotor commands  thrust each rotor is asked for, N (b_i w_i^2 with the nominal b_i)
    limits          each rotor's [thrust_min, thrust_max] from the geometry saturate its command
    lag             a rotor with a time constant tau follows its command as dF/dt = (F_cmd - F)/tau,
                    integrated exactly over each physics step
    substeps        RK4 steps per control period
    powertrain      None: commands are thrusts; else PWM duties through battery and motors
                    (the Qball-X4, injected by the caller; it replaces limits and lag)

    A stuck or floating rotor (FaultState.modes) delivers its fault's thrust whatever it is
    commanded, after limits, lag and powertrain (which go on following the command underneath,
    so a rotor that recovers resumes from its command). A rotor stuck at HELD keeps the thrust it
    delivered over the physics step before it stuck; a floating one draws a new thrust each
    control step ``step_k`` from its seed.
    """

    def __init__(
        self,
        params,
        model="simplified",
        substeps=1,
        uncertainty_reading="physical",
        state=None,
        ground=False,
        powertrain=None,
    ):
        if not isinstance(substeps, int) or isinstance(substeps, bool) or not 1 <= substeps <= 1000:
            raise ValueError(f"physics_substeps must be an integer in 1..1000, got {substeps!r}")
        self.params = params
        self.geometry = geo = params.geometry
        self.model = model
        self.uncertainty_reading = uncertainty_reading
        self.substeps = substeps
        state = state if state is not None else PlantState.initial(model=model)
        if state.rates_kind != RATES_KIND[model]:
            raise ValueError(f"state holds {state.rates_kind} rates; model {model!r} keeps {RATES_KIND[model]} rates")
        self._s = state.to_vector()
        self.fault = FaultState.healthy(geo.count)
        self._dyn = Dynamics(params, model, uncertainty_reading=uncertainty_reading)
        self._lo, self._hi = geo.thrust_limits()
        self._limited = geo.limited
        self._tau = tuple(r.time_constant for r in geo.rotors) if geo.lagged else None
        self._rotor_thrust = [0.0] * geo.count  # lagged rotors' thrust state, N
        self.last_thrust = (0.0,) * geo.count
        self.saturated = False
        self._overrides = None  # ((rotor index, mode, p1, p2, p3), ...) of stuck and floating rotors
        self.step_k = 0  # the control step being taken (a floating rotor's draw)
        self.ground = bool(ground)  # z >= 0: the vehicle rests on the floor until it lifts off
        self.powertrain = powertrain

    @property
    def state(self):
        return PlantState.from_vector(self._s, RATES_KIND[self.model])

    def set_fault(self, fault: FaultState):
        if (fault.mass_scale, fault.inertia_scale) != (self.fault.mass_scale, self.fault.inertia_scale):
            self._dyn = Dynamics(
                self.params, self.model, fault.mass_scale, fault.inertia_scale, self.uncertainty_reading
            )
        if fault.modes != self.fault.modes:
            old = self.fault.modes or ()
            out = []
            for i, m in enumerate(fault.modes or ()):
                if m[0] == STUCK:
                    if m[1] != HELD:
                        out.append((i, STUCK, m[1], 0.0, 0.0))
                    elif i < len(old) and old[i] == m:  # still stuck: keeps the thrust it latched
                        out.append(next(o for o in self._overrides if o[0] == i))
                    else:
                        out.append((i, STUCK, self.last_thrust[i], 0.0, 0.0))
                elif m[0] == FLOAT:
                    out.append((i, FLOAT, *m[1:]))
            self._overrides = tuple(out) or None
        self.fault = fault

    def _override(self, f):
        """The delivered thrusts with the stuck and floating rotors' own."""
        f = list(f)
        for i, mode, p1, p2, p3 in self._overrides:
            f[i] = p1 if mode == STUCK else p1 + (p2 - p1) * unit_random(p3, i, self.step_k)
        return tuple(f)

    def limit(self, commands):
        """Commands clipped to each rotor's limits; ``saturated`` says whether any was."""
        if not self._limited:
            self.saturated = False
            return tuple(commands)
        out = []
        sat = False
        for c, lo, hi in zip(commands, self._lo, self._hi):
            if lo is not None and c < lo:
                c, sat = lo, True
            elif hi is not None and c > hi:
                c, sat = hi, True
            out.append(c)
        self.saturated = sat
        return tuple(out)

    def _lagged(self, target, h):
        f = self._rotor_thrust
        for i, (tau, x) in enumerate(zip(self._tau, target)):
            f[i] = x if tau == 0.0 else x + (f[i] - x) * math.exp(-h / tau)
        return tuple(f)

    def step(self, commands, dt, t_next=0.0):
        """Advance by dt seconds under rotor thrust commands (N), or PWM duties with a powertrain."""
        if len(commands) != self.geometry.count:
            raise ValueError(f"expected {self.geometry.count} rotor commands, got {len(commands)}")
        h = dt / self.substeps
        s = self._s
        pt = self.powertrain
        geo = self.geometry
        target = None if pt else self.limit(commands)
        ov = self._overrides
        f = None if (pt or self._tau) else self.fault.applied_thrust(target, geo)
        if ov and f is not None:
            f = self._override(f)
        for _ in range(self.substeps):
            if pt:
                f = self.fault.applied_thrust(pt.thrust(commands, h), geo)
            elif self._tau:
                f = self.fault.applied_thrust(self._lagged(target, h), geo)
            if ov and (pt or self._tau):
                f = self._override(f)
            s = rk4_step(self._dyn, s, f, h)
            if self.ground and s[Z] < 0.0:
                s[Z] = 0.0
                s[VZ] = max(s[VZ], 0.0)
        if pt:
            pt.end_step(t_next, dt)
        self._s = s
        self.last_thrust = f

    def divergence(self):
        """None while the state is sane, else a DivergenceError saying why."""
        s = self._s
        if not math.isfinite(sum(s)):  # a NaN or inf anywhere (or values near 1e308: diverged anyway)
            return DivergenceError("non-finite state")
        if abs(s[ROLL]) > ATTITUDE_LIMIT or abs(s[PITCH]) > ATTITUDE_LIMIT:
            return DivergenceError("attitude beyond 90 deg")
        return None


class SteppedPlant:
    """A Plant with its fault timeline and integer-nanosecond clock: the lockstep core.

    ``advance(commands)`` applies the fault state in force at the current step time, then
    integrates one control period. The ROS plant node and the offline engine both use it, so
    faults switch on the same step in both.
    """

    def __init__(self, plant: Plant, dt_ns: int, timeline=None, setpoints=None, position_box=50.0):
        """``setpoints``: under position control, the waypoint reference (t -> Setpoint relative to
        the start); the trial counts as diverged when the vehicle is more than ``position_box`` m
        from its setpoint. The plant is the judge, so both engines stop on the same step."""
        if dt_ns <= 0:
            raise ValueError("control period must be positive")
        self.plant = plant
        self.setpoints = setpoints
        self.position_box = position_box
        self.origin = plant.state.position
        self.dt_ns = int(dt_ns)
        self.step_index = 0
        self.timeline = tuple(timeline or ((0, FaultState.healthy(plant.geometry.count)),))
        self.cursor = TimelineCursor(self.timeline)
        self.plant.set_fault(self.cursor.state)

    @property
    def t_ns(self):
        return self.step_index * self.dt_ns

    def set_timeline(self, timeline):
        """Follow ``timeline`` from the current step on. The steps already taken stay as they
        were: a change it asks for in the past applies now (``merge_late``). Returns the
        (requested_ns, applied_ns) of such late changes; ``self.timeline`` is what was applied."""
        merged, late = merge_late(self.timeline, timeline, self.t_ns)
        self.timeline = tuple(merged)
        self.cursor.reset(self.timeline, self.t_ns)
        self.plant.set_fault(self.cursor.state)
        return late

    def fault_now(self):
        """The fault state in force at the current step (what the next ``advance`` applies)."""
        return self.cursor.advance(self.t_ns)

    def divergence(self):
        """The plant's own divergence, or leaving the position box around the setpoint."""
        d = self.plant.divergence()
        if d or self.setpoints is None:
            return d
        sp = self.setpoints(self.t_ns * 1e-9)
        target = tuple(o + s for o, s in zip(self.origin, sp.position))
        if not math.dist(self.plant.state.position, target) <= self.position_box:
            return DivergenceError(f"position error beyond {self.position_box:g} m")
        return None

    def advance(self, commands):
        self.plant.set_fault(self.fault_now())
        self.plant.step_k = self.step_index
        self.plant.step(commands, self.dt_ns * 1e-9, (self.step_index + 1) * self.dt_ns * 1e-9)
        self.step_index += 1
