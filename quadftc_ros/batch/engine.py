"""The batch engine: many trials at once, compiled, on every core.

``run_batch(scenarios)`` runs each scenario as the single-trial engine (core/sim/engine.py) would
and returns, per member, the trial's metrics (the keys of its result JSON that describe the run:
final, RMS and peak errors, settling, overshoot, position metrics, divergence, steps, estimates,
the detector's findings, the failsafe's engagement) and the final state.

It runs every scenario the single-trial engine runs: the same step functions, compiled
(batch/compile.py), called in the same order by the one-by-one loop (batch/kernel.py), so the two
agree bit for bit. Multirotors without the sensor, the Qball-X4, the failsafe, the detector,
lateral forces, wind, annunciated ramps or stuck and floating rotors can also run in SIMD lanes
(batch/lanes.py, the one deliberate restatement of the step, 10-14 times as fast; with the spin
recovery engaged about 4 times, its step being the one-by-one loop's, lane by lane), agreeing
with the one-by-one loop to rounding; ``lanes=False`` runs every member one by one. Members
whose trial diverges stop at that step, as in the single-trial engine, and are reported as
diverged; they do not stop the batch.
What the compiled loop does not have yet (the failsafe's mode land, the IMU's estimator:
``unsupported``) runs on the single-trial engine itself, in a process per core, and says so:
the same numbers, at the single-trial engine's speed (about 0.1 CPU-s per simulated second).
"""

import math
import os
import sys

from ..core.control import recovery as R
from ..core.control.allocation import Allocator
from ..core.errors import ParameterError
from ..core.faults.detection import KINDS, detector_model, settings_tuple
from ..core.faults.state import SENSOR_CHANNELS
from ..core.sim.metrics import ACCUMULATORS, metrics_of, settling_bands
from ..core.sim.plant import ATTITUDE_LIMIT, POSITION_BOX, REASONS
from ..core.vehicle.disturbance import gust_coefficients
from ..core.vehicle.model import Dynamics, TrueState

MIN_BLOCK = 16  # members in a block of lanes worth running there (see _Group.lane_blocks)
# Lanes not yet compiled cost about a minute of one core to compile (the one-by-one loop about 25
# s): below this many vehicle-steps in lanes (a minute of the one-by-one loop's 1-1.7 us per step)
# a batch runs them one by one rather than compiling the lanes for it.
LANES_PAY_OFF = 40_000_000


# The spin recovery's gain schedules by what they are a function of (vehicle, pair, lag, rate,
# settings, sign): each is 64 Riccati solutions, and a study's groups (its chunks) share a few.
_SCHEDULES = {}


class BatchUnsupported(ParameterError):
    """The batch engine cannot run here: numba is not installed."""


def _compiled():
    """The compiled loops (numba, the package's 'batch' extra)."""
    try:
        from . import kernel
    except ImportError as exc:  # numba missing
        raise BatchUnsupported(
            f"the batch engine needs numba ({exc}); install the package's 'batch' extra: pip install -e '.[batch]'"
        ) from None
    return kernel


def _bands(scenario):
    return settling_bands(scenario.criterion_fraction, scenario.criterion_altitude, scenario.criterion_angle_deg)


