"""The batch engine's compiled step loop: one member's whole trial per call, members in parallel.

This is the single-trial engine's arithmetic written out over flat arrays (core/sim/engine.py, plant.py,
model.py, allocation.py, controllers/, state.py, frames.py, sensors.py with Python's own Mersenne
Twister and gauss, the Qball-X4's qball/battery.py, motor.py and powertrain.py), in the same order
of operations, so
that both engines agree to rounding (the batch tests hold them to 1e-9). numba compiles it on
first use and caches the machine code next to this file (or in NUMBA_CACHE_DIR); the single-trial
engine never imports it.

Layouts (the column indices below are the contract with batch/engine.py, which fills the arrays):
    ip   int64   [member, I_*]      switches and counts
    fp   float64 [member, F_*]      vehicle, gains, reference, initial state, criteria
    geometry     unit [m, 4, n] (B_u), galloc [m, n, 4] (its pseudo-inverse), lat [m, 2, n],
                 lo, hi, tau [m, n]  (limits as +-inf when absent)
    waypoints    wp [m, K, 5]        (time s, x, y, z m, yaw rad), sorted, I_NWP used
    segments     the fault timeline: seg_ns [m, S] start (ns), seg_b [m, S, n] rotor effectiveness,
                 seg_c [m, S, 4] channel effectiveness, seg_dyn [m, S, 7] (mass, Jx, Jy, Jz and the
                 gyroscopic cx, cy, cz of the plant's Dynamics), seg_m [m, S, n, 4] the allocator's
                 matrix, seg_known [m, S, n] its effectiveness, seg_flags [m, S, 2] (yaw kept, plain),
                 seg_mode [m, S, n, 4] each rotor's mode (FaultState.modes: normal 0, stuck 1,
                 float 2, and its three numbers), seg_ramp [m, S, n, 3] each rotor's degradation
                 ramp (start ns, end ns, effectiveness at its start; end -1: none), to the
                 effectiveness in seg_b; seg_sensor [m, S, 12, 3] each odometry channel's sensor
                 fault (mode, value, start ns: FaultState.sensors; [m, 1, 12, 3] when no member
                 has a sensor)
    out  float64 [member, O_*]      results (see O_* below)
    rec  float64 [member, steps + 1, 18] per-step state (12) and tracked reference (6) when
                 I_RECORD, else a [member, 1, 18] placeholder
"""

import math

import numpy as np
from numba import njit

from ..core.control import failsafe
from ..core.vehicle import frames
from ..qball import lipo

# ip columns
I_MODEL, I_CTRL, I_POS, I_MEAS, I_STEPS, I_SUB, I_GROUND, I_LIMITED, I_LAGGED, I_LATERAL = range(10)
I_NSEG, I_NWP, I_FREEZE, I_DT_NS, I_RECORD, I_SENSOR, I_SEED = range(10, 17)
I_QBALL, I_QSEED, I_COMP = range(17, 20)  # the Qball-X4 powertrain; its battery's noise seed; compensation
I_FAILSAFE = 20  # the controller's failsafe (descend)
NI = 21
# fp columns
F_MASS, F_G, F_JX, F_JY, F_JZ, F_SX, F_SY, F_SZ = range(8)
F_KA, F_KB, F_C1, F_C2, F_GAMMA, F_ALPHA0 = 8, 12, 16, 20, 24, 28
F_AMIN, F_AMAX, F_KP, F_KDP, F_KI, F_IMAX, F_IBAND, F_TANTILT, F_CLIMB = range(32, 41)
F_ALT0, F_ALTRATE, F_ATT = 41, 42, 43  # F_ATT .. +3
F_INIT = 46  # 12 values
F_FAULT_T, F_BAND, F_BOX, F_ATT_LIMIT = 58, 59, 63, 64  # F_BAND .. +4
F_WHITE, F_WALK = 65, 77  # the sensor's white noise and walk step sigmas per channel (Sensor, 12 each)
# the Qball-X4 (qball/): battery cells, resistance, capacity (A s), initial charge, noise, ripple
# amplitude and frequency; motor gain, bandwidth, nominal voltage, exponent, PWM range, current
F_CELLS, F_RES, F_CAP, F_SOC, F_VNOISE, F_RIPPLE, F_RIPPLE_F = range(89, 96)
F_KGAIN, F_BW, F_VNOM, F_VEXP, F_PWM_MIN, F_PWM_MAX, F_CURRENT = range(96, 103)
F_FS_RATE, F_FS_ACCEL, F_FS_LAND, F_FS_MIN_EFF, F_FS_TILT = range(103, 108)  # FailsafeSettings
NF = 108
# out columns
O_DIVERGED, O_REASON, O_STEPS, O_FINAL_T = range(4)
O_FINAL_ERR, O_RMS, O_PEAK, O_OVERSHOOT, O_SETTLE = 4, 8, 12, 16, 20  # 4 channels each
O_POS_FINAL, O_POS_PEAK, O_TILT, O_EST, O_STATE = 24, 25, 26, 27, 31  # O_EST .. +4, O_STATE .. +12
NO = 43
# divergence reasons (O_REASON)
REASONS = ("", "non-finite state", "attitude beyond 90 deg", "position error beyond {box:g} m", "non-finite control")

PI = math.pi
TWO_PI = 2.0 * math.pi
DEG = 180.0 / math.pi
EPS = 1e-12
INF = math.inf
HELD = -1.0  # faults.HELD: a stuck rotor keeps the thrust it delivered when it stuck


@njit(cache=True, inline="always")
def _wrap(a):
    if -PI < a <= PI:
        return a
    w = np.fmod(a + PI, TWO_PI)  # C fmod, as math.fmod
    if w <= 0.0:
        w += TWO_PI
    return w - PI


@njit(cache=True, inline="always")
def _clip1(s):
    # Python's max(-1.0, min(1.0, s)) (inlined: the lanes call it in their vectorised loops too)
    m = s if s < 1.0 else 1.0
    return m if m > -1.0 else -1.0


@njit(cache=True)
def _tilt_deg(roll, pitch):
    """The angle between body z and world z, deg (failsafe.tilt, metrics.position_metrics)."""
    return math.acos(_clip1(math.cos(roll) * math.cos(pitch))) * DEG


@njit(cache=True)
def _euler(x, y, z, w):
    # frames.quaternion_to_euler without its check (a plant state is never degenerate: a non-finite
    # one ends the trial as diverged)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(_clip1(2 * (w * y - z * x)))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


