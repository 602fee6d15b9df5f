"""The batch engine: many trials at once, compiled, on every core.

``run_batch(scenarios)`` runs each scenario as the single-trial engine (core/sim/engine.py) would and
returns, per member, the trial's metrics (the keys of its result JSON that describe the run:
final, RMS and peak errors, settling, overshoot, position metrics, divergence, steps, estimates)
and the final state. Same equations, same step order, same zero-order hold and RK4: the tests
hold the two engines to 1e-9 on every scenario the batch engine takes.

What it takes: the thesis' controllers (Lyapunov, adaptive) and the position loop around either,
every model and geometry, rotor limits and lag, rotor losses and failures, stuck and floating
rotors, channel losses and mass/inertia uncertainty at any time (intermittent faults included:
they are switches), annunciated or silent, silent degradation ramps (evaluated at each step's
time, as FaultState.at), and the sensor: seeded measurement noise (Python's random.Random, bit for
bit) and sensor faults, what the controller sees, while the metrics keep the true state; and the
Qball-X4 powertrain (PWM duties from the mapper's step, the battery's sag, ripple and noisy
measured voltage, the voltage-dependent rotor lag: Ch. 6), and the controller's failsafe (its
descent, once it engages). What it refuses, naming the scenario and the reason
(``BatchUnsupported``), rather than run something else: annunciated degradation ramps (the
allocator would be rebuilt every step) and the fault detector. Those run in the single-trial
engine.

Two compiled loops run the members (numba, the ``batch`` extra; the single-trial engine never
imports either). batch/lanes.py steps quadrotors 128 side by side in SIMD lanes, where the
member allows it (four rotors, no lateral force, no stuck or floating rotor, no sensor model, no
Qball-X4 powertrain, no failsafe, nothing recorded: the thesis vehicles, the frames and the quad_x
flight vehicle with its position loop, odometry and lag): it agrees with the single-trial engine
to rounding. Every other
member runs in batch/kernel.py, one whole trial per call, bit for bit the single-trial
engine's arithmetic; ``lanes=False`` runs every member there. Members whose trial diverges stop at
that step, as in the single-trial engine, and are reported as diverged; they do not stop the batch.
"""

import math
import os

from ..core.control.allocation import Allocator
from ..core.errors import ParameterError
from ..core.sim.metrics import CHANNELS, settling_bands
from ..core.sim.plant import ATTITUDE_LIMIT, POSITION_BOX
from ..core.vehicle.model import Dynamics, PlantState


class BatchUnsupported(ParameterError):
    """A scenario the batch engine does not run (yet); the message names the scenario and what."""


def unsupported(scenario):
    """Why the batch engine cannot run ``scenario`` (a sentence), or None."""
    if scenario.detector is not None or scenario.fault_source == "detector":
        return "the fault detector is not vectorised"
    if scenario.controller_type not in ("lyapunov", "adaptive"):
        return f"controller {scenario.controller_type!r} is not vectorised"
    if scenario.settings.measurement not in ("exact", "odometry"):
        return f"measurement {scenario.settings.measurement!r} is not vectorised"
    for _, f in scenario.schedule.timeline:
        ramps = [r for r in f.ramps or () if r is not None]
        if scenario.fault_source == "annunciated" and any(r[3] for r in ramps):
            return "annunciated degradation ramps are not vectorised (the allocator would change every step)"
    if scenario.vehicle.geometry.count > 12:
        return "more than 12 rotors"
    return None


def check_supported(scenarios):
    for sc in scenarios:
        why = unsupported(sc)
        if why:
            raise BatchUnsupported(f"scenario {sc.name!r}: the batch engine cannot run it: {why}")


def _kernel():
    try:
        from . import kernel as batch_kernel
    except ImportError as exc:  # numba missing
        raise BatchUnsupported(
            f"the batch engine needs numba ({exc}); install the package's 'batch' extra: pip install -e '.[batch]'"
        ) from None
    return batch_kernel


MIN_BLOCK = 16  # members in a block of lanes worth running there (see _Group.lane_blocks)