class _Group:
    """The arrays of the members that share a rotor count (the compiled loop's shapes, layout.py)."""

    def __init__(self, scenarios, record):
        import numpy as np

        from . import layout as L

        self.scenarios = scenarios
        m = len(scenarios)
        n = scenarios[0].vehicle.geometry.count
        S = max(len(sc.schedule.timeline) for sc in scenarios)
        W = max(len(sc.reference.waypoints) if sc.reference_mode == "position" else 1 for sc in scenarios)
        self.M = L.Members(
            ints=np.zeros((m, L.NI), np.int64),
            floats=np.full((m, L.NF), np.nan),
            drag=np.zeros((m, 6)),
            unit=np.zeros((m, 4, n)),
            allocation=np.zeros((m, n, 4)),
            lateral=np.zeros((m, 2, n)),
            low=np.full((m, n), -math.inf),
            high=np.full((m, n), math.inf),
            tau=np.zeros((m, n)),
            waypoints=np.zeros((m, W, 5)),
            seg_ns=np.zeros((m, S), np.int64),
            seg_b=np.ones((m, S, n)),
            seg_c=np.ones((m, S, 4)),
            seg_dyn=np.zeros((m, S, 7)),
            seg_known=np.ones((m, S, n)),
            seg_mode=np.zeros((m, S, n, 4)),
            seg_ramp=np.zeros((m, S, n, 4)),
            seg_m=np.zeros((m, S, n, 4)),
            seg_flags=np.zeros((m, S, 2), np.int64),
            out=np.full((m, L.NO), np.nan),
        )
        self.M.seg_ramp[:, :, :, 1] = -1.0  # no ramp
        self.sensor = self.qball = self.detector = self.recovery = self.disturbance = None
        if any(sc.sensor is not None for sc in scenarios):
            self.sensor = L.SensorArrays(
                seed=np.zeros(m, np.int64),
                white=np.zeros((m, 12)),
                walk=np.zeros((m, 12)),
                faults=np.zeros((m, S, len(SENSOR_CHANNELS), 3)),
                estimator=np.zeros((m, 9)),
            )
        if any(sc.qball is not None for sc in scenarios):
            self.qball = L.QballArrays(
                seed=np.zeros(m, np.int64),
                pack=np.zeros((m, 5)),
                battery=np.zeros((m, 2)),
                motor=np.zeros((m, 7)),
                compensation=np.zeros(m, np.int64),
            )
        if any(sc.detector is not None for sc in scenarios):
            self.detector = L.DetectorArrays(
                settings=np.zeros((m, 15)),
                normalised=np.zeros((m, 4, n)),
                scale=np.ones((m, 4)),
                damping=np.zeros((m, 3)),
                detections=np.zeros((m, 2 * n, 4)),
                estimate=np.ones((m, n)),
                count=np.zeros(m, np.int64),
            )
        self._no_recovery = None
        if any(_recovering(sc) for sc in scenarios):
            self.recovery = _recovery_arrays(m, n)
        if any(_disturbed(sc) for sc in scenarios):
            self.disturbance = L.DisturbanceArrays(
                seed=np.zeros(m, np.int64),
                wind=np.zeros((m, 3)),
                sigma=np.zeros((m, 3)),
                coef=np.zeros((m, 3, 2)),
                cog=np.zeros((m, 3)),
                flags=np.zeros((m, 2), np.int64),
            )
        steps_max = max(sc.steps for sc in scenarios)
        self.recording = bool(record)
        self.rec = np.full((m, steps_max + 1 if record else 1, 18), np.nan)
        for j, sc in enumerate(scenarios):
            self._fill(j, sc, L)

    def _fill(self, j, sc, L):
        M = self.M
        ip, fp = M.ints[j], M.floats[j]
        p = sc.vehicle
        geo = p.geometry
        ip[L.I_MODEL] = ("simplified", "full", "rigid_body").index(sc.model)
        ip[L.I_CONTROLLER] = ("lyapunov", "adaptive").index(sc.controller_type)
        ip[L.I_POSITION] = sc.reference_mode == "position"
        ip[L.I_ODOMETRY] = sc.settings.measurement == "odometry"
        ip[L.I_STEPS] = sc.steps
        ip[L.I_SUBSTEPS] = sc.physics_substeps
        ip[L.I_GROUND] = bool(sc.ground)
        fp[L.F_GROUND_FRICTION] = float(sc.ground_friction) * p.gravity
        ip[L.I_LIMITED] = geo.limited
        ip[L.I_LAGGED] = geo.lagged
        ip[L.I_LATERAL] = geo.has_lateral_force
        ip[L.I_SEGMENTS] = len(sc.schedule.timeline)
        ip[L.I_DT_NS] = sc.dt_ns
        ip[L.I_FAULT_SOURCE] = ("none", "annunciated", "detector").index(sc.fault_source)
        fp[L.F_CONTROL : L.F_CONTROL + 8] = p.control_constants
        g = sc.gains
        if sc.controller_type == "lyapunov":
            fp[L.F_KA : L.F_KA + 4], fp[L.F_KB : L.F_KB + 4] = g.ka, g.kb
        else:
            fp[L.F_C1 : L.F_C1 + 4], fp[L.F_C2 : L.F_C2 + 4] = g.c1, g.c2
            fp[L.F_GAMMA : L.F_GAMMA + 4], fp[L.F_ALPHA0 : L.F_ALPHA0 + 4] = g.gamma, g.alpha_initial
            fp[L.F_ALPHA_LOW], fp[L.F_ALPHA_HIGH] = g.low, g.high
            ip[L.I_FREEZE] = bool(g.freeze_on_saturation)
        if sc.reference_mode == "position":
            pg = sc.position_gains
            kp, kd, ki, tan_tilt, climb = pg.loop
            fp[L.F_POSITION_GAINS : L.F_POSITION_GAINS + 7] = (kp, kd, ki, pg.i_max, pg.i_band, tan_tilt, climb)
            sps = sc.reference._setpoints
            ip[L.I_WAYPOINTS] = len(sps)
            for i, (t0, s) in enumerate(sps):
                M.waypoints[j, i] = (t0, *s.position, s.yaw)
        else:
            r = sc.reference
            fp[L.F_ALTITUDE0], fp[L.F_ALTITUDE_RATE] = r.altitude_initial, r.altitude_rate
            fp[L.F_ATTITUDE : L.F_ATTITUDE + 3] = r.attitude
        s0 = TrueState.initial(
            sc.initial_position, sc.initial_velocity, sc.initial_attitude, sc.initial_rates, sc.model
        )
        fp[L.F_INITIAL : L.F_INITIAL + 12] = s0.to_vector()
        first = sc.schedule.first_fault_ns
        fp[L.F_FAULT_TIME] = math.nan if first is None else first * 1e-9
        fp[L.F_BANDS : L.F_BANDS + 4] = list(_bands(sc).values())
        fp[L.F_BOX] = POSITION_BOX
        fp[L.F_ATTITUDE_LIMIT] = ATTITUDE_LIMIT
        if sc.failsafe is not None and sc.failsafe.enabled:
            fs = sc.failsafe
            ip[L.I_FAILSAFE] = 1
            fp[L.F_FAILSAFE : L.F_FAILSAFE + 5] = (
                fs.descent_rate, fs.descent_accel, fs.land_altitude, fs.min_effectiveness, fs.max_tilt_deg,
            )  # fmt: skip
        M.unit[j], M.allocation[j], M.lateral[j] = geo.unit, geo.allocation, geo.lateral
        M.low[j], M.high[j] = geo.thrust_limits()
        M.tau[j] = [r.time_constant for r in geo.rotors]
        M.drag[j] = Dynamics(p, sc.model).kd
        alloc = Allocator(geo)  # the allocation the annunciated faults leave, entry by entry (the lanes')
        for q, (t_ns, fault) in enumerate(sc.schedule.timeline):
            M.seg_ns[j, q] = t_ns
            M.seg_b[j, q] = fault.rotor_effectiveness
            M.seg_c[j, q] = fault.channel_effectiveness
            M.seg_dyn[j, q] = Dynamics(
                p, sc.model, fault.mass_scale, fault.inertia_scale, sc.uncertainty_reading
            ).constants
            M.seg_known[j, q] = fault.known_effectiveness
            if fault.modes:
                M.seg_mode[j, q] = [[float(x) for x in mode] for mode in fault.modes]
            for i, r in enumerate(fault.ramps or ()):
                if r is not None:
                    M.seg_ramp[j, q, i] = (float(r[0]), float(r[1]), r[2], float(r[3]))
            if _recovering(sc):
                pass  # (never in lanes; the recovery flies what the allocator would refuse, two opposing rotors lost)
            elif sc.fault_source == "annunciated" and fault.known_effectiveness != alloc.effectiveness:
                alloc.set_effectiveness(fault.known_effectiveness)
            matrix, yaw = alloc.matrix
            M.seg_m[j, q], M.seg_flags[j, q] = matrix, (yaw, alloc._plain)
            if self.sensor is not None:
                for c, entry in enumerate(fault.sensors or ()):
                    self.sensor.faults[j, q, c] = (float(entry[0]), float(entry[1]), float(entry[2]))
        if sc.sensor is not None:
            ip[L.I_SENSOR] = 1
            self.sensor.seed[j] = sc.sensor.seed
            self.sensor.white[j], self.sensor.walk[j] = sc.sensor.per_channel(sc.dt_ns * 1e-9)
            st = sc.sensor
            if st.estimator == "complementary":  # (Sensor.__init__'s numbers)
                self.sensor.estimator[j] = (
                    1.0, st.attitude_gain, st.gyro_bias_gain, st.velocity_gain, sc.vehicle.gravity,
                    st.accel_walk * math.sqrt(sc.dt_ns * 1e-9), st.accel_noise, st.accel_range,
                    math.radians(st.gyro_range_dps),
                )  # fmt: skip
        if sc.qball is not None:
            ip[L.I_QBALL] = 1
            bat, mot = sc.qball.battery, sc.qball.motor
            q = self.qball
            q.seed[j], q.pack[j], q.battery[j] = bat.seed, bat.pack, (bat.soc, bat.noise_std)
            q.motor[j], q.compensation[j] = mot.constants, bool(sc.qball.compensation)
        if sc.detector is not None:
            ip[L.I_DETECTOR] = 1
            d = self.detector
            _, _, _, normalised, scale, _, _, _, damping = detector_model(p)
            d.settings[j], d.normalised[j], d.scale[j] = settings_tuple(sc.detector), normalised, scale
            d.damping[j] = damping
        if _recovering(sc):
            ip[L.I_RECOVERY] = 1
            self._fill_recovery(j, sc)
        if _disturbed(sc):  # what Plant.__init__ makes of it: Air and the offset
            ip[L.I_DISTURBANCE] = 1
            d, ds = self.disturbance, sc.disturbance
            d.seed[j], d.wind[j], d.sigma[j], d.cog[j] = ds.seed, ds.wind, ds.gust_intensity, ds.cog_offset
            d.coef[j] = gust_coefficients(ds, sc.dt_ns * 1e-9)
            d.flags[j] = (ds.gusty, ds.offset)

    def _fill_recovery(self, j, sc):
        """The spin recovery's row: the schedules of both diagonal pairs (each member's one the
        single-trial engine builds when it engages: the same function of the same numbers)."""
        r, s, p = self.recovery, sc.recovery, sc.vehicle
        geo = p.geometry
        dt = sc.dt_ns * 1e-9
        tau = R.motor_tau(geo)
        r.settings[j] = (
            s.min_effectiveness, s.spin_min, s.partner_brake, s.ki, s.i_max, R.lag_factor(dt, tau), p.mass,
            p.gravity, s.kp, s.kd, math.tan(math.radians(s.tilt_max_deg)),
        )  # fmt: skip
        for k in range(geo.count):
            r.axis[j, k] = R.partner_axis(geo, p.inertia, k)
        pairs = R.diagonal_pairs(geo)
        r.npairs[j] = len(pairs)
        for q, pair in enumerate(pairs):
            sign = R.pair_sign(geo, pair)
            key = (p, pair, tau, dt, s, sign)
            try:
                schedule = _SCHEDULES.get(key)
            except TypeError:  # an unhashable vehicle: built each time
                key, schedule = None, None
            if schedule is None:
                schedule = R.spin_schedule(p, geo, pair, tau, dt, s, sign)
                if key is not None:
                    if len(_SCHEDULES) >= 256:  # (a study's members share a few; a bound for a long process)
                        _SCHEDULES.clear()
                    _SCHEDULES[key] = schedule
            rates, gains, _ = schedule
            r.pairs[j, q], r.sign[j, q], r.rates[j], r.ng[j] = pair, sign, rates, len(gains[0])
            r.gains[j, q, :, : len(gains[0])] = gains

    def _engages_in_lanes(self, j, sc):
        """Whether the lanes fly member j's spin recovery as the one-by-one loop does: they check for
        the engagement when a fault entry begins (what the allocator is told changes only then, with
        no annunciated ramp), and leave the allocator as the healthy one until it engages (the
        allocator is never told a loss it would refuse); the first entry that annunciates a loss must
        engage it."""
        if sc.fault_source != "annunciated":
            return True  # never told: it never engages
        pairs = [tuple(int(i) for i in p) for p in self.recovery.pairs[j, : self.recovery.npairs[j]]]
        for known in self.M.seg_known[j, : len(sc.schedule.timeline)]:
            if (known != 1.0).any():
                return R.pair_of(known, sc.recovery.min_effectiveness, pairs) >= 0
        return True

    def nbytes(self):
        """Bytes of the members' arrays (every group the batch has)."""
        groups = [self.M, self.sensor, self.qball, self.detector, self.recovery, self.disturbance]
        arrays = [a for g in groups if g is not None for a in g] + [self.rec]
        return sum(a.nbytes for a in arrays)

    def lane_blocks(self, min_block=None):
        """The members that run in vectorised lanes (batch/lanes.py), as blocks of at most LANES
        alike in controller, model, steps, dt, substeps, position loop and lag; the rest run one by
        one. A block costs its LANES lanes whatever it holds, and a lane about a twelfth of a member
        run one by one: blocks of fewer than ``min_block`` (MIN_BLOCK) members run one by one too."""
        import numpy as np

        from . import lanes
        from . import layout as L

        M = self.M
        ip = M.ints
        if M.unit.shape[2] > lanes.MAX_ROTORS or self.recording:
            return []
        ok = (ip[:, L.I_LATERAL] == 0) & (ip[:, L.I_FAILSAFE] == 0) & (ip[:, L.I_FAULT_SOURCE] != 2)
        ok &= ip[:, L.I_DISTURBANCE] == 0
        for j, sc in enumerate(self.scenarios):  # (the lanes' floor has no friction)
            ok[j] &= sc.sensor is None and sc.qball is None and sc.detector is None and sc.ground_friction == 0.0
            ok[j] &= not _recovering(sc) or self._engages_in_lanes(j, sc)
        ok &= ~(M.seg_mode[:, :, :, 0] != 0.0).any(axis=(1, 2))
        annunciated_ramp = ((M.seg_ramp[:, :, :, 1] >= 0.0) & (M.seg_ramp[:, :, :, 3] != 0.0)).any(axis=(1, 2))
        ok &= ~(annunciated_ramp & (ip[:, L.I_FAULT_SOURCE] == 1))
        keys = {}
        for j in np.flatnonzero(ok):
            key = (
                ip[j, L.I_CONTROLLER],
                ip[j, L.I_MODEL] == 2,
                ip[j, L.I_STEPS],
                ip[j, L.I_SUBSTEPS],
                ip[j, L.I_DT_NS],
            )
            key += (ip[j, L.I_POSITION], ip[j, L.I_LAGGED])
            keys.setdefault(key, []).append(j)
        blocks = [
            members[a : a + lanes.LANES] for members in keys.values() for a in range(0, len(members), lanes.LANES)
        ]
        least = MIN_BLOCK if min_block is None else min_block
        return [np.array(b, np.int64) for b in blocks if len(b) >= least]

    def run(self, threads=None, lanes=True, min_block=None, stream=None, share=1.0):
        """Run every member. ``lanes``: True, the members the lanes take run there (agreeing with
        the one-by-one loop to rounding); False runs all of them one by one (bit for bit the
        single-trial engine's arithmetic); None: in lanes where that pays, once they are compiled
        or when the work in them outweighs compiling them (LANES_PAY_OFF), the work of the whole
        run this group is ``share`` of (a study's chunk: compiled once, the lanes serve them all). A first run after an
        install compiles, and says so on ``stream`` (stderr)."""
        from concurrent.futures import ThreadPoolExecutor

        import numpy as np

        from . import compile as C

        kernel = _compiled()
        m = len(self.scenarios)
        blocks = self.lane_blocks(min_block) if lanes or lanes is None else []
        rotors = f"rotors{self.M.unit.shape[2]}"  # (the lanes compile for each rotor count)
        if lanes is None and blocks and not C.cached("lanes._run_block", rotors):
            work = sum(self.scenarios[j].steps * self.scenarios[j].physics_substeps for b in blocks for j in b)
            blocks = blocks if work >= LANES_PAY_OFF * share else []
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
        # the first call of each loop compiles (or loads) it: alone, so that a compile is said once
        if runs:
            with C.Compiling("the batch engine's one-by-one loop", 25, stream):
                a, b = runs[0]
                self._slice(kernel, a, a + 1)
            runs[0] = (a + 1, b)
        if blocks:
            from . import lanes as lanes_module

            with C.Compiling("the batch engine's SIMD lanes", 60, stream):  # (for this rotor count)
                one = _one_step_group(self.scenarios[blocks[0][0]])
                lanes_module.run_block(np.zeros(1, np.int64), one.M, one.recovery_rows())
            C.note_compiled("lanes._run_block", rotors)
        with ThreadPoolExecutor(threads) as pool:
            futures = [pool.submit(self._slice, kernel, a, b) for a, b in runs if b > a]
            futures += [pool.submit(self._block, b, self.recovery_rows()) for b in blocks]
            for f in futures:
                f.result()

    def _slice(self, kernel, first, last):
        kernel.run_members(
            first,
            last,
            self.M,
            self.sensor,
            self.qball,
            self.detector,
            self.recovery,
            self.disturbance,
            self.rec,
            self.recording,
        )

    def _block(self, idx, recovery):
        from . import lanes

        lanes.run_block(idx, self.M, recovery)

    def recovery_rows(self):
        """The recovery's arrays, or where no member has it one row that none uses (the lanes take
        them either way: one compiled version)."""
        if self.recovery is not None:
            return self.recovery
        if self._no_recovery is None:
            self._no_recovery = _recovery_arrays(1, self.M.unit.shape[2])
        return self._no_recovery