# The frame maps are frames.py's own functions, compiled as they are (the same arithmetic by
# construction). quaternion_to_euler and wrap_angle are not: numba compiles neither a formatted
# exception nor math.fmod, so _euler and _wrap above restate them.
_quat = njit(cache=True)(frames.euler_to_quaternion)
_euler_rates = njit(cache=True)(frames.euler_rates_from_body_rates)
_body_rates = njit(cache=True)(frames.body_rates_from_euler_rates)
_rotation = njit(cache=True)(frames.rotation_body_to_world)
_descent = njit(cache=True)(failsafe.descent)


@njit(cache=True)
def _body_velocity_and_rates(s, rigid):
    """odometry_values' body-frame velocity (world_to_body) and body rates of the plant vector s."""
    roll, pitch, yaw = s[6], s[7], s[8]
    rot = _rotation(roll, pitch, yaw)
    bv0 = rot[0][0] * s[3] + rot[1][0] * s[4] + rot[2][0] * s[5]
    bv1 = rot[0][1] * s[3] + rot[1][1] * s[4] + rot[2][1] * s[5]
    bv2 = rot[0][2] * s[3] + rot[1][2] * s[4] + rot[2][2] * s[5]
    if rigid:
        return bv0, bv1, bv2, s[9], s[10], s[11]
    p, q, r = _body_rates(roll, pitch, s[9], s[10], s[11])
    return bv0, bv1, bv2, p, q, r


@njit(cache=True)
def _measure(s, rigid, odometry, m):
    """VehicleState.measure / measure_odometry of the plant vector s into m (12: position,
    velocity, euler, euler rates)."""
    roll, pitch, yaw = s[6], s[7], s[8]
    for i in range(6):
        m[i] = s[i]
    if odometry:
        qx, qy, qz, qw = _quat(roll, pitch, yaw)
        bv0, bv1, bv2, p, q, r = _body_velocity_and_rates(s, rigid)
        a0, a1, a2 = _euler(qx, qy, qz, qw)
        rot = _rotation(a0, a1, a2)  # body_to_world at the decoded angles
        m[3] = rot[0][0] * bv0 + rot[0][1] * bv1 + rot[0][2] * bv2
        m[4] = rot[1][0] * bv0 + rot[1][1] * bv1 + rot[1][2] * bv2
        m[5] = rot[2][0] * bv0 + rot[2][1] * bv1 + rot[2][2] * bv2
        m[6], m[7], m[8] = a0, a1, a2
        m[9], m[10], m[11] = _euler_rates(a0, a1, p, q, r)
        return
    canonical = abs(pitch) <= PI / 2 and -PI < roll <= PI and -PI < yaw <= PI
    if canonical:
        m[6], m[7], m[8] = roll, pitch, yaw
        if rigid:
            m[9], m[10], m[11] = _euler_rates(roll, pitch, s[9], s[10], s[11])
        else:
            m[9], m[10], m[11] = s[9], s[10], s[11]
        return
    qx, qy, qz, qw = _quat(roll, pitch, yaw)
    a0, a1, a2 = _euler(qx, qy, qz, qw)
    if rigid:
        p, q, r = s[9], s[10], s[11]
    else:
        p, q, r = _body_rates(roll, pitch, s[9], s[10], s[11])
    m[6], m[7], m[8] = a0, a1, a2
    m[9], m[10], m[11] = _euler_rates(a0, a1, p, q, r)


# -- the sensor's noise: Python's random.Random, bit for bit (MT19937, its seeding, random, gauss) --

MASK32 = 0xFFFFFFFF


