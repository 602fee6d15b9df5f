"""The batch engine's one-by-one loop: each member's whole trial, bit for bit the single-trial
engine's.

``run_member`` is a short driver over the step functions the single-trial engine runs (core/ and
qball/, compiled as they are by batch/compile.py), called in the order of core/sim/engine.py and
the holders it steps (Plant, ControlStep, FailsafeStep, RecoveryStep, the laws and the position
loop, Sensor, FaultDetector, the Qball-X4's Powertrain and mapper). The member's arrays come in
the groups layout.py declares; the sensor, Qball-X4, detector, recovery and disturbance groups are
None when no
member of the batch has them, and numba compiles the driver for the combination a batch has (and
caches it).
"""

import math

import numpy as np

from ..core.control.adaptive import adaptive_law, advance_estimates
from ..core.control.allocation import UNCONTROLLABLE, allocate, allocation_matrix
from ..core.control.failsafe import NOT_DUE, descent, failsafe_due
from ..core.control.lyapunov import lyapunov_law
from ..core.control.position import integrate_position, position_command
from ..core.control.recovery import engagement, spin_step
from ..core.control.step import control_finite
from ..core.faults.detection import believed_effectiveness, believed_stuck, detector_reset, detector_step
from ..core.faults.sensors import (
    ACCEL_STATE,
    accelerometer,
    group_faults,
    reported,
    saturate_gyro,
    sense,
    true_channels,
    walk_bias,
)
from ..core.faults.state import HELD, ODOMETRY_CHANNELS, STUCK, ramp_value
from ..core.sim.metrics import ACCUMULATORS, metrics_start, metrics_update
from ..core.sim.plant import FINITE, LEFT_BOX, NON_FINITE_CONTROL, divergence_code, outside_box
from ..core.vehicle.actuators import apply_effectiveness, clip, lag, lag_decay, latch_modes, override
from ..core.vehicle.disturbance import about_mass_centre, air_velocity, gust_start, gust_step
from ..core.vehicle.estimator import FILTER_STATE, filter_step
from ..core.vehicle.geometry import allocate_into, virtual
from ..core.vehicle.model import STILL_AIR, forces, lateral_force, on_ground, rk4
from ..core.vehicle.state import from_odometry, measure, measure_odometry
from ..qball.battery import battery_step, measured_voltage
from ..qball.lipo import cell_ocv
from ..qball.motor import duties, rotors_advance, rotors_current
from . import compile as C  # first: the cache folder and the step functions' registration
from . import layout as L
from . import mersenne

UNCONTROLLABLE_REASON = 5  # the allocator was told of faults that leave roll and pitch uncontrollable
NAN = math.nan


@C.jit
def _tuple4(a, i):
    return (a[i], a[i + 1], a[i + 2], a[i + 3])


@C.jit
def _tuple12(a, i):
    return (
        a[i], a[i + 1], a[i + 2], a[i + 3], a[i + 4], a[i + 5], a[i + 6], a[i + 7], a[i + 8], a[i + 9],
        a[i + 10], a[i + 11],
    )  # fmt: skip


@C.jit
def _fault_now(seg_b, seg_known, seg_ramp, q, t_ns, b, known):
    """The timeline entry q at t_ns (FaultState.at): its rotor and annunciated effectiveness with
    the ramps under way evaluated, into b and known."""
    for i in range(b.shape[0]):
        b[i], known[i] = seg_b[q, i], seg_known[q, i]
        start, end, b0, annunciated = seg_ramp[q, i, 0], seg_ramp[q, i, 1], seg_ramp[q, i, 2], seg_ramp[q, i, 3]
        if end >= 0.0 and t_ns < end:
            b[i] = ramp_value(b[i], start, end, b0, t_ns)
            if annunciated != 0.0:
                known[i] = b[i]


@C.jit
def _setpoint(wp, count, t):
    """WaypointReference(t): the last waypoint whose time has come: (x, y, z, yaw)."""
    q = 0
    for i in range(count):
        if wp[i, 0] <= t + 1e-12:
            q = i
        else:
            break
    return wp[q, 1], wp[q, 2], wp[q, 3], wp[q, 4]