def _recovery_arrays(m, n):
    """The spin recovery's arrays for m members of n rotors (layout.RecoveryArrays), none engaged."""
    import numpy as np

    from . import layout as L

    return L.RecoveryArrays(
        settings=np.zeros((m, 11)),
        pairs=np.zeros((m, 2, 2), np.int64),
        npairs=np.zeros(m, np.int64),
        sign=np.ones((m, 2)),
        rates=np.zeros((m, R.GRID)),
        gains=np.zeros((m, 2, R.GRID, 5)),
        ng=np.zeros(m, np.int64),
        axis=np.zeros((m, n, 3)),
        out=np.full((m, 4), np.nan),
    )


def _one_step_group(scenario):
    """A group of the scenario's member cut to one step: what compiles (or loads) the lanes for
    its rotor count."""
    from . import layout as L

    grp = _Group([scenario], False)
    grp.M.ints[0, L.I_STEPS] = min(grp.M.ints[0, L.I_STEPS], 1)
    return grp


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _recovering(scenario):
    return scenario.recovery is not None and scenario.recovery.enabled


def _disturbed(scenario):
    d = scenario.disturbance
    return d is not None and (d.windy or d.offset)


def _recovery(r, j):
    """The recovery's engagement as the single-trial engine's result says it (None: never)."""
    t, q, partner, lost = r.out[j]
    if not math.isfinite(t):
        return None
    pair = tuple(int(i) for i in r.pairs[j, int(q)])
    lost = [i for i in range(r.axis.shape[1]) if int(lost) >> i & 1]
    return {"engaged_at": float(t), "reason": R.engagement_reason(lost, pair, int(partner)), "mode": "spin"}