class _Group:
    """The arrays of the members that share a rotor count (the compiled loop's shapes)."""

    def __init__(self, scenarios, record):
        import numpy as np

        K = _kernel()
        self.scenarios = scenarios
        m = len(scenarios)
        n = scenarios[0].vehicle.geometry.count
        S = max(len(sc.schedule.timeline) for sc in scenarios)
        W = max(len(sc.reference.waypoints) if sc.reference_mode == "position" else 1 for sc in scenarios)
        steps_max = max(sc.steps for sc in scenarios)
        self.ip = np.zeros((m, K.NI), np.int64)
        self.fp = np.full((m, K.NF), np.nan)
        self.kd = np.zeros((m, 6))
        self.unit = np.zeros((m, 4, n))
        self.galloc = np.zeros((m, n, 4))
        self.lat = np.zeros((m, 2, n))
        self.lo = np.full((m, n), -math.inf)
        self.hi = np.full((m, n), math.inf)
        self.tau = np.zeros((m, n))
        self.wp = np.zeros((m, W, 5))
        self.seg_ns = np.zeros((m, S), np.int64)
        self.seg_b = np.ones((m, S, n))
        self.seg_c = np.ones((m, S, 4))
        self.seg_dyn = np.zeros((m, S, 7))
        self.seg_m = np.zeros((m, S, n, 4))
        self.seg_known = np.ones((m, S, n))
        self.seg_flags = np.zeros((m, S, 2), np.int64)
        self.seg_mode = np.zeros((m, S, n, 4))
        self.seg_ramp = np.zeros((m, S, n, 3))
        self.seg_ramp[:, :, :, 1] = -1.0  # no ramp
        sensed = any(sc.sensor is not None for sc in scenarios)  # (else a placeholder: never read)
        self.seg_sensor = np.zeros((m, S if sensed else 1, 12, 3))
        self.out = np.full((m, K.NO), np.nan)
        self.rec = np.full((m, steps_max + 1 if record else 1, 18), np.nan)
        for j, sc in enumerate(scenarios):
            self._fill(j, sc, record, K)

    def _fill(self, j, sc, record, K):
        ip, fp = self.ip[j], self.fp[j]
        p = sc.vehicle
        geo = p.geometry
        ip[K.I_MODEL] = ("simplified", "full", "rigid_body").index(sc.model)
        ip[K.I_CTRL] = ("lyapunov", "adaptive").index(sc.controller_type)
        ip[K.I_POS] = sc.reference_mode == "position"
        ip[K.I_MEAS] = sc.settings.measurement == "odometry"
        ip[K.I_STEPS] = sc.steps
        ip[K.I_SUB] = sc.physics_substeps
        ip[K.I_GROUND] = bool(sc.ground)
        ip[K.I_LIMITED] = geo.limited
        ip[K.I_LAGGED] = geo.lagged
        ip[K.I_LATERAL] = geo.has_lateral_force
        ip[K.I_NSEG] = len(sc.schedule.timeline)
        ip[K.I_DT_NS] = sc.dt_ns
        ip[K.I_RECORD] = bool(record)
        if sc.failsafe is not None and sc.failsafe.enabled:
            f = sc.failsafe
            ip[K.I_FAILSAFE] = 1
            fp[K.F_FS_RATE], fp[K.F_FS_ACCEL], fp[K.F_FS_LAND] = f.descent_rate, f.descent_accel, f.land_altitude
            fp[K.F_FS_MIN_EFF], fp[K.F_FS_TILT] = f.min_effectiveness, f.max_tilt_deg
        if sc.qball is not None:  # the Qball-X4: battery and motors (qball/)
            bat, mot = sc.qball.battery, sc.qball.motor
            ip[K.I_QBALL], ip[K.I_QSEED], ip[K.I_COMP] = 1, bat.seed, bool(sc.qball.compensation)
            fp[K.F_CELLS], fp[K.F_RES], fp[K.F_CAP], fp[K.F_SOC] = bat.cells, bat.resistance, bat.capacity_as, bat.soc
            fp[K.F_VNOISE], fp[K.F_RIPPLE], fp[K.F_RIPPLE_F] = bat.noise_std, bat.ripple_amplitude, bat.ripple_frequency
            fp[K.F_KGAIN], fp[K.F_BW], fp[K.F_VNOM] = mot.gain, mot.bandwidth, mot.nominal_voltage
            fp[K.F_VEXP], fp[K.F_PWM_MIN], fp[K.F_PWM_MAX] = mot.voltage_exponent, mot.pwm_min, mot.pwm_max
            fp[K.F_CURRENT] = mot.current_coeff
        if sc.sensor is not None:  # the Sensor: its seed, and its sigmas per control step
            ip[K.I_SENSOR], ip[K.I_SEED] = 1, sc.sensor.seed
            white, walk = sc.sensor.per_channel(sc.dt_ns * 1e-9)
            fp[K.F_WHITE : K.F_WHITE + 12], fp[K.F_WALK : K.F_WALK + 12] = white, walk
        fp[K.F_MASS], fp[K.F_G] = p.mass, p.gravity
        fp[K.F_JX : K.F_JX + 3] = p.inertia
        fp[K.F_SX : K.F_SX + 3] = geo.scales
        g = sc.gains
        if sc.controller_type == "lyapunov":
            fp[K.F_KA : K.F_KA + 4], fp[K.F_KB : K.F_KB + 4] = g.ka, g.kb
        else:
            fp[K.F_C1 : K.F_C1 + 4], fp[K.F_C2 : K.F_C2 + 4] = g.c1, g.c2
            fp[K.F_GAMMA : K.F_GAMMA + 4], fp[K.F_ALPHA0 : K.F_ALPHA0 + 4] = g.gamma, g.alpha_initial
            fp[K.F_AMIN] = math.nan if g.alpha_min is None else g.alpha_min
            fp[K.F_AMAX] = math.nan if g.alpha_max is None else g.alpha_max
            ip[K.I_FREEZE] = bool(g.freeze_on_saturation)
        if sc.reference_mode == "position":
            pg = sc.position_gains
            fp[K.F_KP], fp[K.F_KDP], fp[K.F_KI] = pg.kp, pg.kd, pg.ki
            fp[K.F_IMAX], fp[K.F_IBAND], fp[K.F_CLIMB] = pg.i_max, pg.i_band, pg.climb_accel_max
            fp[K.F_TANTILT] = math.tan(math.radians(pg.tilt_max_deg))  # as the position loop computes it
            sps = sc.reference._setpoints
            ip[K.I_NWP] = len(sps)
            for i, (t0, s) in enumerate(sps):
                self.wp[j, i] = (t0, *s.position, s.yaw)
        else:
            r = sc.reference
            fp[K.F_ALT0], fp[K.F_ALTRATE] = r.altitude_initial, r.altitude_rate
            fp[K.F_ATT : K.F_ATT + 3] = r.attitude
        s0 = PlantState.initial(
            sc.initial_position, sc.initial_velocity, sc.initial_attitude, sc.initial_rates, sc.model
        )
        fp[K.F_INIT : K.F_INIT + 12] = s0.to_vector()
        first = sc.schedule.first_fault_ns
        fp[K.F_FAULT_T] = math.nan if first is None else first * 1e-9
        fp[K.F_BAND : K.F_BAND + 4] = list(_bands(sc).values())
        fp[K.F_BOX] = POSITION_BOX
        fp[K.F_ATT_LIMIT] = ATTITUDE_LIMIT
        self.unit[j] = geo.unit
        self.galloc[j] = geo.allocation
        self.lat[j] = geo.lateral
        lo, hi = geo.thrust_limits()
        self.lo[j], self.hi[j] = lo, hi
        if geo.lagged:
            self.tau[j] = [r.time_constant for r in geo.rotors]
        alloc = Allocator(geo)
        for q, (t_ns, f) in enumerate(sc.schedule.timeline):
            self.seg_ns[j, q] = t_ns
            self.seg_b[j, q] = f.rotor_effectiveness
            self.seg_c[j, q] = f.channel_effectiveness
            d = Dynamics(p, sc.model, f.mass_scale, f.inertia_scale, sc.uncertainty_reading)
            self.seg_dyn[j, q] = d.constants
            self.kd[j] = d.kd  # the model's drag (none in the simplified one), the same in every entry
            # the allocator as the control step leaves it (engine.ControlStep, allocator_belief)
            known = f.known_effectiveness if sc.fault_source == "annunciated" else None
            if known is not None and tuple(known) != alloc.effectiveness:
                alloc.set_effectiveness(known)
            self.seg_m[j, q] = alloc._m
            self.seg_known[j, q] = alloc.effectiveness
            self.seg_flags[j, q] = (alloc._yaw, alloc._plain)
            if f.modes:
                self.seg_mode[j, q] = [[float(x) for x in mode] for mode in f.modes]
            for c, entry in enumerate(f.sensors or ()):
                self.seg_sensor[j, q, c] = (float(entry[0]), float(entry[1]), float(entry[2]))
            for i, r in enumerate(f.ramps or ()):
                if r is not None:
                    self.seg_ramp[j, q, i] = (float(r[0]), float(r[1]), r[2])

    def lane_blocks(self, min_block=None):
        """The members that run in vectorised lanes (batch/lanes.py), as blocks of at most
        LANES alike in controller, model, steps, dt, substeps, position loop and lag; the rest run
        one by one. A block costs its LANES lanes whatever it holds, and a lane about a twelfth of
        a member run one by one: blocks of fewer than ``min_block`` (MIN_BLOCK) members run one by
        one too."""
        import numpy as np

        from . import lanes as L

        K = _kernel()
        ip = self.ip
        if self.unit.shape[2] != 4:
            return []
        ok = (ip[:, K.I_LATERAL] == 0) & (ip[:, K.I_RECORD] == 0) & (ip[:, K.I_SENSOR] == 0) & (ip[:, K.I_QBALL] == 0)
        ok &= ip[:, K.I_FAILSAFE] == 0
        ok &= ~(self.seg_mode[:, :, :, 0] != 0.0).any(axis=(1, 2))
        keys = {}
        for j in np.flatnonzero(ok):
            key = (ip[j, K.I_CTRL], ip[j, K.I_MODEL] == 2, ip[j, K.I_STEPS], ip[j, K.I_SUB], ip[j, K.I_DT_NS])
            key += (ip[j, K.I_POS], ip[j, K.I_LAGGED])
            keys.setdefault(key, []).append(j)
        blocks = [members[a : a + L.LANES] for members in keys.values() for a in range(0, len(members), L.LANES)]
        least = MIN_BLOCK if min_block is None else min_block
        return [np.array(b, np.int64) for b in blocks if len(b) >= least]

    def run(self, threads=None, lanes=True, min_block=None):
        """Run every member. ``lanes``: the members the lanes take run there (agreeing with the
        one-by-one loop to rounding); False runs all of them one by one (bit for bit the
        single-trial engine's arithmetic)."""
        from concurrent.futures import ThreadPoolExecutor

        import numpy as np

        K = _kernel()
        m = len(self.scenarios)
        blocks = self.lane_blocks(min_block) if lanes else []
        self.in_lanes = sum(len(b) for b in blocks)
        rest = np.ones(m, bool)
        for b in blocks:
            rest[b] = False
        # contiguous runs of the members left for the one-by-one loop, cut so that each thread
        # gets its share (members of a study are alike; contiguous slices keep memory apart)
        threads = max(1, min(threads or os.cpu_count() or 1, m))
        left = np.flatnonzero(rest)
        runs = []
        for part in np.array_split(left, threads):
            if len(part):
                cuts = np.flatnonzero(np.diff(part) != 1) + 1
                runs += [(int(r[0]), int(r[-1]) + 1) for r in np.split(part, cuts)]
        with ThreadPoolExecutor(threads) as pool:
            futures = [pool.submit(self._slice, K, a, b) for a, b in runs]
            futures += [pool.submit(self._block, b) for b in blocks]
            for f in futures:
                f.result()

    def _slice(self, K, first, last):
        K.run_members(first, last, *self._arrays())

    def _block(self, idx):
        from . import lanes as L

        L.run_block(
            idx, self.ip, self.fp, self.kd, self.unit, self.galloc, self.lo, self.hi, self.tau, self.wp, self.seg_ns,
            self.seg_b, self.seg_c, self.seg_dyn, self.seg_m, self.seg_known, self.seg_flags, self.seg_ramp, self.out,
        )  # fmt: skip

    def _arrays(self):
        return (
            self.ip, self.fp, self.kd, self.unit, self.galloc, self.lat, self.lo, self.hi, self.tau, self.wp,
            self.seg_ns, self.seg_b, self.seg_c, self.seg_dyn, self.seg_m, self.seg_known, self.seg_flags,
            self.seg_mode, self.seg_ramp, self.seg_sensor, self.out, self.rec,
        )  # fmt: skip