@C.jit
def _copy(dst, src):
    """dst[:] = src, element by element: a slice assignment compiles its shape check's error
    message, seconds of compile time for nothing (the shapes are the driver's own)."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@C.jit
def _differ(a, b):
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return True
    return False


@C.jit
def _stuck_differ(a, b):
    """Whether two per-rotor stuck tellings differ (NaN: not stuck, equal to NaN)."""
    for i in range(a.shape[0]):
        if a[i] != b[i] and not (math.isnan(a[i]) and math.isnan(b[i])):
            return True
    return False


@C.jit
def _modes_differ(a, b):
    for i in range(a.shape[0]):
        for c in range(4):
            if a[i, c] != b[i, c]:
                return True
    return False


@C.jit(nogil=True)
def run_member(j, M, sensor, qball, detector, recovery, disturbance, rec, recording):  # noqa: C901  (one function: numba compiles it in half the time of the same loop split in helpers)
    """Member j's whole trial; its results into M.out[j] (and the detector's; with ``recording`` the
    per-step state and tracked reference into rec[j])."""
    ints, f = M.ints[j], M.floats[j]
    n = M.unit.shape[2]
    rigid, adaptive = ints[L.I_MODEL] == 2, ints[L.I_CONTROLLER] == 1
    pos_mode, odometry = ints[L.I_POSITION] != 0, ints[L.I_ODOMETRY] != 0
    steps, substeps, dt_ns = ints[L.I_STEPS], ints[L.I_SUBSTEPS], ints[L.I_DT_NS]
    nseg, nwp, source = ints[L.I_SEGMENTS], ints[L.I_WAYPOINTS], ints[L.I_FAULT_SOURCE]
    limited, lagged = ints[L.I_LIMITED] != 0, ints[L.I_LAGGED] != 0
    ground, lateral = ints[L.I_GROUND] != 0, ints[L.I_LATERAL] != 0
    slide_rate = f[L.F_GROUND_FRICTION]  # mu g, as the plant takes it
    freeze, failsafe_on = ints[L.I_FREEZE] != 0, ints[L.I_FAILSAFE] != 0
    # the optional parts: a group of arrays the batch has (None: no member has it, and the
    # driver is compiled without it), and the member's own flag
    sensed = sensor is not None and ints[L.I_SENSOR] != 0
    powered = qball is not None and ints[L.I_QBALL] != 0
    detecting = detector is not None and ints[L.I_DETECTOR] != 0
    recovering = recovery is not None and ints[L.I_RECOVERY] != 0
    dt = dt_ns * 1e-9
    h = dt / substeps
    unit, healthy_allocation, lateral_rows = M.unit[j], M.allocation[j], M.lateral[j]
    lo, hi, tau = M.low[j], M.high[j], M.tau[j]
    vehicle = (f[L.F_CONTROL], f[L.F_CONTROL + 1], f[L.F_CONTROL + 2], f[L.F_CONTROL + 3], f[L.F_CONTROL + 4],
               f[L.F_CONTROL + 5], f[L.F_CONTROL + 6], f[L.F_CONTROL + 7])  # fmt: skip
    scales = (vehicle[5], vehicle[6], vehicle[7])
    ka, kb = _tuple4(f, L.F_KA), _tuple4(f, L.F_KB)
    c1, c2, gamma = _tuple4(f, L.F_C1), _tuple4(f, L.F_C2), _tuple4(f, L.F_GAMMA)
    a_low, a_high = f[L.F_ALPHA_LOW], f[L.F_ALPHA_HIGH]
    pg = L.F_POSITION_GAINS  # kp, kd, ki, i_max, i_band, tan(tilt_max), climb
    loop = (f[pg], f[pg + 1], f[pg + 2], f[pg + 5], f[pg + 6])
    ki, i_max, i_band = f[pg + 2], f[pg + 3], f[pg + 4]
    kd = (M.drag[j, 0], M.drag[j, 1], M.drag[j, 2], M.drag[j, 3], M.drag[j, 4], M.drag[j, 5])
    g = vehicle[1]
    bands = _tuple4(f, L.F_BANDS)
    fault_t, box, att_limit = f[L.F_FAULT_TIME], f[L.F_BOX], f[L.F_ATTITUDE_LIMIT]
    fs = L.F_FAILSAFE  # descent rate, accel, land altitude, min_effectiveness, max_tilt

    # the plant (Plant.__init__, set_fault of the first entry)
    s = _tuple12(f, L.F_INITIAL)
    plant_origin = (s[0], s[1], s[2])
    dyn = M.seg_dyn[j, 0]
    model = ((dyn[0], dyn[1], dyn[2], dyn[3], dyn[4], dyn[5], dyn[6]), kd, g, lateral, rigid)
    target, delivered, rotor_f = np.zeros(n), np.zeros(n), np.zeros(n)
    decay = lag_decay(tau, h, np.zeros(n))
    latched, normal = np.zeros((n, 4)), np.zeros((n, 4))
    last_thrust = np.zeros(n)
    latch_modes(M.seg_mode[j, 0], normal, False, latched, last_thrust)
    overridden = _modes_differ(M.seg_mode[j, 0], normal)
    applied = 0  # the entry the plant last applied
    b_now, known_now = np.ones(n), np.ones(n)
    # the control step: the allocator (Allocator), the laws' state
    matrix = np.zeros((n, 4))
    for i in range(n):
        _copy(matrix[i], healthy_allocation[i])
    yaw_kept, plain = True, not limited
    effectiveness = np.ones(n)
    work, rows4, g4, inv4 = np.zeros((6, n)), np.zeros((4, n)), np.zeros((4, 4)), np.zeros((4, 4))
    thrust_cmd, saturated_each = np.zeros(n), np.zeros(n, np.bool_)
    belief = np.ones(n)
    # rotors the allocator is told are stuck (ControlStep's _stuck: N, HELD, NaN for none) and what
    # it takes off (Allocator.set_stuck: their thrust and wrench)
    stuck_now, stuck_told, stuck_f = np.full(n, NAN), np.full(n, NAN), np.zeros(n)
    stuck_on = False
    stuck_w = (0.0, 0.0, 0.0, 0.0)
    alpha = _tuple4(f, L.F_ALPHA0)
    alpha_rate = (0.0, 0.0, 0.0, 0.0)
    a_last = p_last = NAN  # the adaptive law's and the position loop's last time (NaN: none yet)
    integral = (0.0, 0.0, 0.0)
    origin = (NAN, NAN, NAN)
    saturated = False
    fs_engaged = False
    fs_t0 = fs_z0 = fs_yaw0 = NAN
    # the metrics' accumulators
    acc = M.out[j, L.O_METRICS : L.O_METRICS + ACCUMULATORS]
    metrics_start(acc)
    tracks_position = pos_mode
    # the sensor (Sensor.__init__)
    if sensor is not None:
        s_rng = (np.zeros(624, np.int64), np.zeros(2, np.int64), np.zeros(1))
        mersenne.seed_into(s_rng[0], s_rng[1], sensor.seed[j])
        white, walk = sensor.white[j], sensor.walk[j]
        bias, reading, last_reading, held = np.zeros(12), np.zeros(12), np.zeros(12), np.zeros(12)
        frozen = np.zeros(12, np.bool_)
        have_last = False
        est = sensor.estimator[j]  # the IMU and its filter
        estimating = est[0] != 0.0
        filter_state, accel_state = np.zeros(FILTER_STATE), np.zeros(ACCEL_STATE)
        accel, estimate = np.zeros(3), np.zeros(12)
        imu_last, imu_held, imu_frozen, imu_have_last = np.zeros(3), np.zeros(3), np.zeros(3, np.bool_), False
        have_accel = False
    # the Qball-X4 (Powertrain.__init__)
    if qball is not None:
        q_rng = (np.zeros(624, np.int64), np.zeros(2, np.int64), np.zeros(1))
        mersenne.seed_into(q_rng[0], q_rng[1], qball.seed[j])
        pack, motor = qball.pack[j], qball.motor[j]
        pack = (pack[0], pack[1], pack[2], pack[3], pack[4])
        motor = (motor[0], motor[1], motor[2], motor[3], motor[4], motor[5], motor[6])
        noise = qball.battery[j, 1]
        charge = np.zeros(2)
        charge[0] = qball.battery[j, 0]
        charge[1] = pack[0] * cell_ocv(charge[0])
        battery_step(pack, charge, 0.0, 0.0, 0.0)
        voltage_measured = measured_voltage(charge[1], noise, q_rng)
        q_thrust, duty, q_work = np.zeros(n), np.zeros(n), np.zeros(n)
        compensated = qball.compensation[j] != 0
    # the detector (FaultDetector.__init__)
    if detector is not None:
        ds = detector.settings[j]
        d_settings = (
            ds[0], ds[1], ds[2], ds[3], ds[4], ds[5], ds[6], ds[7], int(ds[8]), ds[9], ds[10], ds[11], ds[12], ds[13],
            ds[14],
        )  # fmt: skip
        d_scale = (detector.scale[j, 0], detector.scale[j, 1], detector.scale[j, 2], detector.scale[j, 3])
        d_damp = (detector.damping[j, 0], detector.damping[j, 1], detector.damping[j, 2])
        d_model = (
            vehicle[0], g, (vehicle[2], vehicle[3], vehicle[4]), detector.normalised[j], d_scale, lo, hi, tau, d_damp,
        )  # fmt: skip
        v_stats = np.zeros((n, 5))
        v_stats[:, 3] = NAN  # (the slower test's 'since': none)
        buffers = (
            np.array([NAN, NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), np.zeros((n, n)), np.zeros(n), np.ones(n),
            np.zeros(n), np.zeros(n), np.zeros(9), np.zeros(n), np.full(n, NAN), np.zeros(n), np.zeros((n, n)),
            np.zeros(n), detector.detections[j], np.zeros((n, n + 1)), np.zeros(n), np.zeros((4, n)),
            np.zeros((4, 11)), np.zeros((n, 16)), np.zeros((n, 2)), np.zeros((n, 16)), np.zeros((4, 7)),
            v_stats,
        )  # fmt: skip
        detector_reset(buffers, d_settings[2])
    # the spin recovery (RecoveryStep, SpinRecovery): engaged once, when a rotor is known lost
    r_on = False
    r_q = r_partner = -1
    r_delta = 0.0
    r_origin = (NAN, NAN, NAN)
    r_axis = (0.0, 0.0, 1.0)
    if recovery is not None:
        rs = recovery.settings[j]
        r_me, r_c = rs[0], (rs[6], rs[7], rs[8], rs[9], rs[3], rs[10])  # mass, g, kp, kd, ki, tan(tilt_max)
        r_k = (rs[1], rs[2], dt, rs[4], rs[5])  # spin_min, partner_brake, dt, i_max, lag factor
        r_integral, r_delivered = np.zeros(3), np.zeros(n)
    # the air and the balance (Plant.__init__: Air, the centre of mass offset)
    air = STILL_AIR
    gusty = offset = False
    if disturbance is not None and ints[L.I_DISTURBANCE] != 0:
        wind, gust = disturbance.wind[j], np.zeros(3)
        wind = (wind[0], wind[1], wind[2])
        gusty, offset = disturbance.flags[j, 0] != 0, disturbance.flags[j, 1] != 0
        cog = (disturbance.cog[j, 0], disturbance.cog[j, 1], disturbance.cog[j, 2])
        if gusty:
            a_rng = (np.zeros(624, np.int64), np.zeros(2, np.int64), np.zeros(1))
            mersenne.seed_into(a_rng[0], a_rng[1], disturbance.seed[j])
            gust_start(gust, disturbance.sigma[j], a_rng)
        air = air_velocity(wind, gust)
    command = np.zeros(n)  # the last command sent (the detector's input)
    commanded = False

    seg = 0
    reason = 0
    t = 0.0
    k = 0
    for k in range(steps + 1):
        t_ns = k * dt_ns
        t = t_ns * 1e-9
        while seg + 1 < nseg and M.seg_ns[j, seg + 1] <= t_ns:
            seg += 1
        _fault_now(M.seg_b[j], M.seg_known[j], M.seg_ramp[j], seg, t_ns, b_now, known_now)
        truth = measure_odometry(s, rigid) if odometry else measure(s, rigid)  # what the metrics keep
        m = truth
        if sensor is not None and sensed:  # Sensor.measure: what the controller sees
            walk_bias(bias, walk, s_rng)
            sense(true_channels(s, rigid), bias, white, s_rng, reading)
            if estimating:
                have_accel = accelerometer(accel_state, s, dt, est[4], est[5], est[6], est[7], s_rng, accel)
            entry = sensor.faults[j, seg]
            faulted = False
            for c in range(entry.shape[0]):
                faulted = faulted or entry[c, 0] != 0.0
            have_last = group_faults(reading, entry, faulted, 0, t_ns, frozen, held, last_reading, have_last)
            if estimating and have_accel:  # the accelerometer's faults, on what it read
                imu_have_last = group_faults(
                    accel, entry, faulted, ODOMETRY_CHANNELS, t_ns, imu_frozen, imu_held, imu_last, imu_have_last
                )
            if estimating:  # what the filter makes of the saturated gyro, the accelerometer and the sources
                filter_step(
                    filter_state, saturate_gyro(reading, est[8]), accel, have_accel, est[1], est[2], est[3], est[4],
                    dt, estimate,
                )  # fmt: skip
                m = from_odometry(reported(estimate))
            else:
                m = from_odometry(reported(reading))
        # the reference
        if pos_mode:
            spx, spy, spz, spyaw = _setpoint(M.waypoints[j], nwp, t)
        else:
            att = L.F_ATTITUDE
            rv = (f[L.F_ALTITUDE0] + f[L.F_ALTITUDE_RATE] * t, f[att], f[att + 1], f[att + 2])
            rr = (f[L.F_ALTITUDE_RATE], 0.0, 0.0, 0.0)
        if detector is not None and detecting:  # from the measurement and the last command
            detector_step(d_settings, d_model, buffers, t, m, command, commanded)
        # what the allocator is told (allocator_belief)
        told = source != 0
        if source == 1:  # (annunciated_belief: and the rotors it says are stuck)
            _copy(belief, known_now)
            modes = M.seg_mode[j, seg]
            for i in range(n):
                stuck_now[i] = modes[i, 1] if modes[i, 0] == STUCK and known_now[i] == 0.0 else NAN
        elif source == 2 and detector is not None and detecting:
            believed_effectiveness(buffers[3], buffers[9], belief)
            if believed_stuck(buffers, stuck_now):
                for i in range(n):
                    if not math.isnan(stuck_now[i]):
                        belief[i] = 0.0
        # FailsafeStep: the check first
        if failsafe_on and not fs_engaged:
            least = 1.0
            if told:
                least = belief[0]
                for i in range(1, n):
                    least = belief[i] if belief[i] < least else least  # min(known)
            if failsafe_due(least, f[fs + 3], f[fs + 4], m[6], m[7]) != NOT_DUE:
                fs_engaged, fs_t0, fs_z0, fs_yaw0 = True, t, m[2], m[8]
        # RecoveryStep: engaged when a rotor is known lost and a diagonal pair is whole
        if recovery is not None and recovering and not r_on and told:
            r_q, r_partner, r_axis, r_delta, lost_bits = engagement(
                belief, r_me, recovery.pairs[j, : recovery.npairs[j]], r_k[1], recovery.axis[j], r_delivered
            )
            if r_q >= 0:
                r_on = True
                r_origin = origin if pos_mode and not math.isnan(origin[0]) else (m[0], m[1], m[2])
                ro = recovery.out[j]
                ro[0], ro[1], ro[2], ro[3] = t, r_q, r_partner, lost_bits
        if recovery is not None and r_on:  # SpinRecovery.update
            pi, pj = recovery.pairs[j, r_q, 0], recovery.pairs[j, r_q, 1]
            tx, ty, tz = r_origin[0] + spx, r_origin[1] + spy, r_origin[2] + spz
            r_delta, r_partner, lyap, roll_d, pitch_d = spin_step(
                m, (tx, ty, tz), (0.0, 0.0, 0.0), r_integral, recovery.rates[j], recovery.gains[j, r_q],
                recovery.ng[j], recovery.sign[j, r_q], r_delta, r_c, (pi, pj), r_partner, r_axis, r_k, lo, hi,
                thrust_cmd,
            )  # fmt: skip
            u = virtual(unit, thrust_cmd)
            ref = (tx, ty, tz, roll_d, pitch_d, m[8])
        else:
            # ControlStep: the allocator told of a new belief (the stuck rotors let go first)
            stuck_changed = told and _stuck_differ(stuck_now, stuck_told)
            if stuck_changed:
                stuck_on = False
            if told and _differ(belief, effectiveness):
                _copy(effectiveness, belief)
                healthy = True
                for i in range(n):
                    healthy = healthy and belief[i] == 1.0
                if healthy:
                    for i in range(n):
                        _copy(matrix[i], healthy_allocation[i])
                    yaw_kept = True
                else:
                    kept = allocation_matrix(unit, belief, rows4, g4, inv4, matrix)
                    if kept == UNCONTROLLABLE:
                        reason = UNCONTROLLABLE_REASON
                        break
                    yaw_kept = kept == 1
                plain = healthy and not limited
            if stuck_changed:  # Allocator.set_stuck: a rotor stuck as it was holds its last command
                _copy(stuck_told, stuck_now)
                for i in range(n):
                    as_was = stuck_now[i] == HELD
                    stuck_f[i] = 0.0 if math.isnan(stuck_now[i]) else (thrust_cmd[i] if as_was else stuck_now[i])
                    stuck_on = stuck_on or not math.isnan(stuck_now[i])
                if stuck_on:
                    stuck_w = virtual(unit, stuck_f)
            # the law: the failsafe's descent, the position loop around the inner law, or the law itself
            if fs_engaged:
                z, dz, ddz = descent(fs_z0, t - fs_t0, f[fs], f[fs + 1], f[fs + 2])
                rv, rr, ra = (z, 0.0, 0.0, fs_yaw0), (dz, 0.0, 0.0, 0.0), (ddz, 0.0, 0.0, 0.0)
                ref = (NAN, NAN, z, 0.0, 0.0, fs_yaw0)
            elif pos_mode:  # PositionController.update
                if math.isnan(origin[0]):
                    origin = (m[0], m[1], m[2])
                tx, ty, tz = origin[0] + spx, origin[1] + spy, origin[2] + spz
                e = (tx - m[0], ty - m[1], tz - m[2])
                ev = (0.0 - m[3], 0.0 - m[4], 0.0 - m[5])
                if not math.isnan(p_last) and t > p_last and not saturated and ki > 0.0:
                    integral = integrate_position(integral, e, t - p_last, i_max, i_band)
                p_last = t
                p_thrust, roll_d, pitch_d = position_command(loop, vehicle, m, e, ev, integral, (0.0, 0.0, 0.0), spyaw)
                if adaptive:
                    rv, rr = (tz, roll_d, pitch_d, spyaw), (0.0, 0.0, 0.0, 0.0)
                else:
                    rv, rr = (m[2], roll_d, pitch_d, spyaw), (m[5], 0.0, 0.0, 0.0)
                ra = (0.0, 0.0, 0.0, 0.0)
                ref = (tx, ty, tz, roll_d, pitch_d, spyaw)
            else:
                ra = (0.0, 0.0, 0.0, 0.0)
                ref = (NAN, NAN, rv[0], rv[1], rv[2], rv[3])
            if adaptive:  # AdaptiveController.update
                if saturated and freeze:
                    a_last = t
                else:
                    if not math.isnan(a_last) and t > a_last:
                        alpha = advance_estimates(alpha, alpha_rate, t - a_last, a_low, a_high)
                    a_last = t
                u, alpha_rate, lyap = adaptive_law(c1, c2, gamma, vehicle, m, rv, rr, ra, alpha)
            else:
                u0, u1, u2, u3, lyap = lyapunov_law(ka, kb, vehicle, m, rv, rr, ra)
                u = (u0, u1, u2, u3)
            if pos_mode and not fs_engaged and not adaptive:  # the loop's own thrust
                u = (p_thrust, u[1], u[2], u[3])
            # the allocation, its saturation fed back to the laws that take it; around stuck rotors
            # (Allocator._around_stuck) what the others must give is u less their wrench
            ua = u
            if stuck_on:
                ua = (u[0] - stuck_w[0], u[1] - stuck_w[1], u[2] - stuck_w[2], u[3] - stuck_w[3])
            if plain:
                allocate_into(matrix, ua, thrust_cmd)
                saturated = False
            else:
                allocate(ua, matrix, yaw_kept, effectiveness, lo, hi, work, thrust_cmd, saturated_each)
                saturated = False
                for i in range(n):
                    saturated = saturated or saturated_each[i]
            if stuck_on:
                for i in range(n):
                    if not math.isnan(stuck_told[i]):
                        thrust_cmd[i] = stuck_f[i]
            if recovery is not None and recovering:  # the rotors' lagged thrusts, where the recovery starts from
                for i in range(n):
                    r_delivered[i] = r_delivered[i] + r_k[4] * (thrust_cmd[i] - r_delivered[i])
        if qball is not None and powered:  # the mapper: PWM duties at the measured voltage or the nominal one
            duties(motor, thrust_cmd, voltage_measured if compensated else motor[2], duty)
            _copy(command, duty)
        else:
            _copy(command, thrust_cmd)
        commanded = True
        # the trace row's metrics and record
        if k == 0:
            tracks_position = pos_mode and math.isfinite(ref[0])
        metrics_update(acc, k == 0, t, truth, ref, bands, fault_t, tracks_position)
        if recording:
            for i in range(12):
                rec[j, k, i] = truth[i]
            for i in range(6):
                rec[j, k, 12 + i] = ref[i]
        # divergence: the plant's (state, position box), then the controller's
        reason = divergence_code(s, att_limit)
        if reason == FINITE and pos_mode:
            if outside_box(s, (plant_origin[0] + spx, plant_origin[1] + spy, plant_origin[2] + spz), box):
                reason = LEFT_BOX
        if reason == FINITE and not control_finite(u):
            reason = NON_FINITE_CONTROL
        if reason != FINITE or k == steps:
            break
        # Plant.advance: the entry's dynamics and stuck or floating rotors, then one control period
        if seg != applied:
            dyn = M.seg_dyn[j, seg]
            model = ((dyn[0], dyn[1], dyn[2], dyn[3], dyn[4], dyn[5], dyn[6]), kd, g, lateral, rigid)
            if _modes_differ(M.seg_mode[j, seg], M.seg_mode[j, applied]):
                latch_modes(M.seg_mode[j, seg], M.seg_mode[j, applied], False, latched, last_thrust)
                overridden = _modes_differ(M.seg_mode[j, seg], normal)
            applied = seg
        c = M.seg_c[j, seg]
        if not powered:
            if limited:
                clip(command, lo, hi, target)
            else:
                _copy(target, command)
            if not lagged:
                apply_effectiveness(target, b_now, c, unit, healthy_allocation, delivered)
                if overridden:
                    override(delivered, latched, k)
        for _ in range(substeps):
            if qball is not None and powered:  # the rotors follow the duties under the battery's true voltage
                rotors_advance(motor, command, charge[1], h, q_thrust, q_work)
                apply_effectiveness(q_thrust, b_now, c, unit, healthy_allocation, delivered)
            elif lagged:
                lag(target, tau, decay, rotor_f)
                apply_effectiveness(rotor_f, b_now, c, unit, healthy_allocation, delivered)
            if overridden and (powered or lagged):
                override(delivered, latched, k)
            thrust, mx, my, mz = forces(unit, scales, delivered)
            bx, by = lateral_force(lateral_rows, delivered) if lateral else (0.0, 0.0)
            w = (thrust, mx, my, mz, bx, by)
            if disturbance is not None and offset:
                w = about_mass_centre(w, cog)
            s = rk4(s, h, w, model, air)
            if ground:
                s = on_ground(s, slide_rate * h)
        if qball is not None and powered:  # Powertrain.end_step: the charge drawn, the voltage measured
            battery_step(pack, charge, (k + 1) * dt_ns * 1e-9, rotors_current(motor, q_thrust), dt)
            voltage_measured = measured_voltage(charge[1], noise, q_rng)
        _copy(last_thrust, delivered)
        if disturbance is not None and gusty:  # Air.advance
            gust_step(gust, disturbance.coef[j], a_rng)
            air = air_velocity(wind, gust)
    o = M.out[j]
    o[L.O_DIVERGED] = 1.0 if reason != FINITE else 0.0
    o[L.O_REASON] = reason
    o[L.O_STEPS] = k
    o[L.O_FINAL_TIME] = t
    for i in range(4):  # (the recovery flying, the trace has no estimates: neither has its last row)
        o[L.O_ESTIMATES + i] = alpha[i] if adaptive and not r_on else NAN
    for i in range(12):
        o[L.O_STATE + i] = s[i]
    o[L.O_FAILSAFE_TIME] = fs_t0
    o[L.O_TRACKS_POSITION] = 1.0 if tracks_position else 0.0
    if detector is not None and detecting:
        detector.count[j] = int(buffers[0][7])
        for i in range(n):
            detector.estimate[j, i] = buffers[3][i]


@C.jit(nogil=True)
def run_members(first, last, M, sensor, qball, detector, recovery, disturbance, rec, recording):
    """Members first .. last - 1. Without the GIL: batch/engine.py runs slices in threads, one per
    core (cheaper to compile than numba's parallel loops, and as fast here)."""
    for j in range(first, last):
        run_member(j, M, sensor, qball, detector, recovery, disturbance, rec, recording)