def member_result(scenario, o, detection=None, recovery=None):
    """The metrics of one member, in the single-trial engine's result keys."""
    from . import layout as L

    diverged = bool(o[L.O_DIVERGED])
    reason = int(o[L.O_REASON])
    acc = o[L.O_METRICS : L.O_METRICS + ACCUMULATORS]
    fault = scenario.schedule.first_fault_ns
    m = metrics_of(
        acc,
        _bands(scenario),
        diverged,
        REASONS[reason].format(box=POSITION_BOX) if diverged and reason < len(REASONS) else None,
        position=bool(o[L.O_TRACKS_POSITION]),
        fault_time=None if fault is None else fault * 1e-9,
    )
    if diverged and reason >= len(REASONS):
        m["divergence_reason"] = "the annunciated effectiveness leaves thrust, roll and pitch uncontrollable"
    result = {"scenario": scenario.name}
    result.update({k: v for k, v in m.items() if k != "settling_band"})
    result["steps"] = int(o[L.O_STEPS])
    result["final_time"] = float(o[L.O_FINAL_TIME])
    result["final_estimates"] = (
        [float(x) for x in o[L.O_ESTIMATES : L.O_ESTIMATES + 4]] if scenario.controller_type == "adaptive" else None
    )
    result["final_state"] = [float(x) for x in o[L.O_STATE : L.O_STATE + 12]]
    t_fs = float(o[L.O_FAILSAFE_TIME])
    result["failsafe_engaged_at"] = t_fs if math.isfinite(t_fs) else None
    if detection is not None:
        result["detection"] = detection
    if _recovering(scenario):
        result["recovery"] = recovery
    return result