@njit(cache=True)
def _mt_seed(mt, st, seed):
    """random.Random(seed) for 0 <= seed < 2**32 (one key word): init_by_array([seed]). ``st``:
    [index, has a cached gauss (0/1)]."""
    mt[0] = 19650218
    for i in range(1, 624):
        mt[i] = (1812433253 * (mt[i - 1] ^ (mt[i - 1] >> 30)) + i) & MASK32
    i = 1
    for _ in range(624):
        mt[i] = ((mt[i] ^ (((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1664525) & MASK32)) + seed) & MASK32
        i += 1
        if i >= 624:
            mt[0] = mt[623]
            i = 1
    for _ in range(623):
        mt[i] = ((mt[i] ^ (((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1566083941) & MASK32)) - i) & MASK32
        i += 1
        if i >= 624:
            mt[0] = mt[623]
            i = 1
    mt[0] = 0x80000000
    st[0] = 624
    st[1] = 0


@njit(cache=True)
def _mt_next(mt, st):
    """The next 32-bit output (genrand_uint32)."""
    if st[0] >= 624:
        for k in range(624):
            y = (mt[k] & 0x80000000) | (mt[(k + 1) % 624] & 0x7FFFFFFF)
            mt[k] = mt[(k + 397) % 624] ^ (y >> 1) ^ (0x9908B0DF if y & 1 else 0)
        st[0] = 0
    y = mt[st[0]]
    st[0] += 1
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    y ^= y >> 18
    return y


@njit(cache=True)
def _random(mt, st):
    # Random.random: 53 bits from two outputs
    a = _mt_next(mt, st) >> 5
    b = _mt_next(mt, st) >> 6
    return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _gauss(mt, st, cached):
    """Random.gauss(0.0, 1.0): Box-Muller, the second value kept for the next call (cached[0])."""
    if st[1]:
        st[1] = 0
        z = cached[0]
    else:
        x2pi = _random(mt, st) * TWO_PI
        g2rad = math.sqrt(-2.0 * math.log(1.0 - _random(mt, st)))
        z = math.cos(x2pi) * g2rad
        cached[0] = math.sin(x2pi) * g2rad
        st[1] = 1
    return 0.0 + z * 1.0


@njit(cache=True)
def _sense(s, rigid, t_ns, white, walk, sensors, sensed, mt, st, cached, bias, last, frozen, held, m):
    """Sensor.measure then VehicleState.from_odometry_values: what the controller sees of the plant
    vector s, into m. The walk's draws, then the white noise's, channel by channel; then the
    entry's sensor faults (``sensors`` [12, 3], ``sensed``: any); ``last`` the channels reported
    the step before (``held[0]``: whether there was one), ``frozen`` [12, 2] the frozen ones."""
    for c in range(12):
        if walk[c] != 0.0:
            bias[c] += walk[c] * _gauss(mt, st, cached)
    bv0, bv1, bv2, p, q, r = _body_velocity_and_rates(s, rigid)
    true = (s[0], s[1], s[2], bv0, bv1, bv2, s[6], s[7], s[8], p, q, r)
    out = np.empty(12)
    for c in range(12):
        x = white[c] * _gauss(mt, st, cached) if white[c] != 0.0 else 0.0
        out[c] = true[c] + bias[c] + x
    if sensed:
        for c in range(12):
            mode, value, start = sensors[c, 0], sensors[c, 1], sensors[c, 2]
            if mode == 1.0:  # bias
                out[c] += value
            elif mode == 2.0:  # drift
                out[c] += value * (t_ns - start) * 1e-9
            elif mode == 3.0:  # frozen: the value of the step it froze on
                if frozen[c, 0] == 0.0:
                    frozen[c, 0] = 1.0
                    frozen[c, 1] = last[c] if held[0] else out[c]
                out[c] = frozen[c, 1]
            if mode != 3.0:
                frozen[c, 0] = 0.0
    else:
        for c in range(12):
            frozen[c, 0] = 0.0
    for c in range(12):
        last[c] = out[c]
    held[0] = True
    qx, qy, qz, qw = _quat(out[6], out[7], out[8])
    a0, a1, a2 = _euler(qx, qy, qz, qw)
    rot = _rotation(a0, a1, a2)  # body_to_world at the decoded angles
    m[0], m[1], m[2] = out[0], out[1], out[2]
    m[3] = rot[0][0] * out[3] + rot[0][1] * out[4] + rot[0][2] * out[5]
    m[4] = rot[1][0] * out[3] + rot[1][1] * out[4] + rot[1][2] * out[5]
    m[5] = rot[2][0] * out[3] + rot[2][1] * out[4] + rot[2][2] * out[5]
    m[6], m[7], m[8] = a0, a1, a2
    m[9], m[10], m[11] = _euler_rates(a0, a1, out[9], out[10], out[11])


# -- the Qball-X4 powertrain (qball/battery.py, motor.py, powertrain.py), in their arithmetic --

_cell_ocv = njit(cache=True)(lipo.cell_ocv)  # the battery's own curve, compiled


@njit(cache=True)
def _battery_step(q, bat, t, current, dt):
    """Battery.step: the terminal voltage at t under ``current``, then the charge drawn over dt.
    bat: [soc, voltage]."""
    ripple = q[F_RIPPLE] * math.sin(TWO_PI * q[F_RIPPLE_F] * t)
    v = q[F_CELLS] * _cell_ocv(bat[0]) - current * q[F_RES] + ripple
    bat[1] = v if v > 0.0 else 0.0
    s = bat[0] - current * dt / q[F_CAP]
    bat[0] = s if s > 0.0 else 0.0


@njit(cache=True)
def _battery_measure(q, bat, mt, st, cached):
    sigma = q[F_VNOISE]
    if sigma != 0.0:  # Random.gauss(0.0, sigma)
        return bat[1] + (0.0 + _gauss(mt, st, cached) * sigma)
    return bat[1] + 0.0


@njit(cache=True)
def _gain_at(q, voltage):
    v = voltage if voltage > 0.0 else 0.0  # max(voltage, 0.0)
    return q[F_KGAIN] * (v / q[F_VNOM]) ** q[F_VEXP]


@njit(cache=True)
def _to_pwm(q, thrust, voltage, out):
    """motor.thrust_to_pwm: the duty per rotor (the mapper's step)."""
    k = _gain_at(q, voltage)
    for i in range(thrust.shape[0]):
        u = thrust[i] / k if k > 0 else q[F_PWM_MAX]
        if u < q[F_PWM_MIN]:
            u = q[F_PWM_MIN]
        elif u > q[F_PWM_MAX]:
            u = q[F_PWM_MAX]
        out[i] = u


@njit(cache=True)
def _rotors_advance(q, duty, voltage, h, thrust):
    """Rotors.advance: each rotor's thrust a physics step on towards K(V) x its duty."""
    k = _gain_at(q, voltage)
    a = math.exp(-q[F_BW] * h)
    for i in range(thrust.shape[0]):
        u = duty[i] if not (q[F_PWM_MIN] > duty[i]) else q[F_PWM_MIN]  # min(max(u, lo), hi)
        u = u if not (q[F_PWM_MAX] < u) else q[F_PWM_MAX]
        ft = k * u
        thrust[i] = ft + (thrust[i] - ft) * a


@njit(cache=True)
def _rotors_current(q, thrust):
    c = q[F_CURRENT]
    tot = 0.0
    for i in range(thrust.shape[0]):
        f = thrust[i] if not (0.0 > thrust[i]) else 0.0  # max(f, 0.0)
        tot += c * f**1.5
    return tot


@njit(cache=True)
def _times_row(mat, k, f):
    """Row k of a geometry matrix times f (Geometry.virtual). Geometry._compile sums the non-zero terms in column
    order; the dense sum in the same order gives the same bits for finite values (a zero term adds
    +-0, a +-1 coefficient multiplies exactly) without a branch per term."""
    acc = 0.0
    for i in range(mat.shape[1]):
        acc += mat[k, i] * f[i]
    return acc


@njit(cache=True)
def _alloc_row(mat, k, u):
    # Geometry._allocate: row k of the n x 4 allocation times u (as _times_row)
    return 0.0 + mat[k, 0] * u[0] + mat[k, 1] * u[1] + mat[k, 2] * u[2] + mat[k, 3] * u[3]


@njit(cache=True)
def _deriv(s, f, out, unit, lat, lateral, dyn, kd, sx, sy, sz, g, rigid):
    thrust = _times_row(unit, 0, f)
    ux = _times_row(unit, 1, f)
    uy = _times_row(unit, 2, f)
    uz = _times_row(unit, 3, f)
    vx, vy, vz = s[3], s[4], s[5]
    roll, pitch, yaw = s[6], s[7], s[8]
    w1, w2, w3 = s[9], s[10], s[11]
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(pitch), math.sin(pitch)
    cp, sp = math.cos(yaw), math.sin(yaw)
    m = dyn[0]
    jx, jy, jz, cx, cy, cz = dyn[1], dyn[2], dyn[3], dyn[4], dyn[5], dyn[6]
    tm = thrust / m
    ax = tm * (cp * st * cf + sp * sf) - kd[0] * vx / m
    ay = tm * (sp * st * cf - cp * sf) - kd[1] * vy / m
    az = tm * ct * cf - kd[2] * vz / m - g
    if lateral:
        bx = 0.0
        by = 0.0
        for i in range(f.shape[0]):
            bx += lat[0, i] * f[i]
            by += lat[1, i] * f[i]
        bx = bx / m
        by = by / m
        ax += cp * ct * bx + (cp * st * sf - sp * cf) * by
        ay += sp * ct * bx + (sp * st * sf + cp * cf) * by
        az += -st * bx + ct * sf * by
    mx = ux * sx
    my = uy * sy
    mz = uz * sz
    out[0], out[1], out[2], out[3], out[4], out[5] = vx, vy, vz, ax, ay, az
    if rigid:
        p, q, r = w1, w2, w3
        out[9] = (mx - kd[3] * p - q * r * cx) / jx
        out[10] = (my - kd[4] * q - p * r * cy) / jy
        out[11] = (mz - kd[5] * r - p * q * cz) / jz
        tt = st / ct
        out[6] = p + sf * tt * q + cf * tt * r
        out[7] = cf * q - sf * r
        out[8] = (sf * q + cf * r) / ct
        return
    out[6], out[7], out[8] = w1, w2, w3
    out[9] = (mx - kd[3] * w1 - w2 * w3 * cx) / jx
    out[10] = (my - kd[4] * w2 - w1 * w3 * cy) / jy
    out[11] = (mz - kd[5] * w3 - w2 * w1 * cz) / jz


@njit(cache=True)
def _rk4(s, f, h, k1, k2, k3, k4, tmp, unit, lat, lateral, dyn, kd, sx, sy, sz, g, rigid):
    _deriv(s, f, k1, unit, lat, lateral, dyn, kd, sx, sy, sz, g, rigid)
    for i in range(12):
        tmp[i] = s[i] + 0.5 * h * k1[i]
    _deriv(tmp, f, k2, unit, lat, lateral, dyn, kd, sx, sy, sz, g, rigid)
    for i in range(12):
        tmp[i] = s[i] + 0.5 * h * k2[i]
    _deriv(tmp, f, k3, unit, lat, lateral, dyn, kd, sx, sy, sz, g, rigid)
    for i in range(12):
        tmp[i] = s[i] + h * k3[i]
    _deriv(tmp, f, k4, unit, lat, lateral, dyn, kd, sx, sy, sz, g, rigid)
    h6 = h / 6.0
    for i in range(12):
        s[i] = s[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def _apply(mat, u0, u1, u2, u3, out):
    # Allocator._apply: sum(c * x for c, x in zip(row, u)) of a dense n x 4 matrix
    for i in range(mat.shape[0]):
        out[i] = 0.0 + mat[i, 0] * u0 + mat[i, 1] * u1 + mat[i, 2] * u2 + mat[i, 3] * u3


@njit(cache=True)
def _shift(f, d, lo, hi, out):
    """Allocator._shifted: False when no shift along d fits."""
    kmin, kmax = -INF, INF
    for i in range(f.shape[0]):
        x, di = f[i], d[i]
        if abs(di) < EPS:
            if not (lo[i] - EPS <= x <= hi[i] + EPS):
                return False
            continue
        a, b = (lo[i] - x) / di, (hi[i] - x) / di
        if a > b:
            a, b = b, a
        if a > kmin:
            kmin = a
        if b < kmax:
            kmax = b
    if kmin > kmax:
        return False
    k = kmin if kmin > 0.0 else 0.0
    if kmax < k:
        k = kmax
    for i in range(f.shape[0]):
        out[i] = f[i] + k * d[i]
    return True


@njit(cache=True)
def _fits(f, lo, hi):
    for i in range(f.shape[0]):
        if not (lo[i] - EPS <= f[i] <= hi[i] + EPS):
            return False
    return True


@njit(cache=True)
def _allocate(u, mat, galloc, yaw_kept, plain, known, lo, hi, out, w):
    """Allocator.allocate into out (rotor thrust commands); returns whether a rotor is saturated.
    ``w``: scratch [6, n]."""
    n = out.shape[0]
    if plain:
        for i in range(n):
            out[i] = _alloc_row(galloc, i, u)
        return False
    d, base, rp, yw, f, tmp = w[0], w[1], w[2], w[3], w[4], w[5]
    _apply(mat, 1.0, 0.0, 0.0, 0.0, d)
    _apply(mat, u[0], 0.0, 0.0, 0.0, base)
    _apply(mat, 0.0, u[1], u[2], 0.0, rp)
    if yaw_kept:
        _apply(mat, 0.0, 0.0, 0.0, u[3], yw)
    else:
        for i in range(n):
            yw[i] = 0.0
    for i in range(n):
        tmp[i] = base[i] + 1.0 * rp[i]
    if not _shift(tmp, d, lo, hi, f):
        lo_s, hi_s = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo_s + hi_s)
            for i in range(n):
                tmp[i] = base[i] + mid * rp[i]
            if _shift(tmp, d, lo, hi, f):
                lo_s = mid
            else:
                hi_s = mid
        for i in range(n):
            tmp[i] = base[i] + lo_s * rp[i]
        if not _shift(tmp, d, lo, hi, f):
            for i in range(n):
                f[i] = tmp[i]
    for i in range(n):
        tmp[i] = f[i] + yw[i]
    s_yaw = 1.0
    if not _fits(tmp, lo, hi):
        lo_s, hi_s = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo_s + hi_s)
            for i in range(n):
                tmp[i] = f[i] + mid * yw[i]
            if _fits(tmp, lo, hi):
                lo_s = mid
            else:
                hi_s = mid
        s_yaw = lo_s
    sat = False
    for i in range(n):
        x = f[i] + s_yaw * yw[i]
        c = x if not (lo[i] > x) else lo[i]
        c = c if not (c > hi[i]) else hi[i]
        out[i] = c
        if known[i] > 0.0 and (c <= lo[i] + 1e-9 or c >= hi[i] - 1e-9):
            sat = True
    return sat


@njit(cache=True)
def _unit_random(seed, rotor, step):
    """faults.unit_random: splitmix64 of (seed, rotor, step) in wrapping uint64 arithmetic (the
    Python version masks its big integers to 64 bits: the same bits)."""
    c1, c2, c3 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
    z = np.uint64(seed) * c1 + np.uint64(rotor) * c2 + np.uint64(step) * c3
    for _ in range(2):
        z = (z ^ (z >> np.uint64(30))) * c2
        z = (z ^ (z >> np.uint64(27))) * c3
        z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _modes_applied(new, old, first, ov, last_thrust):
    """Plant.set_fault's overrides when the rotor modes change from ``old`` to ``new`` ([n, 4]):
    ov[i] = (mode, p1, p2, p3); a rotor stuck at HELD latches the thrust it delivered last, unless
    it was stuck the same way before (it keeps what it latched)."""
    n = new.shape[0]
    same = not first
    if same:
        for i in range(n):
            for c in range(4):
                if new[i, c] != old[i, c]:
                    same = False
    if same:
        return
    for i in range(n):
        mode = new[i, 0]
        if mode == 1.0:
            if new[i, 1] != HELD:
                ov[i, 0], ov[i, 1] = 1.0, new[i, 1]
            elif (
                not first
                and old[i, 0] == new[i, 0]
                and old[i, 1] == new[i, 1]
                and old[i, 2] == new[i, 2]
                and old[i, 3] == new[i, 3]
            ):
                pass  # still stuck: keeps the thrust it latched
            else:
                ov[i, 0], ov[i, 1] = 1.0, last_thrust[i]
        elif mode == 2.0:
            ov[i, 0], ov[i, 1], ov[i, 2], ov[i, 3] = 2.0, new[i, 1], new[i, 2], new[i, 3]
        else:
            ov[i, 0] = 0.0


@njit(cache=True)
def _override(f, ov, step):
    """Plant._override: stuck and floating rotors deliver their own thrust."""
    for i in range(f.shape[0]):
        if ov[i, 0] == 1.0:
            f[i] = ov[i, 1]
        elif ov[i, 0] == 2.0:
            f[i] = ov[i, 1] + (ov[i, 2] - ov[i, 1]) * _unit_random(ov[i, 3], i, step)


@njit(cache=True)
def _applied(cmd, b, c, unit, galloc, out, tmp, cu):
    """FaultState.applied_thrust: the rotor forces the plant produces for commanded forces."""
    n = cmd.shape[0]
    if c[0] != 1.0 or c[1] != 1.0 or c[2] != 1.0 or c[3] != 1.0:
        u0 = _times_row(unit, 0, cmd)
        u1 = _times_row(unit, 1, cmd)
        u2 = _times_row(unit, 2, cmd)
        u3 = _times_row(unit, 3, cmd)
        if n == 4:
            cu[0], cu[1], cu[2], cu[3] = c[0] * u0, c[1] * u1, c[2] * u2, c[3] * u3
            for i in range(n):
                tmp[i] = _alloc_row(galloc, i, cu)
        else:  # scale the wrench, keep the null-space part of the command
            cu[0], cu[1], cu[2], cu[3] = (c[0] - 1.0) * u0, (c[1] - 1.0) * u1, (c[2] - 1.0) * u2, (c[3] - 1.0) * u3
            for i in range(n):
                tmp[i] = cmd[i] + _alloc_row(galloc, i, cu)
        for i in range(n):
            out[i] = b[i] * tmp[i]
        return
    for i in range(n):
        out[i] = b[i] * cmd[i]


@njit(cache=True)
def _run_member(j, ip, fp, kd, unit, galloc, lat, lo, hi, tau, wp, seg_ns, seg_b, seg_c, seg_dyn, seg_m, seg_known, seg_flags, seg_mode, seg_ramp, seg_sensor, out, rec):  # noqa: E501  # fmt: skip
    n = unit.shape[2]
    model, ctrl, pos_mode, odometry = ip[j, I_MODEL], ip[j, I_CTRL], ip[j, I_POS], ip[j, I_MEAS]
    steps, substeps, ground, limited, lagged = (
        ip[j, I_STEPS],
        ip[j, I_SUB],
        ip[j, I_GROUND],
        ip[j, I_LIMITED],
        ip[j, I_LAGGED],
    )
    lateral, nseg, nwp, freeze, dt_ns, record = (
        ip[j, I_LATERAL],
        ip[j, I_NSEG],
        ip[j, I_NWP],
        ip[j, I_FREEZE],
        ip[j, I_DT_NS],
        ip[j, I_RECORD],
    )
    rigid = model == 2  # the rigid body: body rates in the state, Eq. 2-14 / 2-17
    U = unit[j]
    GA = galloc[j]
    LT = lat[j]
    LO, HI, TAU = lo[j], hi[j], tau[j]
    mass, g = fp[j, F_MASS], fp[j, F_G]
    jx, jy, jz = fp[j, F_JX], fp[j, F_JY], fp[j, F_JZ]
    sx, sy, sz = fp[j, F_SX], fp[j, F_SY], fp[j, F_SZ]
    KD = kd[j]
    fault_t, box, att_limit = fp[j, F_FAULT_T], fp[j, F_BOX], fp[j, F_ATT_LIMIT]
    h = dt_ns * 1e-9 / substeps  # the physics step (Plant.step: dt / substeps)
    decay = np.zeros(n)  # a lagged rotor's exp(-h / tau) over a physics step (Plant._lagged)
    for i in range(n):
        if TAU[i] != 0.0:
            decay[i] = math.exp(-h / TAU[i])
    # state
    s = np.empty(12)
    for i in range(12):
        s[i] = fp[j, F_INIT + i]
    meas = np.empty(12)
    k1, k2, k3, k4, tmp = np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12)
    rotor_f = np.zeros(n)  # lagged rotors' thrust state
    last_thrust = np.zeros(n)
    target = np.empty(n)
    fbuf = np.empty(n)
    tmpn = np.empty(n)
    cmd = np.empty(n)
    w = np.empty((6, n))
    u = np.empty(4)
    ref = np.empty(6)  # tracked (x, y, z, roll, pitch, yaw)
    # controller state
    alpha = np.empty(4)
    alpha_dot = np.zeros(4)
    for i in range(4):
        alpha[i] = fp[j, F_ALPHA0 + i]
    a_tlast = -1.0
    a_has_t = False
    integral = np.zeros(3)
    p_has_t = False
    p_tlast = 0.0
    origin = np.empty(3)
    have_origin = False
    saturated = False
    plant_origin = np.empty(3)
    for i in range(3):
        plant_origin[i] = s[i]
    # metrics
    e0 = np.empty(4)
    e = np.empty(4)
    omax = np.empty(4)
    rms_s = np.zeros(4)
    rms_n = np.zeros(4)
    peak = np.full(4, np.nan)
    last_out = np.full(4, -1.0)  # time of the last step outside the band (-1: none)
    bands = np.empty(4)
    for i in range(4):
        bands[i] = fp[j, F_BAND + i]
    pos_final = np.nan
    pos_peak = np.nan
    tilt_peak = np.nan
    vv = np.empty(4)
    cu = np.empty(4)
    ovr = np.zeros((n, 4))  # the plant's stuck / floating rotor overrides
    has_modes = False
    for q in range(nseg):
        for i in range(n):
            if seg_mode[j, q, i, 0] != 0.0:
                has_modes = True
    sensor = ip[j, I_SENSOR] != 0  # the Sensor's state: its generator, walk bias, the last report
    white, walk = fp[j, F_WHITE : F_WHITE + 12], fp[j, F_WALK : F_WALK + 12]
    mt = np.zeros(624, np.int64)
    mt_st = np.zeros(2, np.int64)
    cached = np.zeros(1)
    if sensor:
        _mt_seed(mt, mt_st, ip[j, I_SEED])
    bias = np.zeros(12)
    last_out12 = np.zeros(12)
    frozen = np.zeros((12, 2))
    held = np.zeros(1, np.bool_)
    sensed_m = np.empty(12)
    sensed = np.zeros(nseg, np.bool_)  # per fault entry: whether it has a sensor fault
    least_known = np.ones(nseg)  # per fault entry: the lowest effectiveness told to the allocator
    for q in range(nseg):
        if sensor:
            for c in range(12):
                sensed[q] = sensed[q] or seg_sensor[j, q, c, 0] != 0.0
        least = seg_known[j, q, 0]
        for i in range(1, n):
            least = seg_known[j, q, i] if seg_known[j, q, i] < least else least
        least_known[q] = least
    failsafe = ip[j, I_FAILSAFE] != 0  # the controller's failsafe (controllers/failsafe.py)
    fs_engaged = False
    fs_t0 = fs_z0 = fs_yaw0 = 0.0
    qball = ip[j, I_QBALL] != 0  # the Qball-X4 powertrain (Powertrain.__init__)
    qp = fp[j]
    q_mt, q_st, q_cached = np.zeros(624, np.int64), np.zeros(2, np.int64), np.zeros(1)
    bat = np.zeros(2)  # state of charge, terminal voltage
    q_thrust = np.zeros(n)
    duty = np.zeros(n)
    measured_v = 0.0
    if qball:
        _mt_seed(q_mt, q_st, ip[j, I_QSEED])
        bat[0] = qp[F_SOC]
        bat[1] = qp[F_CELLS] * _cell_ocv(bat[0])
        _battery_step(qp, bat, 0.0, 0.0, 0.0)
        measured_v = _battery_measure(qp, bat, q_mt, q_st, q_cached)
    has_ramps = False
    for q in range(nseg):
        for i in range(n):
            if seg_ramp[j, q, i, 1] >= 0.0:
                has_ramps = True
    b_now = np.empty(n)
    applied_seg = 0
    if has_modes:  # the plant applies the first entry when it is built (nothing delivered yet)
        _modes_applied(seg_mode[j, 0], seg_mode[j, 0], True, ovr, last_thrust)
    spx = spy = spz = spyaw = 0.0
    tx = ty = tz = pthrust = 0.0
    seg = 0
    reason = 0
    t = 0.0
    k = 0
    for k in range(steps + 1):
        t_ns = k * dt_ns
        t = t_ns * 1e-9
        while seg + 1 < nseg and seg_ns[j, seg + 1] <= t_ns:
            seg += 1
        _measure(s, rigid, odometry, meas)  # the true state, which the trace and the metrics keep
        cm = meas  # what the controller sees
        if sensor:
            _sense(
                s,
                rigid,
                t_ns,
                white,
                walk,
                seg_sensor[j, seg],
                sensed[seg],
                mt,
                mt_st,
                cached,
                bias,
                last_out12,
                frozen,
                held,
                sensed_m,
            )
            cm = sensed_m
        # reference
        if pos_mode:
            q = 0
            for i in range(nwp):
                if wp[j, i, 0] <= t + 1e-12:
                    q = i
                else:
                    break
            spx, spy, spz, spyaw = wp[j, q, 1], wp[j, q, 2], wp[j, q, 3], wp[j, q, 4]
        # --- controller (FailsafeStep: the failsafe's check first, then its descent or the step) ---
        ra0 = 0.0  # the reference's altitude acceleration (the failsafe's descent has one)
        if failsafe and not fs_engaged:
            engage = False
            if least_known[seg] < fp[j, F_FS_MIN_EFF]:
                engage = True
            elif fp[j, F_FS_TILT] < 180.0:
                engage = _tilt_deg(cm[6], cm[7]) > fp[j, F_FS_TILT]
            if engage:
                fs_engaged, fs_t0, fs_z0, fs_yaw0 = True, t, cm[2], cm[8]
        if fs_engaged:  # Failsafe.reference: a trapezoidal descent from where it engaged
            rv0, rr0, ra0 = _descent(fs_z0, t - fs_t0, fp[j, F_FS_RATE], fp[j, F_FS_ACCEL], fp[j, F_FS_LAND])
            rv1, rv2, rv3 = 0.0, 0.0, fs_yaw0
            ref[0], ref[1], ref[2], ref[3], ref[4], ref[5] = np.nan, np.nan, rv0, rv1, rv2, rv3
        elif pos_mode:
            if not have_origin:
                origin[0], origin[1], origin[2] = cm[0], cm[1], cm[2]
                have_origin = True
            tx, ty, tz = origin[0] + spx, origin[1] + spy, origin[2] + spz
            ex, ey, ez = tx - cm[0], ty - cm[1], tz - cm[2]
            evx, evy, evz = 0.0 - cm[3], 0.0 - cm[4], 0.0 - cm[5]
            ki = fp[j, F_KI]
            if p_has_t and t > p_tlast and not saturated and ki > 0.0:
                dtp = t - p_tlast
                imax, iband = fp[j, F_IMAX], fp[j, F_IBAND]
                ee = (ex, ey, ez)
                for i in range(3):
                    if abs(ee[i]) <= iband:
                        v = integral[i] + ee[i] * dtp
                        v = v if not (-imax > v) else -imax
                        integral[i] = v if not (v > imax) else imax
            p_has_t = True
            p_tlast = t
            kp, kdp = fp[j, F_KP], fp[j, F_KDP]
            ax_ = kp * ex + kdp * evx + ki * integral[0] + 0.0
            ay_ = kp * ey + kdp * evy + ki * integral[1] + 0.0
            az_ = kp * ez + kdp * evz + ki * integral[2] + 0.0
            climb = fp[j, F_CLIMB]
            az_ = az_ if not (-climb > az_) else -climb
            az_ = az_ if not (az_ > climb) else climb
            fz = mass * (az_ + g)
            if fz < 0.1 * mass * g:
                fz = 0.1 * mass * g
            h_max = fz * fp[j, F_TANTILT]
            fx, fy = mass * ax_, mass * ay_
            hh = math.hypot(fx, fy)
            if hh > h_max:
                fx, fy = fx * h_max / hh, fy * h_max / hh
            cyr, syr = math.cos(spyaw), math.sin(spyaw)
            f_norm = math.sqrt(fx * fx + fy * fy + fz * fz)
            fxb, fyb = cyr * fx + syr * fy, -syr * fx + cyr * fy
            roll_d = math.asin(_clip1(-fyb / f_norm))
            pitch_d = math.atan2(fxb, fz)
            cr, sr, cpi, spi = math.cos(cm[6]), math.sin(cm[6]), math.cos(cm[7]), math.sin(cm[7])
            cyw, syw = math.cos(cm[8]), math.sin(cm[8])
            bz0, bz1, bz2 = cyw * spi * cr + syw * sr, syw * spi * cr - cyw * sr, cpi * cr
            pthrust = fx * bz0 + fy * bz1 + fz * bz2
            pthrust = pthrust if pthrust > 0.0 else 0.0  # Python's max(0.0, x)
            if ctrl == 1:  # the adaptive law keeps its own altitude channel
                rv0, rv1, rv2, rv3 = tz, roll_d, pitch_d, spyaw
                rr0 = 0.0
            else:
                rv0, rv1, rv2, rv3 = cm[2], roll_d, pitch_d, spyaw
                rr0 = cm[5]
            ref[0], ref[1], ref[2], ref[3], ref[4], ref[5] = tx, ty, tz, roll_d, pitch_d, spyaw
        else:
            rv0 = fp[j, F_ALT0] + fp[j, F_ALTRATE] * t
            rv1, rv2, rv3 = fp[j, F_ATT], fp[j, F_ATT + 1], fp[j, F_ATT + 2]
            rr0 = fp[j, F_ALTRATE]
            ref[0], ref[1], ref[2], ref[3], ref[4], ref[5] = np.nan, np.nan, rv0, rv1, rv2, rv3
        rv = (rv0, rv1, rv2, rv3)
        rr = (rr0, 0.0, 0.0, 0.0)
        x4 = (cm[2], cm[6], cm[7], cm[8])
        dx4 = (cm[5], cm[9], cm[10], cm[11])
        roll, pitch = cm[6], cm[7]
        droll, dpitch, dyaw = cm[9], cm[10], cm[11]
        if ctrl == 0:  # LyapunovController
            for i in range(4):
                ka, kb = fp[j, F_KA + i], fp[j, F_KB + i]
                z1 = rv[i] - x4[i]
                if i:
                    z1 = _wrap(z1)
                z2 = rr[i] + ka * z1 - dx4[i]
                vv[i] = (ra0 if i == 0 else 0.0) + (1.0 - ka * ka) * z1 + (ka + kb) * z2
            u[0] = mass / (math.cos(pitch) * math.cos(roll)) * (vv[0] + g)
            u[1] = ((jz - jy) * dpitch * dyaw + jx * vv[1]) / sx
            u[2] = ((jx - jz) * droll * dyaw + jy * vv[2]) / sy
            u[3] = ((jy - jx) * dpitch * droll + jz * vv[3]) / sz
        else:  # AdaptiveController
            if saturated and freeze:
                a_tlast = t
                a_has_t = True
            else:
                if a_has_t and t > a_tlast:
                    dta = t - a_tlast
                    amin, amax = fp[j, F_AMIN], fp[j, F_AMAX]
                    for i in range(4):
                        a = alpha[i] + dta * alpha_dot[i]
                        if not math.isnan(amin) and a < amin:
                            a = amin
                        if not math.isnan(amax) and a > amax:
                            a = amax
                        alpha[i] = a
                a_tlast = t
                a_has_t = True
            cc = math.cos(pitch) * math.cos(roll)
            gain = (cc / mass, sx / jx, sy / jy, sz / jz)
            drift = (
                -g,
                -dpitch * dyaw * (jz - jy) / jx,
                -droll * dyaw * (jx - jz) / jy,
                -dpitch * droll * (jy - jx) / jz,
            )
            for i in range(4):
                c1, c2 = fp[j, F_C1 + i], fp[j, F_C2 + i]
                y1 = x4[i] - rv[i]
                if i:
                    y1 = _wrap(y1)
                e_rate = dx4[i] - rr[i]
                y2 = e_rate + c1 * y1
                dbeta = -c1 * e_rate
                uc = (-c2 * y2 - y1 + dbeta + (ra0 if i == 0 else 0.0) - drift[i]) / gain[i]
                u[i] = alpha[i] * uc
                alpha_dot[i] = -fp[j, F_GAMMA + i] * gain[i] * uc * y2
        if pos_mode and ctrl == 0 and not fs_engaged:  # (the adaptive law's own altitude channel gives it)
            u[0] = pthrust
        # --- allocation (the segment's allocator) ---
        saturated = _allocate(
            u, seg_m[j, seg], GA, seg_flags[j, seg, 0], seg_flags[j, seg, 1], seg_known[j, seg], LO, HI, cmd, w
        )
        # --- the trace row's metrics (true state = the measurement: no sensor model here) ---
        for i in range(4):
            if i == 0:
                e[0] = ref[2] - meas[2]
            else:
                e[i] = DEG * _wrap(ref[2 + i] - meas[5 + i])
            if k == 0:
                e0[i] = e[i]
                omax[i] = -(1.0 if e[i] >= 0 else -1.0) * e[i]
            else:
                ov = -(1.0 if e0[i] >= 0 else -1.0) * e[i]
                if ov > omax[i]:
                    omax[i] = ov
            if math.isfinite(e[i]):
                rms_s[i] += e[i] * e[i]
                rms_n[i] += 1.0
                if fault_t == fault_t and t >= fault_t - 1e-12:
                    if math.isnan(peak[i]) or abs(e[i]) > peak[i]:
                        peak[i] = abs(e[i])
            if not abs(e[i]) < bands[i]:
                last_out[i] = t
        if pos_mode:
            dxp, dyp, dzp = meas[0] - ref[0], meas[1] - ref[1], meas[2] - ref[2]
            dist = math.sqrt(dxp * dxp + dyp * dyp + dzp * dzp)
            pos_final = dist
            if fault_t != fault_t or t >= fault_t - 1e-12:
                if math.isnan(pos_peak) or dist > pos_peak:
                    pos_peak = dist
            tilt = _tilt_deg(meas[6], meas[7])
            if math.isnan(tilt_peak) or tilt > tilt_peak:
                tilt_peak = tilt
        if record:
            for i in range(12):
                rec[j, k, i] = meas[i]
            for i in range(6):
                rec[j, k, 12 + i] = ref[i]
        # --- divergence: the plant's, then the controller's ---
        tot = 0.0
        for i in range(12):
            tot += s[i]
        if not math.isfinite(tot):
            reason = 1
        elif abs(s[6]) > att_limit or abs(s[7]) > att_limit:
            reason = 2
        elif pos_mode:
            bx_, by_, bz_ = (
                plant_origin[0] + spx - s[0],
                plant_origin[1] + spy - s[1],
                plant_origin[2] + spz - s[2],
            )
            if not math.sqrt(bx_ * bx_ + by_ * by_ + bz_ * bz_) <= box:
                reason = 3
        if reason == 0 and not math.isfinite(u[0] + u[1] + u[2] + u[3]):
            reason = 4
        if reason:
            break
        if k == steps:
            break
        # --- advance the plant one control period under the segment's fault ---
        if has_modes and seg != applied_seg:
            _modes_applied(seg_mode[j, seg], seg_mode[j, applied_seg], False, ovr, last_thrust)
        applied_seg = seg
        dyn = seg_dyn[j, seg]
        b = seg_b[j, seg]
        if has_ramps:  # FaultState.at: a ramp under way at the step's time
            for i in range(n):
                start, end, b0 = seg_ramp[j, seg, i, 0], seg_ramp[j, seg, i, 1], seg_ramp[j, seg, i, 2]
                if end >= 0.0 and t_ns < end:
                    x = (t_ns - start) / (end - start)  # (whole nanoseconds: exact as Python's ints)
                    x = x if x > 0.0 else 0.0  # max(0.0, x)
                    b_now[i] = b0 + (b[i] - b0) * x
                else:
                    b_now[i] = b[i]
            b = b_now
        cch = seg_c[j, seg]
        if limited:
            for i in range(n):
                c = cmd[i]
                if c < LO[i]:
                    c = LO[i]
                elif c > HI[i]:
                    c = HI[i]
                target[i] = c
        else:
            for i in range(n):
                target[i] = cmd[i]
        if qball:  # the mapper's step: PWM duties for the commands, at the measured voltage or V_nom
            _to_pwm(qp, cmd, measured_v if ip[j, I_COMP] else qp[F_VNOM], duty)
        elif not lagged:
            _applied(target, b, cch, U, GA, fbuf, tmpn, cu)
            if has_modes:
                _override(fbuf, ovr, k)
        for _ in range(substeps):
            if qball:  # the rotors follow the duties under the battery's true terminal voltage
                _rotors_advance(qp, duty, bat[1], h, q_thrust)
                _applied(q_thrust, b, cch, U, GA, fbuf, tmpn, cu)
                if has_modes:
                    _override(fbuf, ovr, k)
            elif lagged:
                for i in range(n):
                    x = target[i]
                    rotor_f[i] = x if TAU[i] == 0.0 else x + (rotor_f[i] - x) * decay[i]
                _applied(rotor_f, b, cch, U, GA, fbuf, tmpn, cu)
                if has_modes:
                    _override(fbuf, ovr, k)
            _rk4(s, fbuf, h, k1, k2, k3, k4, tmp, U, LT, lateral, dyn, KD, sx, sy, sz, g, rigid)
            if ground and s[2] < 0.0:
                s[2] = 0.0
                s[5] = s[5] if s[5] > 0.0 else 0.0
        if qball:  # Powertrain.end_step: the battery discharged by the current drawn, its voltage measured
            _battery_step(qp, bat, (k + 1) * dt_ns * 1e-9, _rotors_current(qp, q_thrust), dt_ns * 1e-9)
            measured_v = _battery_measure(qp, bat, q_mt, q_st, q_cached)
        for i in range(n):
            last_thrust[i] = fbuf[i]
    o = out[j]
    diverged = reason != 0
    o[O_DIVERGED] = 1.0 if diverged else 0.0
    o[O_REASON] = reason
    o[O_STEPS] = k
    o[O_FINAL_T] = t
    for i in range(4):
        o[O_FINAL_ERR + i] = e[i]
        o[O_RMS + i] = math.sqrt(rms_s[i] / rms_n[i]) if rms_n[i] > 0 and not diverged else np.nan
        o[O_PEAK + i] = peak[i]
        ov = omax[i] if omax[i] > 0.0 else 0.0
        o[O_OVERSHOOT + i] = np.nan if diverged else ov
        if not diverged and abs(e[i]) < bands[i]:
            o[O_SETTLE + i] = 0.0 if last_out[i] < 0.0 else last_out[i]
        else:
            o[O_SETTLE + i] = np.nan
        o[O_EST + i] = alpha[i] if ctrl == 1 else np.nan
    o[O_POS_FINAL] = pos_final
    o[O_POS_PEAK] = pos_peak
    o[O_TILT] = tilt_peak
    for i in range(12):
        o[O_STATE + i] = s[i]


@njit(cache=True, nogil=True)
def run_members(first, last, ip, fp, kd, unit, galloc, lat, lo, hi, tau, wp, seg_ns, seg_b, seg_c, seg_dyn, seg_m, seg_known, seg_flags, seg_mode, seg_ramp, seg_sensor, out, rec):  # noqa: E501  # fmt: skip
    """Members first .. last - 1. Without the GIL: batch/engine.py runs slices in threads, one per
    core (cheaper to compile than numba's parallel loops, and as fast here)."""
    for j in range(first, last):
        _run_member(
            j, ip, fp, kd, unit, galloc, lat, lo, hi, tau, wp, seg_ns, seg_b, seg_c, seg_dyn, seg_m, seg_known,
            seg_flags, seg_mode, seg_ramp, seg_sensor, out, rec,
        )  # fmt: skip