def _bands(scenario):
    return settling_bands(scenario.criterion_fraction, scenario.criterion_altitude, scenario.criterion_angle_deg)


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def member_result(scenario, o):
    """The metrics of one member, in the single-trial engine's result keys."""
    K = _kernel()
    diverged = bool(o[K.O_DIVERGED])
    reason = int(o[K.O_REASON])
    bands = _bands(scenario)
    final = {ch: _num(o[K.O_FINAL_ERR + i]) for i, ch in enumerate(CHANNELS)}
    position = None
    if scenario.reference_mode == "position":
        position = {
            "final_error_m": _num(o[K.O_POS_FINAL]),
            "peak_error_after_fault_m": _num(o[K.O_POS_PEAK]),
            "peak_tilt_deg": _num(o[K.O_TILT]),
        }
    return {
        "scenario": scenario.name,
        "final_error": final,
        "meets_5pct": {ch: bool(not diverged and final[ch] is not None and abs(final[ch]) < bands[ch]) for ch in final},
        "overshoot": {ch: _num(o[K.O_OVERSHOOT + i]) for i, ch in enumerate(CHANNELS)},
        "settling_time": {ch: _num(o[K.O_SETTLE + i]) for i, ch in enumerate(CHANNELS)},
        "rms_error": {ch: _num(o[K.O_RMS + i]) for i, ch in enumerate(CHANNELS)},
        "peak_error_after_fault": {ch: _num(o[K.O_PEAK + i]) for i, ch in enumerate(CHANNELS)},
        "position": position,
        "diverged": diverged,
        "divergence_reason": K.REASONS[reason].format(box=POSITION_BOX) if diverged else None,
        "steps": int(o[K.O_STEPS]),
        "final_time": float(o[K.O_FINAL_T]),
        "final_estimates": [float(x) for x in o[K.O_EST : K.O_EST + 4]]
        if scenario.controller_type == "adaptive"
        else None,
        "final_state": [float(x) for x in o[K.O_STATE : K.O_STATE + 12]],
    }


def run_batch(scenarios, record=False, lanes=True, min_block=None):
    """Run every scenario; a list of member results (``member_result``) in the given order. With
    ``record`` also a list of per-step arrays (steps + 1 rows of x y z vx vy vz roll pitch yaw
    droll dpitch dyaw and the tracked x_ref y_ref z_ref roll_ref pitch_ref yaw_ref), as the
    single-trial engine's trace has them. ``lanes``: let the members that can run in SIMD lanes,
    in blocks of at least ``min_block`` alike (default MIN_BLOCK; False: every member one by one,
    bit for bit)."""
    scenarios = list(scenarios)
    check_supported(scenarios)
    results = [None] * len(scenarios)
    records = [None] * len(scenarios)
    by_count = {}
    for i, sc in enumerate(scenarios):
        by_count.setdefault(sc.vehicle.geometry.count, []).append(i)
    for idx in by_count.values():
        grp = _Group([scenarios[i] for i in idx], record)
        grp.run(lanes=lanes, min_block=min_block)
        for jj, i in enumerate(idx):
            results[i] = member_result(scenarios[i], grp.out[jj])
            if record:
                records[i] = grp.rec[jj, : results[i]["steps"] + 1].copy()
    return (results, records) if record else results