def _detection(d, j):
    rows = d.detections[j, : d.count[j]]
    return {
        "detections": [
            {"rotor": int(r[0]), "time": float(r[1]), "kind": KINDS[int(r[2])], "estimate": float(r[3])} for r in rows
        ],
        "final_estimate": [float(x) for x in d.estimate[j]],
    }


TRACE = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "droll", "dpitch", "dyaw")
TRACE += ("x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref")  # what record=True keeps per step


def single_trial(scenario, record=False):
    """(member result, record or None) of ``scenario`` on the single-trial engine: its result in
    the batch's keys (no final_state: its trace keeps Euler rates, not the plant's vector)."""
    import numpy as np

    from ..core.sim.engine import run_offline

    result, trace = run_offline(scenario)
    result.pop("wall_time", None)
    fs = result.get("failsafe")
    result["failsafe_engaged_at"] = None if fs is None else fs["engaged_at"]
    result["final_state"] = None
    rec = np.array([list(trace[c]) for c in TRACE]).T.copy() if record else None
    return result, rec


def _single_trials(scenarios, record):
    if len(scenarios) == 1 or (os.cpu_count() or 1) == 1:
        return [single_trial(sc, record) for sc in scenarios]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(min(len(scenarios), os.cpu_count() or 1)) as pool:
        return list(pool.map(single_trial, scenarios, [record] * len(scenarios), chunksize=4))


