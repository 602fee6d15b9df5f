"""The simulated vehicle: model + actuator faults + rotor limits and lag, advanced one control
period at a time. Used unchanged by the offline engine and by the ROS plant node.
"""

import math

from ..errors import DivergenceError
from ..faults.state import NORMAL, FaultState
from ..faults.timeline import TimelineCursor, merge_late
from ..vehicle.actuators import apply_effectiveness, clip, lag, lag_decay, latch_modes, override
from ..vehicle.disturbance import Air, about_mass_centre
from ..vehicle.model import PITCH, RATES_KIND, ROLL, STILL_AIR, Dynamics, TrueState, on_ground, rk4

ATTITUDE_LIMIT = math.radians(90.0)  # beyond this roll or pitch the trial counts as diverged
POSITION_BOX = 50.0  # m from the setpoint: beyond it a position-controlled trial counts as diverged


REASONS = ("", "non-finite state", "attitude beyond 90 deg", "position error beyond {box:g} m", "non-finite control")
FINITE, NON_FINITE, TILTED, LEFT_BOX, NON_FINITE_CONTROL = range(5)  # divergence codes (REASONS)
NORMAL_MODE = (NORMAL, 0.0, 0.0, 0.0)


def divergence_code(s, attitude_limit):
    """FINITE while the state is sane, else why not: NON_FINITE (a NaN or inf anywhere, or values
    near 1e308: diverged anyway) or TILTED (roll or pitch beyond the limit)."""
    total = 0.0
    for x in s:
        total += x
    if not math.isfinite(total):
        return NON_FINITE
    if abs(s[ROLL]) > attitude_limit or abs(s[PITCH]) > attitude_limit:
        return TILTED
    return FINITE