def unsupported(scenario):
    """Why the compiled loop cannot run ``scenario`` yet (None: it can): what the single-trial
    engines run and the loop does not. run_batch runs those members on the single-trial engine."""
    if _recovering(scenario) and scenario.failsafe is not None and scenario.failsafe.enabled:
        return "the spin recovery flying the failsafe's descent is not compiled yet"
    if scenario.failsafe is not None and scenario.failsafe.mode == "land":
        return "the failsafe's mode land (land detection, disarm) is not compiled yet"
    return None


def run_batch(scenarios, record=False, lanes=None, min_block=None, stream=None, share=1.0, threads=None):
    """Run every scenario; a list of member results (``member_result``) in the given order. With
    ``record`` also a list of per-step arrays (steps + 1 rows of x y z vx vy vz roll pitch yaw
    droll dpitch dyaw and the tracked x_ref y_ref z_ref roll_ref pitch_ref yaw_ref), as the
    single-trial engine's trace has them. ``lanes``: let the members that can run in SIMD lanes,
    in blocks of at least ``min_block`` alike (default MIN_BLOCK): True always, None where it pays
    (_Group.run), False never (every member one by one, bit for bit). ``share``: what fraction
    of a larger run (a study's chunk) these scenarios are, for where lanes pay. ``threads``: the
    compiled loop's threads (default: one per core)."""
    scenarios = list(scenarios)
    results = [None] * len(scenarios)
    records = [None] * len(scenarios)
    single = [i for i, sc in enumerate(scenarios) if unsupported(sc)]
    if single:  # what the compiled loop does not have yet runs on the single-trial engine
        reasons = sorted({unsupported(scenarios[i]) for i in single})
        print(
            f"{len(single)} member(s) on the single-trial engine ({os.cpu_count() or 1} processes): "
            + "; ".join(reasons),
            file=stream or sys.stderr,
            flush=True,
        )
        for i, (res, rec) in zip(single, _single_trials([scenarios[i] for i in single], record)):
            results[i], records[i] = res, rec
    by_count = {}
    for i, sc in enumerate(scenarios):
        if results[i] is None:
            by_count.setdefault(sc.vehicle.geometry.count, []).append(i)
    for idx in by_count.values():
        grp = _Group([scenarios[i] for i in idx], record)
        grp.run(threads=threads, lanes=lanes, min_block=min_block, stream=stream or sys.stderr, share=share)
        for jj, i in enumerate(idx):
            sc = scenarios[i]
            detection = _detection(grp.detector, jj) if sc.detector is not None else None
            recovery = _recovery(grp.recovery, jj) if _recovering(sc) else None
            results[i] = member_result(sc, grp.M.out[jj], detection, recovery)
            if record:
                records[i] = grp.rec[jj, : results[i]["steps"] + 1].copy()
    return (results, records) if record else results