def outside_box(s, target, box):
    """Whether the vehicle at state s is more than ``box`` m from ``target`` (x, y, z)."""
    dx, dy, dz = s[0] - target[0], s[1] - target[1], s[2] - target[2]
    return not math.sqrt(dx * dx + dy * dy + dz * dz) <= box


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
    control step ``step_k`` from its seed. The step's parts are core/vehicle's functions
    (actuators, model), which the batch engine compiles.

    The lockstep core: ``advance(commands)`` applies the fault state of the ``timeline`` in force at
    the current step (``t_ns``, integer nanoseconds of a ``dt_ns`` control period), then integrates
    one period. The ROS plant node and the offline engine both use it, so faults switch on the same
    step in both. ``setpoints``: under position control, the waypoint reference (t -> Setpoint
    relative to the start); the trial counts as diverged when the vehicle is more than
    ``position_box`` m from its setpoint. The plant is the judge, so both engines stop on the same
    step.
    """

    def __init__(
        self,
        params,
        model="simplified",
        substeps=1,
        uncertainty_reading="physical",
        state=None,
        ground=False,
        ground_friction=0.0,
        powertrain=None,
        dt_ns=1_000_000,
        timeline=None,
        setpoints=None,
        position_box=POSITION_BOX,
        disturbance=None,
    ):
        if not isinstance(substeps, int) or isinstance(substeps, bool) or not 1 <= substeps <= 1000:
            raise ValueError(f"physics_substeps must be an integer in 1..1000, got {substeps!r}")
        if dt_ns <= 0:
            raise ValueError("control period must be positive")
        self.params = params
        self.geometry = geo = params.geometry
        self.model = model
        self.uncertainty_reading = uncertainty_reading
        self.substeps = substeps
        state = state if state is not None else TrueState.initial(model=model)
        if state.rates_kind != RATES_KIND[model]:
            raise ValueError(f"state holds {state.rates_kind} rates; model {model!r} keeps {RATES_KIND[model]} rates")
        self._s = state.to_vector()
        n = geo.count
        self.fault = FaultState.healthy(n)
        self._dyn = Dynamics(params, model, uncertainty_reading=uncertainty_reading)
        self._lo, self._hi = geo.thrust_limits()
        self._limited = geo.limited
        self._tau = tuple(r.time_constant for r in geo.rotors)
        self._lagged = geo.lagged
        self._decay, self._decay_h = [0.0] * n, None
        self._rotor_thrust = [0.0] * n  # lagged rotors' thrust state, N
        self._target = [0.0] * n
        self._f = [0.0] * n
        self.last_thrust = (0.0,) * n
        self.saturated = False
        self._latched = [list(NORMAL_MODE) for _ in range(n)]  # what stuck and floating rotors deliver
        self._overridden = False
        self.step_k = 0  # the control step being taken (a floating rotor's draw)
        self.ground = bool(ground)  # z >= 0: the vehicle rests on the floor until it lifts off
        self._mu_g = float(ground_friction) * params.gravity  # the floor's friction deceleration, m/s^2
        self.powertrain = powertrain
        self.setpoints = setpoints
        self.position_box = position_box
        self.origin = self._s[0:3]
        self.dt_ns = int(dt_ns)
        self.step_index = 0
        self.t_ns = 0
        self.timeline = tuple(timeline or ((0, FaultState.healthy(n)),))
        self.cursor = TimelineCursor(self.timeline)
        self.set_fault(self.cursor.state)
        # wind and gusts (the air's velocity over each control period) and a centre of mass offset
        self.disturbance = disturbance
        self.air = Air(disturbance, self.dt_ns * 1e-9) if disturbance is not None and disturbance.windy else None
        self._cog = tuple(disturbance.cog_offset) if disturbance is not None and disturbance.offset else None

    @property
    def state(self):
        return TrueState.from_vector(self._s, RATES_KIND[self.model])

    @property
    def vector(self):
        """The state as the step functions take it: 12 floats (TrueState.to_vector)."""
        return self._s

    def set_fault(self, fault: FaultState):
        if fault is self.fault:
            return
        if (fault.mass_scale, fault.inertia_scale) != (self.fault.mass_scale, self.fault.inertia_scale):
            self._dyn = Dynamics(
                self.params, self.model, fault.mass_scale, fault.inertia_scale, self.uncertainty_reading
            )
        if fault.modes != self.fault.modes:
            normal = (NORMAL_MODE,) * self.geometry.count
            latch_modes(fault.modes or normal, self.fault.modes or normal, False, self._latched, self.last_thrust)
            self._overridden = fault.modes is not None
        self.fault = fault

    def limit(self, commands):
        """Commands clipped to each rotor's limits; ``saturated`` says whether any was."""
        if not self._limited:
            self.saturated = False
            return tuple(commands)
        out = [0.0] * len(commands)
        self.saturated = clip(commands, self._lo, self._hi, out)
        return tuple(out)

    def step(self, commands, dt, t_next=0.0):
        """Advance by dt seconds under rotor thrust commands (N), or PWM duties with a powertrain."""
        geo = self.geometry
        if len(commands) != len(self._f):
            raise ValueError(f"expected {geo.count} rotor commands, got {len(commands)}")
        h = dt / self.substeps
        s = self._s
        pt = self.powertrain
        unit, allocation = geo.unit, geo.allocation
        b, c = self.fault.rotor_effectiveness, self.fault.channel_effectiveness
        dyn = self._dyn
        model = dyn.model
        f = self._f
        air = self.air.velocity if self.air is not None else STILL_AIR
        cog = self._cog
        target = commands
        if pt is None:
            if self._limited:
                target = self._target
                self.saturated = clip(commands, self._lo, self._hi, target)
            else:
                self.saturated = False
            if self._lagged and h != self._decay_h:
                lag_decay(self._tau, h, self._decay)
                self._decay_h = h
            elif not self._lagged:
                apply_effectiveness(target, b, c, unit, allocation, f)
                if self._overridden:
                    override(f, self._latched, self.step_k)
        for _ in range(self.substeps):
            if pt is not None:
                apply_effectiveness(pt.thrust(commands, h), b, c, unit, allocation, f)
            elif self._lagged:
                apply_effectiveness(lag(target, self._tau, self._decay, self._rotor_thrust), b, c, unit, allocation, f)
            if self._overridden and (pt is not None or self._lagged):
                override(f, self._latched, self.step_k)
            w = dyn.wrench(f) if cog is None else about_mass_centre(dyn.wrench(f), cog)
            s = rk4(s, h, w, model, air)
            if self.ground:
                s = on_ground(s, self._mu_g * h)
        if pt is not None:
            pt.end_step(t_next, dt)
        self._s = s
        self.last_thrust = tuple(f)

    def set_timeline(self, timeline):
        """Follow ``timeline`` from the current step on. The steps already taken stay as they
        were: a change it asks for in the past applies now (``merge_late``). Returns the
        (requested_ns, applied_ns) of such late changes; ``self.timeline`` is what was applied."""
        merged, late = merge_late(self.timeline, timeline, self.t_ns)
        self.timeline = tuple(merged)
        self.cursor.reset(self.timeline, self.t_ns)
        self.set_fault(self.cursor.state)
        return late

    def fault_now(self):
        """The fault state in force at the current step (what the next ``advance`` applies)."""
        return self.cursor.advance(self.t_ns)

    def advance(self, commands, fault=None):
        """One control period under ``commands``; ``fault``: the state fault_now gave for this step
        (looked up again when not given)."""
        self.set_fault(self.fault_now() if fault is None else fault)
        self.step_k = self.step_index
        self.step(commands, self.dt_ns * 1e-9, (self.step_index + 1) * self.dt_ns * 1e-9)
        if self.air is not None:
            self.air.advance()
        self.step_index += 1
        self.t_ns = self.step_index * self.dt_ns

    def divergence(self):
        """None while the trial can go on, else a DivergenceError saying why: a state that is not
        sane, or, under position control, leaving the position box around the setpoint."""
        code = divergence_code(self._s, ATTITUDE_LIMIT)
        if code:
            return DivergenceError(REASONS[code])
        if self.setpoints is None:
            return None
        p = self.setpoints(self.t_ns * 1e-9).position
        o = self.origin
        if outside_box(self._s, (o[0] + p[0], o[1] + p[1], o[2] + p[2]), self.position_box):
            return DivergenceError(REASONS[LEFT_BOX].format(box=self.position_box))
        return None
