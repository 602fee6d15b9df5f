"""The batch engine's vectorised lanes: 128 multirotors stepped side by side, four to a SIMD register.

batch/kernel.py runs one member's whole trial per call, in the single-trial engine's order of
operations, and agrees with it bit for bit; its cost is scalar: 24 libm sin/cos per RK4 step and a
branch per operation. Here the members of a block are lanes: every state variable, constant and
intermediate is a row of one block array, ``W[row * STRIDE + lane]``, and each stage of a step is
one loop over the lanes that LLVM vectorises (AVX2: 4 doubles). What that takes:

- sin and cos as polynomials (``sincos``: Cody-Waite reduction by pi/2, Taylor series to r^15 and
  r^16 on |r| <= pi/4, within 2.3e-16 of libm's), computed once per step for the measured attitude
  and shared by the controller and the first RK4 stage; the position loop's atan2, asin and acos
  likewise (``atan2``: atan of the nearest eighth plus a Taylor series to t^13 on |t| <= 1/16,
  within 2 units in the last place of libm's);
- nothing in a loop that can leave it: ``error_model="numpy"`` (a division by zero gives inf, not an
  exception), selects instead of branches, no libm call;
- reciprocals of the constant divisors (mass, inertia, scales, allocator columns), taken once per
  fault segment. No fastmath, not even ``contract``: with fused multiply-adds allowed, LLVM fused
  differently when it compiled than in the code numba loaded from its cache (results 1e-16 apart,
  so a study would not give the same numbers twice); strict IEEE arithmetic gives the same bits
  either way, at about the same speed;
- one block array with compile-time row offsets, so LLVM can prove rows apart without a runtime
  check per pair, and a row stride off multiples of 4 KiB, where rows alias in the cache
  (measured: 20 ns against 13 ns per model evaluation and lane);
- the four RK4 stages in one pass (``_steps``), the state and the stages' sum in registers: rows
  are stored between passes, and the fewer the passes, the fewer the stores.

So the lanes agree with the single-trial engine to rounding, not bit for bit: 4.5e-13 over every
shipped scenario they take, diverging ones included (the tests hold them to 1e-9). A trial that
tumbles amplifies a difference in the last bit, so that figure is what was measured, not a bound.
The odometry measurement's round trip (Euler angles to a quaternion and back, the velocity to the
body frame and back) is the identity wherever roll and pitch are canonical, but for the yaw, which
comes back wrapped into (-pi, pi]; the lanes take it as that, and its arithmetic in the one-by-one
loop differs from it by rounding.

What is rare stays scalar, lane by lane, in batch_kernel's own functions: a roll or pitch outside
the canonical ranges (the measurement's quaternion round trip, exact or odometry; a yaw outside
them comes back wrapped, as from the round trip, in lanes) and an allocation
where no collective shift fits the roll/pitch part (the allocator's bisection), or, with yaw kept
and the roll/pitch part needing a shift, where no yaw moment fits either. Saturation otherwise runs
in lanes: the shift, the largest fitting yaw fraction (the bisection's to its last halving), and
the zero yaw moment given up before thrust (_given_up_yaw: a rectangle's corner, in closed form,
where the rotors' strips in (yaw moment, shift) come in two parallel pairs, a symmetric
quadrotor's; elsewhere _vertices: the allocator's vertex search, lanes innermost).

Four to eight rotors: the rotor count is a compile-time constant (the ``rotors`` tuple's length,
see rotor_row), so each count a batch has compiles its own lanes, and a quadrotor's run as they did.

What runs in lanes (batch/engine.py forms the blocks; the other members run in batch_kernel): up to
eight rotors without lateral force, the exact and the odometry measurement, the attitude/altitude
reference and the position loop (waypoints, PID with its integral held while saturated, tilt and
climb limits), the Lyapunov and adaptive laws, the three models, rotor limits and lag, and fault
timelines of losses, failures, channel losses and mass/inertia changes, annunciated or not, and
the spin recovery (its engagement and step the one-by-one loop's, lane by lane, in place of the
law and the allocation once engaged: _engage, _recover); no stuck or floating rotors, no recorded
trace. The flight vehicle's passes (position loop, lag) run
only in blocks that need them, and come last in the block array: the thesis vehicles' lanes run as
they did.
"""

import math

import numpy as np
from numba import njit

from ..core.control.allocation import FEAS, allocate
from ..core.control.recovery import engagement, spin_step
from ..core.sim import metrics
from ..core.sim.metrics import COUNT, FINAL, FIRST, LAST_OUT, OVER, PEAK, POS_FINAL, POS_PEAK, SQUARES, TILT_PEAK
from ..core.vehicle.geometry import virtual
from ..core.vehicle.state import measure, measure_odometry
from . import compile  # noqa: F401 - before any function here is compiled: the cache folder, the step functions
from . import layout as K

LANES = 128
STRIDE = LANES + 24  # rows do not meet at multiples of 4 KiB

# Rows of the block array (first row, and how many after it); LAYOUT lists them, and a test holds
# them apart. R_: computed each step; P_: a member's constants; G_: its fault segment's; A_: the
# adaptive law's state; M_: the metrics accumulated.
R_S, R_REDO, R_MEAS = 0, 12, 36  # plant state, lanes an RK4 step takes again (_steps), measurement
R_TRIG, R_CTRIG = 48, 54  # sin, cos of the state's roll, pitch, yaw (6); cos of the measured roll, pitch (2)
R_U, R_CMD, R_WRENCH, R_FLAG = 56, 60, 64, 68  # virtual controls, rotor commands, produced wrench; lane flag
P_MASS, P_G, P_JX, P_JY, P_JZ, P_SX, P_SY, P_SZ = range(69, 77)  # the controller's vehicle (fp's order)
P_INV_S = 77  # 1 / s_x, s_y, s_z
P_KA, P_KB, P_C1, P_C2, P_GAMMA, P_AMIN, P_AMAX, P_FREEZE = 80, 84, 88, 92, 96, 100, 101, 102
P_ALT0, P_ALTRATE, P_ATT = 103, 104, 105  # the attitude/altitude reference
P_FAULT_T, P_BAND, P_ATT_LIMIT = 108, 109, 113  # first fault time, 5% bands, divergence limit
P_LO, P_HI, P_LIMITED, P_GROUND = 114, 118, 122, 123  # rotor limits
P_UNIT, P_GA, P_KD = 124, 140, 156  # B_u [4 x n], B_u^+ [n x 4]: a row per axis of rotors 1-4; drag (6)
G_DYN, G_INV, G_B, G_C, G_CPLAIN = 162, 169, 173, 177, 181  # Dynamics (7), 1/m 1/J (4), b, c, c all 1
G_M, G_INV_D, G_INV_M3, G_KNOWN, G_YAW, G_PLAIN = 182, 198, 202, 206, 210, 211  # the allocator as left
A_ALPHA, A_DOT, A_SAT = 212, 216, 220  # estimates, their rates, the last allocation saturated
M_E, M_E0, M_OMAX, M_RMS_S, M_PEAK, M_LAST_OUT = 221, 225, 229, 233, 241, 245  # 4 each (237 .. 240 unused)
# The position loop's, the lag's and the odometry's rows come last, so that the rows the RK4 stages
# touch keep offsets none of which is a multiple of 64 rows (4 KiB at this stride) from another's:
# where they were, the stages ran 14% slower (4 KiB aliasing between their loads and stores).
R_REF, R_ALT_RATE, R_PTHRUST = 249, 255, 256  # tracked x, y, z, roll, pitch, yaw; altitude rate; loop thrust
R_STRIG, R_ROTOR, R_WP = 257, 261, 265  # sin of the measured roll, pitch, yaw and cos yaw; lagged thrust;
# the waypoint (x, y, z, yaw, cos yaw, sin yaw)
P_POS, P_ORIGIN, P_BOX, P_ODOM = 271, 278, 281, 282  # position gains (kp kd ki i_max i_band tan_tilt climb), start
P_DECAY, P_TAU0 = 283, 287  # a lagged rotor's exp(-h / tau) per physics step; whether it has no lag
A_INT, M_POS = 291, 294  # the position integral; final and peak position error, peak tilt
G_RAMP = 297  # the segment's degradation ramps: start ns (4), end ns (4, -1: none), from (4), to (4)
G_PAIR, G_SLOPE, G_SIDE = 313, 314, 316  # the allocator's strips in two parallel pairs; their slopes; rotor's pair
# Rotors 5 to 8 (a hexa- or octorotor): each per-rotor group's rows for them lie SHIFT rows after its
# rows for rotors 1-4, past all of the above, so that a quadrotor's rows keep the offsets its passes
# were measured at. The 16-row groups are 4 of 4 rows (P_UNIT by axis, P_GA and G_M by column,
# G_RAMP by field). R_X, R_VTX: _vertices' work (base + rp per rotor; the vertex c, k, found, done).
SHIFT = 264
R_X, R_VTX = 320, 588
ROTOR_GROUPS = {
    "R_CMD": (R_CMD, 4), "P_LO": (P_LO, 4), "P_HI": (P_HI, 4), "P_UNIT": (P_UNIT, 16), "P_GA": (P_GA, 16),
    "G_B": (G_B, 4), "G_M": (G_M, 16), "G_INV_D": (G_INV_D, 4), "G_INV_M3": (G_INV_M3, 4), "G_KNOWN": (G_KNOWN, 4),
    "R_ROTOR": (R_ROTOR, 4), "P_DECAY": (P_DECAY, 4), "P_TAU0": (P_TAU0, 4), "G_RAMP": (G_RAMP, 16), "R_X": (R_X, 4),
}  # fmt: skip
NR = 592
MAX_ROTORS = 8
LAYOUT = {
    "R_S": (R_S, 12), "R_REDO": (R_REDO, 1), "R_MEAS": (R_MEAS, 12),
    "R_TRIG": (R_TRIG, 6), "R_CTRIG": (R_CTRIG, 2), "R_STRIG": (R_STRIG, 4), "R_U": (R_U, 4), "R_CMD": (R_CMD, 4),
    "R_WRENCH": (R_WRENCH, 4), "R_FLAG": (R_FLAG, 1), "R_REF": (R_REF, 6), "R_ALT_RATE": (R_ALT_RATE, 1),
    "R_PTHRUST": (R_PTHRUST, 1), "R_ROTOR": (R_ROTOR, 4), "R_WP": (R_WP, 6),
    "P_VEHICLE": (P_MASS, 8), "P_INV_S": (P_INV_S, 3),
    "P_KA": (P_KA, 4), "P_KB": (P_KB, 4), "P_C1": (P_C1, 4), "P_C2": (P_C2, 4), "P_GAMMA": (P_GAMMA, 4),
    "P_AMIN": (P_AMIN, 1), "P_AMAX": (P_AMAX, 1), "P_FREEZE": (P_FREEZE, 1), "P_ALT0": (P_ALT0, 1),
    "P_ALTRATE": (P_ALTRATE, 1), "P_ATT": (P_ATT, 3), "P_FAULT_T": (P_FAULT_T, 1), "P_BAND": (P_BAND, 4),
    "P_ATT_LIMIT": (P_ATT_LIMIT, 1), "P_LO": (P_LO, 4), "P_HI": (P_HI, 4), "P_LIMITED": (P_LIMITED, 1),
    "P_GROUND": (P_GROUND, 1), "P_UNIT": (P_UNIT, 16), "P_GA": (P_GA, 16), "P_KD": (P_KD, 6),
    "P_POS": (P_POS, 7), "P_ORIGIN": (P_ORIGIN, 3), "P_BOX": (P_BOX, 1), "P_ODOM": (P_ODOM, 1),
    "P_DECAY": (P_DECAY, 4), "P_TAU0": (P_TAU0, 4),
    "G_DYN": (G_DYN, 7), "G_INV": (G_INV, 4), "G_B": (G_B, 4), "G_C": (G_C, 4), "G_CPLAIN": (G_CPLAIN, 1),
    "G_M": (G_M, 16), "G_INV_D": (G_INV_D, 4), "G_INV_M3": (G_INV_M3, 4), "G_KNOWN": (G_KNOWN, 4),
    "G_YAW": (G_YAW, 1), "G_PLAIN": (G_PLAIN, 1), "A_ALPHA": (A_ALPHA, 4), "A_DOT": (A_DOT, 4),
    "A_SAT": (A_SAT, 1), "A_INT": (A_INT, 3), "M_E": (M_E, 4), "M_E0": (M_E0, 4), "M_OMAX": (M_OMAX, 4),
    "M_RMS_S": (M_RMS_S, 4), "M_PEAK": (M_PEAK, 4), "M_LAST_OUT": (M_LAST_OUT, 4),
    "M_POS": (M_POS, 3), "G_RAMP": (G_RAMP, 16),
    "G_PAIR": (G_PAIR, 1), "G_SLOPE": (G_SLOPE, 2), "G_SIDE": (G_SIDE, 4),
    "R_X": (R_X, 4), "R_VTX": (R_VTX, 4),
}  # fmt: skip
LAYOUT.update({f"{name}_X": (row + SHIFT, width) for name, (row, width) in ROTOR_GROUPS.items()})

PI = math.pi
TWO_PI = 2.0 * math.pi
INV_TWO_PI = 1.0 / TWO_PI
HALF_PI = 0.5 * math.pi
QUARTER_PI = 0.25 * math.pi
INV_HALF_PI = 2.0 / math.pi
DEG = 180.0 / math.pi
EPS = 1e-12
INF = math.inf
NEVER = np.iinfo(np.int64).max


# The rotor count is the length of the ``rotors`` tuple the passes take (0 .. n-1): a compile-time
# constant, so each loop over the rotors unrolls inside the loop over the lanes, which LLVM then
# vectorises, and only the counts a batch has are compiled. Each such loop is two, rotors 1-4 at
# row offsets o = i and 5-8 at o = SHIFT + i - 4 (rotor_row): loops that short LLVM unrolls (one
# loop of 6 it left scalar), and the rows are affine in o, with no select for LLVM to fold. The
# per-rotor functions below name a rotor by that offset: "rotor o".
@njit(cache=True)
def rotor_row(i):
    """Rotor i's row offset in any group of one row per rotor."""
    return i if i < 4 else SHIFT + i - 4


@njit(cache=True, inline="always", error_model="numpy")
def _col_times(W, j, row, a0, a1, a2, a3):
    """Lane j's row of a 4-column matrix stored by columns (rows row, row + 4, row + 8, row + 12)
    times (a0, a1, a2, a3), summed from 0.0 in column order as Geometry and Allocator do."""
    acc = 0.0 + W[row * STRIDE + j] * a0 + W[(row + 4) * STRIDE + j] * a1
    return acc + W[(row + 8) * STRIDE + j] * a2 + W[(row + 12) * STRIDE + j] * a3


def _pi_parts():
    """pi/2 as hi + lo, hi with 26 significant bits (k * hi is exact for |k| < 2**26: the sine's
    reduction); and what the doubles pi and pi/2 lack of their values (the arctangent's
    reflections). From 60 digits of pi."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 60
        pi = Decimal("3.14159265358979323846264338327950288419716939937510582097494")
        bits = np.array([math.pi / 2]).view(np.uint64)[0] & np.uint64(0xFFFFFFFFF8000000)
        hi = float(np.array([bits], np.uint64).view(np.float64)[0])
        return hi, float(pi / 2 - Decimal(hi)), float(pi - Decimal(PI)), float(pi / 2 - Decimal(HALF_PI))


HALF_PI_HI, HALF_PI_LO, PI_REST, HALF_PI_REST = _pi_parts()
# Taylor coefficients: |r| <= pi/4 leaves a remainder below 5e-17 (sin, to r^15) and 2e-18 (cos, to r^16)
S1, S2, S3, S4, S5, S6, S7 = ((-1.0) ** n / math.factorial(2 * n + 1) for n in range(1, 8))
C1, C2, C3, C4, C5, C6, C7, C8 = ((-1.0) ** n / math.factorial(2 * n) for n in range(1, 9))
# arctangent: atan(k/8) for the nearest k = 0 .. 8 plus the Taylor series of the rest, whose
# argument |t| <= 1/16 leaves a remainder below 1e-18 relative after t^13
A1, A2, A3, A4, A5, A6 = ((-1.0) ** n / (2 * n + 1) for n in range(1, 7))
T1, T2, T3, T4, T5, T6, T7, T8 = (math.atan(k / 8.0) for k in range(1, 9))


@njit(cache=True, inline="always", error_model="numpy")
def sincos(x):
    """(sin x, cos x) without libm, branch-free (selects), for SIMD lanes."""
    k = np.floor(x * INV_HALF_PI + 0.5)
    r = (x - k * HALF_PI_HI) - k * HALF_PI_LO
    z = r * r
    sp = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * S7))))))
    cp = 1.0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * (C7 + z * C8)))))))
    q = k - 4.0 * np.floor(k * 0.25)  # the quadrant, 0 .. 3, kept in floats (AVX2 has no double -> int64)
    odd = (q == 1.0) | (q == 3.0)
    s = cp if odd else sp
    c = sp if odd else cp
    s = -s if q >= 2.0 else s
    c = -c if (q == 1.0) | (q == 2.0) else c
    return s, c


@njit(cache=True, inline="always", error_model="numpy")
def sincos_small(x):
    """sincos for |x| < pi/4, where its reduction does nothing (k = 0): the same bits, without it."""
    z = x * x
    s = x + x * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * S7))))))
    c = 1.0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * (C7 + z * C8)))))))
    return s, c


@njit(cache=True, inline="always", error_model="numpy")
def _atan01(r):
    """atan r for 0 <= r <= 1: atan(k/8) + atan((r - k/8) / (1 + r k/8)), k the nearest eighth."""
    k = np.floor(8.0 * r + 0.5)
    c = 0.125 * k
    t = (r - c) / (1.0 + r * c)
    z = t * t
    p = t + t * z * (A1 + z * (A2 + z * (A3 + z * (A4 + z * (A5 + z * A6)))))
    a = 0.0
    a = T1 if k == 1.0 else a
    a = T2 if k == 2.0 else a
    a = T3 if k == 3.0 else a
    a = T4 if k == 4.0 else a
    a = T5 if k == 5.0 else a
    a = T6 if k == 6.0 else a
    a = T7 if k == 7.0 else a
    a = T8 if k == 8.0 else a
    return a + p


@njit(cache=True, inline="always", error_model="numpy")
def atan2(y, x):
    """math.atan2 without libm, branch-free (within 2 units in the last place of it): the smaller
    of |x|, |y| over the larger, reflected into its octant."""
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    r = (ax if swap else ay) / (ay if swap else ax)
    r = 0.0 if (ax == 0.0) & (ay == 0.0) else r
    a = _atan01(r)
    a = (HALF_PI - a) + HALF_PI_REST if swap else a
    a = (PI - a) + PI_REST if x < 0.0 else a
    return math.copysign(a, y)


@njit(cache=True, inline="always", error_model="numpy")
def asin(s):
    """math.asin for |s| <= 1, as atan2(s, sqrt(1 - s^2)) with 1 - s^2 = (1 - s)(1 + s) (exact
    near |s| = 1, where the square loses the difference)."""
    return atan2(s, math.sqrt((1.0 - s) * (1.0 + s)))


@njit(cache=True, inline="always", error_model="numpy")
def acos(c):
    """math.acos for |c| <= 1, as atan2(sqrt(1 - c^2), c)."""
    return atan2(math.sqrt((1.0 - c) * (1.0 + c)), c)


@njit(cache=True)
def _small(W, src):
    """Whether every lane's roll, pitch and yaw in rows src+6 .. src+8 lie within pi/4 (sincos_small
    serves them all)."""
    for i in range(6, 9):
        for j in range(LANES):
            if not abs(W[(src + i) * STRIDE + j]) < QUARTER_PI:
                return False
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _wrap(a):
    """wrap_angle: a when it lies in (-pi, pi], else the same angle there."""
    w = a + PI
    w = w - TWO_PI * np.floor(w * INV_TWO_PI)
    w = w + TWO_PI if w <= 0.0 else w
    return a if (-PI < a) & (a <= PI) else w - PI


@njit(cache=True, inline="always", error_model="numpy")
def _clip1(s):
    # Python's max(-1.0, min(1.0, s))
    m = s if s < 1.0 else 1.0
    return m if m > -1.0 else -1.0


@njit(cache=True, inline="always", error_model="numpy")
def _finite(x):
    return x - x == 0.0


@njit(cache=True, error_model="numpy")
def _measure(W, rigid, small):
    """The measurement where roll and pitch are canonical; flags the lanes where they are not. Exact
    or odometry alike: the odometry's round trip (Euler angles to a quaternion and back, the
    velocity to the body frame and back) is the identity there but for the yaw, which comes back
    within (-pi, pi] (a spinning vehicle's winds on), and the one-by-one loop's arithmetic of it
    differs from that by rounding (the batch tests hold the two to 1e-9)."""
    for j in range(LANES):
        roll, pitch, yaw = W[(R_S + 6) * STRIDE + j], W[(R_S + 7) * STRIDE + j], W[(R_S + 8) * STRIDE + j]
        for i in range(8):
            W[(R_MEAS + i) * STRIDE + j] = W[(R_S + i) * STRIDE + j]
        W[(R_MEAS + 8) * STRIDE + j] = _wrap(yaw)
        w1, w2, w3 = W[(R_S + 9) * STRIDE + j], W[(R_S + 10) * STRIDE + j], W[(R_S + 11) * STRIDE + j]
        # the attitude's sines and cosines, for the controller and the step's first RK4 stage
        if small:
            sf, cf = sincos_small(roll)
            st, ct = sincos_small(pitch)
            sp, cp = sincos_small(yaw)
        else:
            sf, cf = sincos(roll)
            st, ct = sincos(pitch)
            sp, cp = sincos(yaw)
        W[R_TRIG * STRIDE + j], W[(R_TRIG + 1) * STRIDE + j] = sf, cf
        W[(R_TRIG + 2) * STRIDE + j], W[(R_TRIG + 3) * STRIDE + j] = st, ct
        W[(R_TRIG + 4) * STRIDE + j], W[(R_TRIG + 5) * STRIDE + j] = sp, cp
        W[R_CTRIG * STRIDE + j], W[(R_CTRIG + 1) * STRIDE + j] = cf, ct  # the measured attitude's (the state's)
        W[R_STRIG * STRIDE + j], W[(R_STRIG + 1) * STRIDE + j] = sf, st  # (the position loop's)
        W[(R_STRIG + 2) * STRIDE + j], W[(R_STRIG + 3) * STRIDE + j] = sp, cp
        if rigid:  # frames.euler_rates_from_body_rates
            tt = st / ct
            w1, w2, w3 = w1 + sf * tt * w2 + cf * tt * w3, cf * w2 - sf * w3, (sf * w2 + cf * w3) / ct
        W[(R_MEAS + 9) * STRIDE + j] = w1
        W[(R_MEAS + 10) * STRIDE + j] = w2
        W[(R_MEAS + 11) * STRIDE + j] = w3
        canonical = (abs(pitch) <= HALF_PI) & (-PI < roll) & (roll <= PI)
        W[R_FLAG * STRIDE + j] = 0.0 if canonical else 1.0


@njit(cache=True)
def _measure_scalar(W, alive, rigid, s):
    """The measurement of the lanes the vectorised pass flagged (an attitude outside the canonical
    ranges): the single-trial engine's own (core/vehicle/state.py)."""
    for j in range(LANES):
        if alive[j] and W[R_FLAG * STRIDE + j] != 0.0:
            for i in range(12):
                s[i] = W[(R_S + i) * STRIDE + j]
            m = measure_odometry(s, rigid) if W[P_ODOM * STRIDE + j] != 0.0 else measure(s, rigid)
            for i in range(12):
                W[(R_MEAS + i) * STRIDE + j] = m[i]
            W[R_CTRIG * STRIDE + j], W[(R_CTRIG + 1) * STRIDE + j] = math.cos(m[6]), math.cos(m[7])
            W[R_STRIG * STRIDE + j], W[(R_STRIG + 1) * STRIDE + j] = math.sin(m[6]), math.sin(m[7])
            W[(R_STRIG + 2) * STRIDE + j], W[(R_STRIG + 3) * STRIDE + j] = math.sin(m[8]), math.cos(m[8])


@njit(cache=True, error_model="numpy")
def _reference(W, t):
    """The attitude/altitude reference (references.py): the tracked altitude at t (its rate, the
    attitude and no x, y are the block's from the start)."""
    for j in range(LANES):
        W[(R_REF + 2) * STRIDE + j] = W[P_ALT0 * STRIDE + j] + W[P_ALTRATE * STRIDE + j] * t


@njit(cache=True, inline="always", error_model="numpy")
def _integrated(v, e, dt, imax, iband, on):
    """The position loop's integral of an axis: v + e dt within +-i_max, where |e| <= i_band."""
    x = v + e * dt
    x = -imax if -imax > x else x
    x = imax if x > imax else x
    return x if on & (abs(e) <= iband) else v


@njit(cache=True, error_model="numpy")
def _position(W, dt, update):
    """PositionController (controllers/position.py): the waypoint relative to where the trial
    started, a PID on the position error (the integral held while the last allocation saturated),
    the force it asks for within the tilt and climb limits, and from it the attitude reference and
    the collective thrust."""
    for j in range(LANES):
        tx = W[P_ORIGIN * STRIDE + j] + W[R_WP * STRIDE + j]
        ty = W[(P_ORIGIN + 1) * STRIDE + j] + W[(R_WP + 1) * STRIDE + j]
        tz = W[(P_ORIGIN + 2) * STRIDE + j] + W[(R_WP + 2) * STRIDE + j]
        ex, ey, ez = tx - W[R_MEAS * STRIDE + j], ty - W[(R_MEAS + 1) * STRIDE + j], tz - W[(R_MEAS + 2) * STRIDE + j]
        evx, evy = 0.0 - W[(R_MEAS + 3) * STRIDE + j], 0.0 - W[(R_MEAS + 4) * STRIDE + j]
        evz = 0.0 - W[(R_MEAS + 5) * STRIDE + j]
        kp, kdp, ki = W[P_POS * STRIDE + j], W[(P_POS + 1) * STRIDE + j], W[(P_POS + 2) * STRIDE + j]
        imax, iband = W[(P_POS + 3) * STRIDE + j], W[(P_POS + 4) * STRIDE + j]
        on = update & (W[A_SAT * STRIDE + j] == 0.0) & (ki > 0.0)
        i0 = _integrated(W[A_INT * STRIDE + j], ex, dt, imax, iband, on)
        i1 = _integrated(W[(A_INT + 1) * STRIDE + j], ey, dt, imax, iband, on)
        i2 = _integrated(W[(A_INT + 2) * STRIDE + j], ez, dt, imax, iband, on)
        W[A_INT * STRIDE + j], W[(A_INT + 1) * STRIDE + j], W[(A_INT + 2) * STRIDE + j] = i0, i1, i2
        ax = kp * ex + kdp * evx + ki * i0 + 0.0
        ay = kp * ey + kdp * evy + ki * i1 + 0.0
        az = kp * ez + kdp * evz + ki * i2 + 0.0
        climb = W[(P_POS + 6) * STRIDE + j]
        az = -climb if -climb > az else az
        az = climb if az > climb else az
        mass, g = W[P_MASS * STRIDE + j], W[P_G * STRIDE + j]
        fz = mass * (az + g)
        least = 0.1 * mass * g
        fz = least if fz < least else fz
        h_max = fz * W[(P_POS + 5) * STRIDE + j]
        fx, fy = mass * ax, mass * ay
        hh = math.sqrt(fx * fx + fy * fy)  # (math.hypot there: the same to rounding)
        over = hh > h_max
        fx, fy = (fx * h_max / hh if over else fx), (fy * h_max / hh if over else fy)
        sr, cr = W[R_STRIG * STRIDE + j], W[R_CTRIG * STRIDE + j]
        spi, cpi = W[(R_STRIG + 1) * STRIDE + j], W[(R_CTRIG + 1) * STRIDE + j]
        syw, cyw = W[(R_STRIG + 2) * STRIDE + j], W[(R_STRIG + 3) * STRIDE + j]
        f_norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        fxb, fyb = cyw * fx + syw * fy, -syw * fx + cyw * fy  # the measured heading's tilt
        thrust = fx * (cyw * spi * cr + syw * sr) + fy * (syw * spi * cr - cyw * sr) + fz * (cpi * cr)
        W[R_PTHRUST * STRIDE + j] = thrust if thrust > 0.0 else 0.0
        W[R_REF * STRIDE + j], W[(R_REF + 1) * STRIDE + j], W[(R_REF + 2) * STRIDE + j] = tx, ty, tz
        W[(R_REF + 3) * STRIDE + j] = asin(_clip1(-fyb / f_norm))
        W[(R_REF + 4) * STRIDE + j] = atan2(fxb, fz)
        W[(R_REF + 5) * STRIDE + j] = W[(R_WP + 3) * STRIDE + j]
        W[R_ALT_RATE * STRIDE + j] = 0.0  # (the adaptive law's altitude channel tracks z_ref at rest)


@njit(cache=True, inline="always", error_model="numpy")
def _backstep(W, j, i, z1, ref_rate, rate):
    """Channel i's virtual control (LyapunovController): z2 = dr + ka z1 - dx, v = (1 - ka^2) z1
    + (ka + kb) z2."""
    ka, kb = W[(P_KA + i) * STRIDE + j], W[(P_KB + i) * STRIDE + j]
    z2 = ref_rate + ka * z1 - rate
    return 0.0 + (1.0 - ka * ka) * z1 + (ka + kb) * z2


@njit(cache=True, error_model="numpy")
def _lyapunov(W, pos):
    """LyapunovController (Eq. 3-13 .. 3-24) on the tracked reference; under the position loop
    (``pos``) the collective thrust is the loop's."""
    for j in range(LANES):
        roll, pitch = W[(R_MEAS + 6) * STRIDE + j], W[(R_MEAS + 7) * STRIDE + j]
        droll, dpitch, dyaw = W[(R_MEAS + 9) * STRIDE + j], W[(R_MEAS + 10) * STRIDE + j], W[(R_MEAS + 11) * STRIDE + j]
        # each channel's tracking error is also the metrics' (altitude m, angles deg)
        z1 = W[(R_REF + 2) * STRIDE + j] - W[(R_MEAS + 2) * STRIDE + j]
        W[M_E * STRIDE + j] = z1
        v0 = _backstep(W, j, 0, z1, W[R_ALT_RATE * STRIDE + j], W[(R_MEAS + 5) * STRIDE + j])
        z1 = _wrap(W[(R_REF + 3) * STRIDE + j] - roll)
        W[(M_E + 1) * STRIDE + j] = DEG * z1
        v1 = _backstep(W, j, 1, z1, 0.0, droll)
        z1 = _wrap(W[(R_REF + 4) * STRIDE + j] - pitch)
        W[(M_E + 2) * STRIDE + j] = DEG * z1
        v2 = _backstep(W, j, 2, z1, 0.0, dpitch)
        z1 = _wrap(W[(R_REF + 5) * STRIDE + j] - W[(R_MEAS + 8) * STRIDE + j])
        W[(M_E + 3) * STRIDE + j] = DEG * z1
        v3 = _backstep(W, j, 3, z1, 0.0, dyaw)
        jx, jy, jz = W[P_JX * STRIDE + j], W[P_JY * STRIDE + j], W[P_JZ * STRIDE + j]
        cr, cp = W[R_CTRIG * STRIDE + j], W[(R_CTRIG + 1) * STRIDE + j]
        u0 = W[P_MASS * STRIDE + j] / (cp * cr) * (v0 + W[P_G * STRIDE + j])
        W[R_U * STRIDE + j] = W[R_PTHRUST * STRIDE + j] if pos else u0
        W[(R_U + 1) * STRIDE + j] = ((jz - jy) * dpitch * dyaw + jx * v1) * W[P_INV_S * STRIDE + j]
        W[(R_U + 2) * STRIDE + j] = ((jx - jz) * droll * dyaw + jy * v2) * W[(P_INV_S + 1) * STRIDE + j]
        W[(R_U + 3) * STRIDE + j] = ((jy - jx) * dpitch * droll + jz * v3) * W[(P_INV_S + 2) * STRIDE + j]


@njit(cache=True, error_model="numpy")
def _adaptive(W, dt, update):
    """AdaptiveController (Ch. 5) on the tracked reference: the estimates step by the last rates
    (unless frozen while the allocation saturated), then the control and the new rates."""
    for j in range(LANES):
        roll, pitch = W[(R_MEAS + 6) * STRIDE + j], W[(R_MEAS + 7) * STRIDE + j]
        droll, dpitch, dyaw = W[(R_MEAS + 9) * STRIDE + j], W[(R_MEAS + 10) * STRIDE + j], W[(R_MEAS + 11) * STRIDE + j]
        frozen = (W[A_SAT * STRIDE + j] != 0.0) & (W[P_FREEZE * STRIDE + j] != 0.0)
        step = update & (not frozen)
        amin, amax = W[P_AMIN * STRIDE + j], W[P_AMAX * STRIDE + j]
        for i in range(4):
            a = W[(A_ALPHA + i) * STRIDE + j] + dt * W[(A_DOT + i) * STRIDE + j]
            a = amin if a < amin else a  # a NaN bound (none) compares false
            a = amax if a > amax else a
            W[(A_ALPHA + i) * STRIDE + j] = a if step else W[(A_ALPHA + i) * STRIDE + j]
        mass, g = W[P_MASS * STRIDE + j], W[P_G * STRIDE + j]
        jx, jy, jz = W[P_JX * STRIDE + j], W[P_JY * STRIDE + j], W[P_JZ * STRIDE + j]
        cr, cp = W[R_CTRIG * STRIDE + j], W[(R_CTRIG + 1) * STRIDE + j]
        for i in range(4):
            if i == 0:
                gain, drift = cp * cr / mass, -g
                y1 = W[(R_MEAS + 2) * STRIDE + j] - W[(R_REF + 2) * STRIDE + j]
                e_rate = W[(R_MEAS + 5) * STRIDE + j] - W[R_ALT_RATE * STRIDE + j]
            elif i == 1:
                gain, drift = W[P_SX * STRIDE + j] / jx, -dpitch * dyaw * (jz - jy) / jx
                y1 = _wrap(roll - W[(R_REF + 3) * STRIDE + j])
                e_rate = droll - 0.0
            elif i == 2:
                gain, drift = W[P_SY * STRIDE + j] / jy, -droll * dyaw * (jx - jz) / jy
                y1 = _wrap(pitch - W[(R_REF + 4) * STRIDE + j])
                e_rate = dpitch - 0.0
            else:
                gain, drift = W[P_SZ * STRIDE + j] / jz, -dpitch * droll * (jy - jx) / jz
                y1 = _wrap(W[(R_MEAS + 8) * STRIDE + j] - W[(R_REF + 5) * STRIDE + j])
                e_rate = dyaw - 0.0
            c1 = W[(P_C1 + i) * STRIDE + j]
            y2 = e_rate + c1 * y1
            dbeta = -c1 * e_rate
            uc = (-W[(P_C2 + i) * STRIDE + j] * y2 - y1 + dbeta + 0.0 - drift) / gain
            W[(R_U + i) * STRIDE + j] = W[(A_ALPHA + i) * STRIDE + j] * uc
            W[(A_DOT + i) * STRIDE + j] = -W[(P_GAMMA + i) * STRIDE + j] * gain * uc * y2


@njit(cache=True, inline="always", error_model="numpy")
def _row_times(W, j, row, a0, a1, a2, a3):
    """Lane j's row of a 4-column matrix in the block (rows row .. row+3 hold its columns) times
    (a0, a1, a2, a3), summed from 0.0 in column order as Geometry and Allocator do."""
    acc = 0.0 + W[row * STRIDE + j] * a0 + W[(row + 1) * STRIDE + j] * a1
    return acc + W[(row + 2) * STRIDE + j] * a2 + W[(row + 3) * STRIDE + j] * a3


@njit(cache=True, inline="always", error_model="numpy")
def _controls(W, j):
    """Lane j's virtual controls (thrust, roll, pitch, yaw)."""
    return W[R_U * STRIDE + j], W[(R_U + 1) * STRIDE + j], W[(R_U + 2) * STRIDE + j], W[(R_U + 3) * STRIDE + j]


@njit(cache=True, inline="always", error_model="numpy")
def _base_rp(W, j, o, u0, u1, u2):
    """Rotor o's collective and roll/pitch parts of the allocation (Allocator: base + 1.0 * rp)."""
    m = G_M + o  # (by columns: collective, roll, pitch, yaw 4 rows apart)
    return (0.0 + W[m * STRIDE + j] * u0) + 1.0 * (0.0 + W[(m + 4) * STRIDE + j] * u1 + W[(m + 8) * STRIDE + j] * u2)


@njit(cache=True, inline="always", error_model="numpy")
def _shifted_and_yaw(W, j, o, u0, u1, u2, u3, k, yaw):
    """Rotor o's roll/pitch part shifted by k along the collective direction, and its yaw part."""
    f = _base_rp(W, j, o, u0, u1, u2) + k * (0.0 + W[(G_M + o) * STRIDE + j] * 1.0)
    return f, (0.0 + W[(G_M + 12 + o) * STRIDE + j] * u3 if yaw else 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def _shift_bounds(W, j, o, u0, u1, u2, ok, unshifted, kmin, kmax):
    """Rotor o's part of the shift interval of base + rp along d (Allocator._shift_interval)."""
    d = 0.0 + W[(G_M + o) * STRIDE + j] * 1.0
    x = _base_rp(W, j, o, u0, u1, u2)
    lo, hi = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
    flat = abs(d) < EPS
    inside = (lo - EPS <= x) & (x <= hi + EPS)
    inv_d = W[(G_INV_D + o) * STRIDE + j]
    a, b = (lo - x) * inv_d, (hi - x) * inv_d
    a, b = (b, a) if a > b else (a, b)
    kmin = a if (not flat) & (a > kmin) else kmin
    kmax = b if (not flat) & (b < kmax) else kmax
    return ok & ((not flat) | inside), unshifted & inside, kmin, kmax


@njit(cache=True, inline="always", error_model="numpy")
def _yaw_bound(W, j, o, u0, u1, u2, u3, k, yaw, inv_u3, fits, s_yaw):
    """Rotor o's part of whether all the yaw part fits, and of the largest fraction that does."""
    f, yw = _shifted_and_yaw(W, j, o, u0, u1, u2, u3, k, yaw)
    lo, hi = W[(P_LO + o) * STRIDE + j] - EPS, W[(P_HI + o) * STRIDE + j] + EPS
    y = f + yw
    inv = W[(G_INV_M3 + o) * STRIDE + j] * inv_u3  # 1 / yw
    bound = (hi - f) * inv if yw > 0.0 else ((lo - f) * inv if yw < 0.0 else INF)
    return fits & (lo <= y) & (y <= hi), bound if bound < s_yaw else s_yaw


@njit(cache=True, inline="always", error_model="numpy")
def _command(W, j, o, u0, u1, u2, u3, k, yaw, s_yaw, any_plain, plain, sat):
    """Rotor o's command into R_CMD; whether the allocation saturated so far, with it."""
    f, yw = _shifted_and_yaw(W, j, o, u0, u1, u2, u3, k, yaw)
    lo, hi = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
    y = f + s_yaw * yw
    c = lo if lo > y else y
    c = hi if c > hi else c
    near = (c <= lo + 1e-9) | (c >= hi - 1e-9)
    sat = sat | ((W[(G_KNOWN + o) * STRIDE + j] > 0.0) & near)
    if any_plain:  # (a block without plain allocators skips this)
        c = _col_times(W, j, P_GA + o, u0, u1, u2, u3) if plain else c
    W[(R_CMD + o) * STRIDE + j] = c
    return sat


@njit(cache=True, error_model="numpy")
def _allocate(W, rotors, any_plain):
    """Allocator.allocate where a shift along the collective direction fits the roll/pitch part
    (the common case, saturated or not); flags the lanes where none does (the scalar path's
    bisection). The yaw part's largest fitting fraction is the bisection's: its 40 halvings of
    [0, 1] keep the largest multiple of 2**-40 that fits, which is that of the closed-form bound.
    Each loop over the rotors is two, rotors 1-4 and 5-8: loops that short LLVM unrolls, and only
    unrolled does the loop over the lanes vectorise (one loop of 6 it left scalar)."""
    for j in range(LANES):
        u0, u1, u2, u3 = _controls(W, j)
        plain = any_plain and W[G_PLAIN * STRIDE + j] != 0.0
        yaw = W[G_YAW * STRIDE + j] != 0.0
        ok = True
        unshifted = True  # base + rp fits as it is (else, with yaw kept, the scalar path gives up yaw)
        kmin, kmax = -INF, INF
        for i in range(len(rotors[:4])):
            ok, unshifted, kmin, kmax = _shift_bounds(W, j, i, u0, u1, u2, ok, unshifted, kmin, kmax)
        for i in range(len(rotors[4:])):
            ok, unshifted, kmin, kmax = _shift_bounds(W, j, SHIFT + i, u0, u1, u2, ok, unshifted, kmin, kmax)
        ok = ok & (kmin <= kmax)
        k = kmin if kmin > 0.0 else 0.0
        k = kmax if kmax < k else k
        # the yaw part: all of it if it fits, else the largest fraction that does
        inv_u3 = 1.0 / u3
        s_yaw = INF
        fits = True
        for i in range(len(rotors[:4])):
            fits, s_yaw = _yaw_bound(W, j, i, u0, u1, u2, u3, k, yaw, inv_u3, fits, s_yaw)
        for i in range(len(rotors[4:])):
            fits, s_yaw = _yaw_bound(W, j, SHIFT + i, u0, u1, u2, u3, k, yaw, inv_u3, fits, s_yaw)
        s_yaw = 1.0 if fits else min(max(np.floor(s_yaw * 1099511627776.0), 0.0), 1099511627775.0) / 1099511627776.0
        sat = False
        for i in range(len(rotors[:4])):
            sat = _command(W, j, i, u0, u1, u2, u3, k, yaw, s_yaw, any_plain, plain, sat)
        for i in range(len(rotors[4:])):
            sat = _command(W, j, SHIFT + i, u0, u1, u2, u3, k, yaw, s_yaw, any_plain, plain, sat)
        W[A_SAT * STRIDE + j] = 0.0 if plain else (1.0 if sat else 0.0)
        # 2: with yaw kept, roll and pitch need a shift (the zero yaw moment is given up: _given_up_yaw)
        W[R_FLAG * STRIDE + j] = 0.0 if plain | (ok & (unshifted | (not yaw))) else (2.0 if yaw else 1.0)


@njit(cache=True)
def pair_rows(W, j):
    """G_PAIR, G_SLOPE, G_SIDE of lane j from its allocation G_M: whether the rotors' constraints in
    (yaw moment c, thrust shift k), lo <= x + c y + k d <= hi, come as two pairs of parallel strips
    (a symmetric quadrotor, any effectiveness: B^-1 diag(b) keeps y_i / d_i), every d_i > 0."""
    r = np.empty(4)
    ok = True
    for i in range(4):
        d = 0.0 + W[(G_M + i) * STRIDE + j] * 1.0
        ok = ok and d > EPS
        r[i] = W[(G_M + 12 + i) * STRIDE + j] / d if d > EPS else 0.0
    scale = max(abs(r[0]), abs(r[1]), abs(r[2]), abs(r[3]))
    same = 0
    other = -1
    for i in range(4):
        near = abs(r[i] - r[0]) <= 1e-9 * scale
        W[(G_SIDE + i) * STRIDE + j] = 1.0 if near else 0.0
        same += near
        other = i if (not near) and other < 0 else other
    if ok and same == 2 and other > 0:
        for i in range(4):
            if W[(G_SIDE + i) * STRIDE + j] == 0.0:
                ok = ok and abs(r[i] - r[other]) <= 1e-9 * scale
        ok = ok and abs(r[0] - r[other]) > 1e-6 * scale
    else:
        ok = False
    W[G_PAIR * STRIDE + j] = 1.0 if ok else 0.0
    W[G_SLOPE * STRIDE + j] = r[0]
    W[(G_SLOPE + 1) * STRIDE + j] = r[other] if other > 0 else 0.0


@njit(cache=True, error_model="numpy")
def _given_up_yaw(W, rotors):
    """The allocation of the lanes _allocate flagged 2 (yaw kept, roll and pitch need a shift):
    Allocator's zero yaw moment given up before thrust (core/control/allocation.py, _yaw_moment),
    closed form where the strips come in two parallel pairs (G_PAIR). There, in p = k + r_A c and
    q = k + r_B c (r = y / d), the feasible set is a rectangle and k is linear in (p, q): the least
    |k| lies at a corner, or k = 0 fits with the yaw moments of an interval. Lanes whose roll and
    pitch fit at no yaw moment (the allocator's bisection) are flagged 1; lanes without the pairs
    (every lane of a vehicle of other than four rotors) stay flagged 2, for _vertices."""
    some = False
    for j in range(LANES):
        some = some | (W[R_FLAG * STRIDE + j] == 2.0)
    if not some or len(rotors) != 4:
        return
    for j in range(LANES):
        u0, u1, u2, u3 = _controls(W, j)
        ra, rb = W[G_SLOPE * STRIDE + j], W[(G_SLOPE + 1) * STRIDE + j]
        pa_lo, pa_hi, pb_lo, pb_hi = -INF, INF, -INF, INF
        for i in range(4):
            x = _base_rp(W, j, i, u0, u1, u2)
            inv = W[(G_INV_D + i) * STRIDE + j]
            a, b = (W[(P_LO + i) * STRIDE + j] - x) * inv, (W[(P_HI + i) * STRIDE + j] - x) * inv
            side = W[(G_SIDE + i) * STRIDE + j] != 0.0
            pa_lo = a if side & (a > pa_lo) else pa_lo
            pa_hi = b if side & (b < pa_hi) else pa_hi
            pb_lo = a if (not side) & (a > pb_lo) else pb_lo
            pb_hi = b if (not side) & (b < pb_hi) else pb_hi
        inv_span = 1.0 / (ra - rb)
        alpha, beta = -rb * inv_span, ra * inv_span  # k = alpha p + beta q
        p_min = pa_lo if alpha >= 0.0 else pa_hi
        q_min = pb_lo if beta >= 0.0 else pb_hi
        p_max = pa_hi if alpha >= 0.0 else pa_lo
        q_max = pb_hi if beta >= 0.0 else pb_lo
        k_min, k_max = alpha * p_min + beta * q_min, alpha * p_max + beta * q_max
        # k = 0 fits: the yaw moments c with r_A c in [pa_lo, pa_hi] and r_B c in [pb_lo, pb_hi]
        a1, b1 = pa_lo / ra, pa_hi / ra
        a1, b1 = (b1, a1) if a1 > b1 else (a1, b1)
        a2, b2 = pb_lo / rb, pb_hi / rb
        a2, b2 = (b2, a2) if a2 > b2 else (a2, b2)
        c_lo = a1 if a1 > a2 else a2
        c_hi = b1 if b1 < b2 else b2
        c0 = c_lo if c_lo > u3 else u3
        c0 = c_hi if c_hi < c0 else c0
        up = k_min > 0.0
        down = k_max < 0.0
        p = p_min if up else p_max
        q = q_min if up else q_max
        c = (p - q) * inv_span
        c = c if up | down else c0
        k_star = k_min if up else (k_max if down else 0.0)
        # then the allocator's own shift of x + c y (the least that fits; the corner's where rounding
        # leaves none)
        kmin, kmax = -INF, INF
        for i in range(4):
            f = _base_rp(W, j, i, u0, u1, u2) + c * W[(G_M + 12 + i) * STRIDE + j]
            inv = W[(G_INV_D + i) * STRIDE + j]
            a, b = (W[(P_LO + i) * STRIDE + j] - f) * inv, (W[(P_HI + i) * STRIDE + j] - f) * inv
            kmin = a if a > kmin else kmin
            kmax = b if b < kmax else kmax
        k = kmin if kmin > 0.0 else 0.0
        k = kmax if kmax < k else k
        k = k if kmin <= kmax else k_star
        sat = False
        mine = W[R_FLAG * STRIDE + j] == 2.0
        for i in range(4):
            f = _base_rp(W, j, i, u0, u1, u2) + c * W[(G_M + 12 + i) * STRIDE + j]
            f = f + k * (0.0 + W[(G_M + i) * STRIDE + j] * 1.0)
            lo, hi = W[(P_LO + i) * STRIDE + j], W[(P_HI + i) * STRIDE + j]
            cl = lo if lo > f else f
            cl = hi if cl > hi else cl
            sat = sat | ((W[(G_KNOWN + i) * STRIDE + j] > 0.0) & ((cl <= lo + 1e-9) | (cl >= hi - 1e-9)))
            W[(R_CMD + i) * STRIDE + j] = cl if mine else W[(R_CMD + i) * STRIDE + j]
        pair = W[G_PAIR * STRIDE + j] != 0.0
        fits = pair & (pa_lo <= pa_hi) & (pb_lo <= pb_hi)
        W[A_SAT * STRIDE + j] = (1.0 if sat else 0.0) if mine else W[A_SAT * STRIDE + j]
        W[R_FLAG * STRIDE + j] = (0.0 if fits else (1.0 if pair else 2.0)) if mine else W[R_FLAG * STRIDE + j]


@njit(cache=True, inline="always", error_model="numpy")
def _strip(W, j, o, x, c_lo, c_hi):
    """Rotor o's part of the yaw moments c for which x + c y is within its limits (the allocator's
    _yaw_interval): (c_lo, c_hi), empty when c_lo > c_hi."""
    y = W[(G_M + 12 + o) * STRIDE + j]
    lo, hi = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
    flat = abs(y) < EPS
    out = flat & ((x < lo - EPS) | (x > hi + EPS))
    a, b = (lo - x) / y, (hi - x) / y
    a, b = (b, a) if a > b else (a, b)
    c_lo = INF if out else (a if (not flat) & (a > c_lo) else c_lo)
    c_hi = -INF if out else (b if (not flat) & (b < c_hi) else c_hi)
    return c_lo, c_hi


@njit(cache=True, inline="always", error_model="numpy")
def _yaw_strips(W, j, rotors, k):
    """The yaw moments that fit x + k d (x in R_X) on every rotor: _strip's interval over them."""
    c_lo, c_hi = -INF, INF
    for i in range(len(rotors[:4])):
        x = W[(R_X + i) * STRIDE + j] + k * (0.0 + W[(G_M + i) * STRIDE + j] * 1.0)
        c_lo, c_hi = _strip(W, j, i, x, c_lo, c_hi)
    for i in range(len(rotors[4:])):
        x = W[(R_X + SHIFT + i) * STRIDE + j] + k * (0.0 + W[(G_M + SHIFT + i) * STRIDE + j] * 1.0)
        c_lo, c_hi = _strip(W, j, SHIFT + i, x, c_lo, c_hi)
    return c_lo, c_hi


@njit(cache=True, inline="always", error_model="numpy")
def _at_vertex(W, j, o, c, k, fits):
    """Whether rotor o is within its limits, to FEAS, at x + c y + k d (the allocator's _vertex_fits)."""
    y, d = W[(G_M + 12 + o) * STRIDE + j], 0.0 + W[(G_M + o) * STRIDE + j] * 1.0
    v = W[(R_X + o) * STRIDE + j] + c * y + k * d
    lo, hi = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
    return fits & (v >= lo - FEAS) & (v <= hi + FEAS)


@njit(cache=True, inline="always", error_model="numpy")
def _shift_of(W, j, o, x, kmin, kmax, ok):
    """Rotor o's part of the allocator's _shifted: the shifts along d that put x within its limits."""
    d = 0.0 + W[(G_M + o) * STRIDE + j] * 1.0
    lo, hi = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
    flat = abs(d) < EPS
    ok = ok & ((not flat) | ((x >= lo - EPS) & (x <= hi + EPS)))
    a, b = (lo - x) / d, (hi - x) / d
    a, b = (b, a) if a > b else (a, b)
    kmin = a if (not flat) & (a > kmin) else kmin
    kmax = b if (not flat) & (b < kmax) else kmax
    return kmin, kmax, ok


@njit(cache=True, inline="always", error_model="numpy")
def _given_up_command(W, j, o, c, shift, mine, sat):
    """Rotor o's command x + c y shifted (the allocator's _given_up_yaw's f), clipped (_finish)."""
    f = W[(R_X + o) * STRIDE + j] + c * W[(G_M + 12 + o) * STRIDE + j]
    f = f + shift * (0.0 + W[(G_M + o) * STRIDE + j] * 1.0)
    lo, hi = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
    cl = lo if lo > f else f
    cl = hi if cl > hi else cl
    sat = sat | ((W[(G_KNOWN + o) * STRIDE + j] > 0.0) & ((cl <= lo + 1e-9) | (cl >= hi - 1e-9)))
    r = R_CMD + o
    W[r * STRIDE + j] = cl if mine else W[r * STRIDE + j]
    return sat


@njit(cache=True, error_model="numpy")
def _vertices(W, rotors):
    """The lanes still flagged 2 (yaw kept, roll and pitch need a shift, the strips not two parallel
    pairs: a hexa- or octorotor, or a quadrotor without its symmetry): the allocator's _yaw_moment at
    all of roll and pitch, in lanes. The yaw moment nearest u3 that needs no shift; else the least
    shift |k| at a vertex of the polygon in (c, k), two rotors at a limit (_least_shift), with the
    pairs and their limits in the allocator's order in the outer loops and the lanes innermost, so
    each lane finds the vertex the allocator finds. Lanes where no vertex fits (roll and pitch fit
    at no yaw moment: the allocator's bisection) are flagged 1, for the scalar path."""
    some = False
    for j in range(LANES):
        some = some | (W[R_FLAG * STRIDE + j] == 2.0)
    if not some:
        return
    n = len(rotors)
    for j in range(LANES):  # x = base + rp; the yaw moments that fit with no shift (some: in every lane)
        u0, u1, u2, u3 = _controls(W, j)
        for i in range(len(rotors[:4])):
            W[(R_X + i) * STRIDE + j] = _base_rp(W, j, i, u0, u1, u2)
        for i in range(len(rotors[4:])):
            W[(R_X + SHIFT + i) * STRIDE + j] = _base_rp(W, j, SHIFT + i, u0, u1, u2)
        c_lo, c_hi = _yaw_strips(W, j, rotors, 0.0)
        done = (c_lo <= c_hi) | (W[R_FLAG * STRIDE + j] != 2.0)
        c = c_lo if c_lo > u3 else u3
        W[R_VTX * STRIDE + j] = (c_hi if c_hi < c else c) if done else 0.0
        W[(R_VTX + 1) * STRIDE + j] = 0.0
        W[(R_VTX + 2) * STRIDE + j] = 1.0 if done else 0.0
        W[(R_VTX + 3) * STRIDE + j] = 1.0 if done else 0.0
        some = some & done
    n = 0 if some else n  # (every lane's yaw moment fits with no shift: no vertex to look for)
    for a in range(n):  # the least shift at a vertex (_least_shift's order: pairs, then lo before hi)
        oa = rotor_row(a)
        for b in range(a + 1, n):
            ob = rotor_row(b)
            for la in range(2):
                row_a = (P_LO if la == 0 else P_HI) + oa
                for lb in range(2):
                    row_b = (P_LO if lb == 0 else P_HI) + ob
                    for j in range(LANES):
                        ya, da = W[(G_M + 12 + oa) * STRIDE + j], 0.0 + W[(G_M + oa) * STRIDE + j] * 1.0
                        yb, db = W[(G_M + 12 + ob) * STRIDE + j], 0.0 + W[(G_M + ob) * STRIDE + j] * 1.0
                        det = ya * db - yb * da
                        ra = W[row_a * STRIDE + j] - W[(R_X + oa) * STRIDE + j]
                        rb = W[row_b * STRIDE + j] - W[(R_X + ob) * STRIDE + j]
                        c = (ra * db - rb * da) / det
                        k = (ya * rb - yb * ra) / det
                        found = W[(R_VTX + 2) * STRIDE + j] != 0.0
                        better = (not found) | (abs(k) < abs(W[(R_VTX + 1) * STRIDE + j]))
                        fits = (W[(R_VTX + 3) * STRIDE + j] == 0.0) & (abs(det) >= EPS) & better
                        for i in range(len(rotors[:4])):
                            fits = _at_vertex(W, j, i, c, k, fits)
                        for i in range(len(rotors[4:])):
                            fits = _at_vertex(W, j, SHIFT + i, c, k, fits)
                        W[R_VTX * STRIDE + j] = c if fits else W[R_VTX * STRIDE + j]
                        W[(R_VTX + 1) * STRIDE + j] = k if fits else W[(R_VTX + 1) * STRIDE + j]
                        W[(R_VTX + 2) * STRIDE + j] = 1.0 if fits else W[(R_VTX + 2) * STRIDE + j]
    for j in range(LANES):
        mine = W[R_FLAG * STRIDE + j] == 2.0
        u3 = W[(R_U + 3) * STRIDE + j]
        c, k = W[R_VTX * STRIDE + j], W[(R_VTX + 1) * STRIDE + j]
        found = W[(R_VTX + 2) * STRIDE + j] != 0.0
        # at the vertex's shift, the yaw moments that fit: more than the vertex's along an edge
        c_lo, c_hi = _yaw_strips(W, j, rotors, k)
        c0 = c_lo if c_lo > u3 else u3
        c0 = c_hi if c_hi < c0 else c0
        c = c0 if (W[(R_VTX + 3) * STRIDE + j] == 0.0) & (c_lo <= c_hi) else c
        # then the allocator's own least shift of x + c y (the vertex's where rounding leaves none)
        kmin, kmax, ok = -INF, INF, True
        for i in range(len(rotors[:4])):
            x = W[(R_X + i) * STRIDE + j] + c * W[(G_M + 12 + i) * STRIDE + j]
            kmin, kmax, ok = _shift_of(W, j, i, x, kmin, kmax, ok)
        for i in range(len(rotors[4:])):
            x = W[(R_X + SHIFT + i) * STRIDE + j] + c * W[(G_M + 12 + SHIFT + i) * STRIDE + j]
            kmin, kmax, ok = _shift_of(W, j, SHIFT + i, x, kmin, kmax, ok)
        ok = ok & (kmin <= kmax)
        shift = kmin if kmin > 0.0 else 0.0
        shift = kmax if kmax < shift else shift
        shift = shift if ok else k
        mine = mine & found
        sat = False
        for i in range(len(rotors[:4])):
            sat = _given_up_command(W, j, i, c, shift, mine, sat)
        for i in range(len(rotors[4:])):
            sat = _given_up_command(W, j, SHIFT + i, c, shift, mine, sat)
        W[A_SAT * STRIDE + j] = (1.0 if sat else 0.0) if mine else W[A_SAT * STRIDE + j]
        flag = W[R_FLAG * STRIDE + j]
        W[R_FLAG * STRIDE + j] = (0.0 if found else 1.0) if flag == 2.0 else flag


@njit(cache=True)
def _allocate_scalar(W, alive, u, mat, known, lo, hi, cmd, saturated, work):
    """The allocation of the lanes where no collective shift fits roll and pitch: the allocator's
    own (core/control/allocation.py), with its bisection. The scratch arrays are sized for the
    vehicle's rotors (mat: n x 4, work: 6 x n)."""
    for j in range(LANES):
        if alive[j] and W[R_FLAG * STRIDE + j] != 0.0:
            for i in range(4):
                u[i] = W[(R_U + i) * STRIDE + j]
            for i in range(lo.shape[0]):
                o = rotor_row(i)
                known[i] = W[(G_KNOWN + o) * STRIDE + j]
                lo[i], hi[i] = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
                for c in range(4):
                    mat[i, c] = W[(G_M + 4 * c + o) * STRIDE + j]
            allocate(u, mat, W[G_YAW * STRIDE + j] != 0.0, known, lo, hi, work, cmd, saturated)
            sat = False
            for i in range(lo.shape[0]):
                W[(R_CMD + rotor_row(i)) * STRIDE + j] = cmd[i]
                sat = sat or saturated[i]
            W[A_SAT * STRIDE + j] = 1.0 if sat else 0.0


@njit(cache=True, error_model="numpy")
def _metrics(W, t, first, errors):
    """The trace row's metrics (compute_metrics online): errors (unless the controller left them,
    ``errors``), overshoot, RMS, peak after the first fault, the last time outside the 5% band."""
    for j in range(LANES):
        fault_t = W[P_FAULT_T * STRIDE + j]
        after = (fault_t == fault_t) & (t >= fault_t - 1e-12)
        for i in range(4):
            if errors:
                e = W[(M_E + i) * STRIDE + j]
            elif i == 0:
                e = W[(R_REF + 2) * STRIDE + j] - W[(R_MEAS + 2) * STRIDE + j]
            else:
                e = DEG * _wrap(W[(R_REF + 2 + i) * STRIDE + j] - W[(R_MEAS + 5 + i) * STRIDE + j])
            W[(M_E + i) * STRIDE + j] = e
            if first:
                W[(M_E0 + i) * STRIDE + j] = e
                W[(M_OMAX + i) * STRIDE + j] = -(1.0 if e >= 0 else -1.0) * e
                W[(M_RMS_S + i) * STRIDE + j] = e * e
            else:
                e0 = W[(M_E0 + i) * STRIDE + j]
                ov = -(1.0 if e0 >= 0 else -1.0) * e
                om = W[(M_OMAX + i) * STRIDE + j]
                W[(M_OMAX + i) * STRIDE + j] = ov if ov > om else om
                W[(M_RMS_S + i) * STRIDE + j] += e * e
            # (a non-finite error ends the trial as diverged, with no RMS: the sum needs no guard,
            # nor the peak, where a NaN compares false, and the samples are the steps)
            pk = W[(M_PEAK + i) * STRIDE + j]
            W[(M_PEAK + i) * STRIDE + j] = abs(e) if after & ((pk != pk) | (abs(e) > pk)) else pk
            outside = not (abs(e) < W[(P_BAND + i) * STRIDE + j])
            W[(M_LAST_OUT + i) * STRIDE + j] = t if outside else W[(M_LAST_OUT + i) * STRIDE + j]


@njit(cache=True, error_model="numpy")
def _position_metrics(W, t):
    """Under the position loop: the position error (final, and peak after the first fault or over
    the whole trial without one) and the peak tilt."""
    for j in range(LANES):
        fault_t = W[P_FAULT_T * STRIDE + j]
        dx = W[R_MEAS * STRIDE + j] - W[R_REF * STRIDE + j]
        dy = W[(R_MEAS + 1) * STRIDE + j] - W[(R_REF + 1) * STRIDE + j]
        dz = W[(R_MEAS + 2) * STRIDE + j] - W[(R_REF + 2) * STRIDE + j]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        W[M_POS * STRIDE + j] = dist
        pk = W[(M_POS + 1) * STRIDE + j]
        counts = (fault_t != fault_t) | (t >= fault_t - 1e-12)
        W[(M_POS + 1) * STRIDE + j] = dist if counts & ((pk != pk) | (dist > pk)) else pk
        tilt = acos(_clip1(W[R_CTRIG * STRIDE + j] * W[(R_CTRIG + 1) * STRIDE + j])) * DEG
        pk = W[(M_POS + 2) * STRIDE + j]
        W[(M_POS + 2) * STRIDE + j] = tilt if (pk != pk) | (tilt > pk) else pk


@njit(cache=True, error_model="numpy")
def _divergence(W):
    """The plant's divergence test, then the controller's: the reason (batch_kernel.REASONS) in
    R_FLAG, 0 when none."""
    for j in range(LANES):
        tot = 0.0
        for i in range(12):
            tot += W[(R_S + i) * STRIDE + j]
        lim = W[P_ATT_LIMIT * STRIDE + j]
        tilted = (abs(W[(R_S + 6) * STRIDE + j]) > lim) | (abs(W[(R_S + 7) * STRIDE + j]) > lim)
        us = W[R_U * STRIDE + j] + W[(R_U + 1) * STRIDE + j] + W[(R_U + 2) * STRIDE + j] + W[(R_U + 3) * STRIDE + j]
        reason = 4.0 if not _finite(us) else 0.0
        reason = 2.0 if tilted else reason
        W[R_FLAG * STRIDE + j] = 1.0 if not _finite(tot) else reason


@njit(cache=True, error_model="numpy")
def _left_the_box(W):
    """Under the position loop the plant also stops a vehicle farther than the box from its
    waypoint: reason 3, after the non-finite state (1) and the attitude (2), before the control (4)."""
    for j in range(LANES):
        bx = W[P_ORIGIN * STRIDE + j] + W[R_WP * STRIDE + j] - W[R_S * STRIDE + j]
        by = W[(P_ORIGIN + 1) * STRIDE + j] + W[(R_WP + 1) * STRIDE + j] - W[(R_S + 1) * STRIDE + j]
        bz = W[(P_ORIGIN + 2) * STRIDE + j] + W[(R_WP + 2) * STRIDE + j] - W[(R_S + 2) * STRIDE + j]
        out = not math.sqrt(bx * bx + by * by + bz * bz) <= W[P_BOX * STRIDE + j]
        reason = W[R_FLAG * STRIDE + j]
        W[R_FLAG * STRIDE + j] = 3.0 if out & ((reason == 0.0) | (reason == 4.0)) else reason


@njit(cache=True, inline="always", error_model="numpy")
def _target(W, j, o, limited):
    """Rotor o's command within its limits (Plant: limits before the fault)."""
    c = W[(R_CMD + o) * STRIDE + j]
    lo, hi = W[(P_LO + o) * STRIDE + j], W[(P_HI + o) * STRIDE + j]
    x = lo if c < lo else c
    x = hi if c > hi else x
    return x if limited else c


@njit(cache=True, inline="always", error_model="numpy")
def _lagging(W, j, o, x):
    """The thrust a lagged rotor has reached one physics step on towards x (Plant._lagged)."""
    r = R_ROTOR + o
    f = x + (W[r * STRIDE + j] - x) * W[(P_DECAY + o) * STRIDE + j]
    f = x if W[(P_TAU0 + o) * STRIDE + j] != 0.0 else f
    W[r * STRIDE + j] = f
    return f


@njit(cache=True, inline="always", error_model="numpy")
def _force(W, j, o, limited, lagged):
    """Rotor o's force before the fault: its command within its limits, a lagged rotor's a physics
    step on towards that."""
    f = _target(W, j, o, limited)
    return _lagging(W, j, o, f) if lagged else f


@njit(cache=True, inline="always", error_model="numpy")
def _add(W, j, o, x, a0, a1, a2, a3):
    """The sums of Geometry.virtual with rotor o's force x added (each row's, in rotor order)."""
    return (
        a0 + W[(P_UNIT + o) * STRIDE + j] * x, a1 + W[(P_UNIT + 4 + o) * STRIDE + j] * x,
        a2 + W[(P_UNIT + 8 + o) * STRIDE + j] * x, a3 + W[(P_UNIT + 12 + o) * STRIDE + j] * x,
    )  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _applied(W, j, o, limited, lagged, plain, c0, c1, c2, c3):
    """FaultState.applied_thrust for rotor o under a channel loss: b x its force (again: its
    target, or where it lags the thrust _lagging left), or x its row of the allocation times the scaled
    wrench (c0 .. c3)."""
    x = W[(R_ROTOR + o) * STRIDE + j] if lagged else _target(W, j, o, limited)
    x = x if plain else _col_times(W, j, P_GA + o, c0, c1, c2, c3)
    return W[(G_B + o) * STRIDE + j] * x


@njit(cache=True, inline="always", error_model="numpy")
def _wrench(W, j, rotors, limited, lagged, any_channel):
    """The rotors' forces (_force), the fault on them (FaultState.applied_thrust: b_i x the force,
    or under a channel loss _applied), then the wrench they give: thrust and the moments s_x u2,
    s_y u3, s_z u4, into R_WRENCH. Each loop over the rotors is two, as in _allocate."""
    t0 = t1 = t2 = t3 = 0.0
    if any_channel:  # (a block without channel losses skips this)
        w0 = w1 = w2 = w3 = 0.0  # the commanded forces' virtual control, which the channels scale
        for i in range(len(rotors[:4])):
            w0, w1, w2, w3 = _add(W, j, i, _force(W, j, i, limited, lagged), w0, w1, w2, w3)
        for i in range(len(rotors[4:])):
            w0, w1, w2, w3 = _add(W, j, SHIFT + i, _force(W, j, SHIFT + i, limited, lagged), w0, w1, w2, w3)
        c0, c1 = W[G_C * STRIDE + j] * w0, W[(G_C + 1) * STRIDE + j] * w1
        c2, c3 = W[(G_C + 2) * STRIDE + j] * w2, W[(G_C + 3) * STRIDE + j] * w3
        plain = W[G_CPLAIN * STRIDE + j] != 0.0
        for i in range(len(rotors[:4])):
            p = _applied(W, j, i, limited, lagged, plain, c0, c1, c2, c3)
            t0, t1, t2, t3 = _add(W, j, i, p, t0, t1, t2, t3)
        for i in range(len(rotors[4:])):
            p = _applied(W, j, SHIFT + i, limited, lagged, plain, c0, c1, c2, c3)
            t0, t1, t2, t3 = _add(W, j, SHIFT + i, p, t0, t1, t2, t3)
    else:
        for i in range(len(rotors[:4])):
            p = W[(G_B + i) * STRIDE + j] * _force(W, j, i, limited, lagged)
            t0, t1, t2, t3 = _add(W, j, i, p, t0, t1, t2, t3)
        for i in range(len(rotors[4:])):
            p = W[(G_B + SHIFT + i) * STRIDE + j] * _force(W, j, SHIFT + i, limited, lagged)
            t0, t1, t2, t3 = _add(W, j, SHIFT + i, p, t0, t1, t2, t3)
    W[R_WRENCH * STRIDE + j] = t0
    W[(R_WRENCH + 1) * STRIDE + j] = t1 * W[P_SX * STRIDE + j]
    W[(R_WRENCH + 2) * STRIDE + j] = t2 * W[P_SY * STRIDE + j]
    W[(R_WRENCH + 3) * STRIDE + j] = t3 * W[P_SZ * STRIDE + j]


@njit(cache=True, error_model="numpy")
def _forces(W, rotors, any_channel):
    """Rotor limits, then the fault and the wrench (_wrench), for every RK4 stage of the step."""
    for j in range(LANES):
        _wrench(W, j, rotors, W[P_LIMITED * STRIDE + j] != 0.0, False, any_channel)


@njit(cache=True, error_model="numpy")
def _forces_lagged(W, rotors, any_channel):
    """_forces where the rotors lag: once per physics step, each rotor a step on towards its
    target. (A pass of its own: a flag in _forces' loop would cost the thesis vehicles' lanes.)"""
    for j in range(LANES):
        _wrench(W, j, rotors, W[P_LIMITED * STRIDE + j] != 0.0, True, any_channel)


@njit(cache=True, inline="always", error_model="numpy")
def _rhs(W, j, x, sf, cf, st, ct, sp, cp, rigid, drag):
    """The model's right-hand side (model.Dynamics, Eq. 2-20/2-21 or the rigid body) for lane j at
    the state x (its angles' sines and cosines given) under the wrench in R_WRENCH."""
    x3, x4, x5, x9, x10, x11 = x[3], x[4], x[5], x[9], x[10], x[11]
    thrust, mx = W[R_WRENCH * STRIDE + j], W[(R_WRENCH + 1) * STRIDE + j]
    my, mz = W[(R_WRENCH + 2) * STRIDE + j], W[(R_WRENCH + 3) * STRIDE + j]
    im = W[G_INV * STRIDE + j]  # 1 / m, 1 / Jx, 1 / Jy, 1 / Jz of the segment's Dynamics
    ijx, ijy, ijz = W[(G_INV + 1) * STRIDE + j], W[(G_INV + 2) * STRIDE + j], W[(G_INV + 3) * STRIDE + j]
    cx, cy, cz = W[(G_DYN + 4) * STRIDE + j], W[(G_DYN + 5) * STRIDE + j], W[(G_DYN + 6) * STRIDE + j]
    tm = thrust * im
    if drag:  # the full model's (the simplified model has none)
        d3 = tm * (cp * st * cf + sp * sf) - W[P_KD * STRIDE + j] * x3 * im
        d4 = tm * (sp * st * cf - cp * sf) - W[(P_KD + 1) * STRIDE + j] * x4 * im
        d5 = tm * ct * cf - W[(P_KD + 2) * STRIDE + j] * x5 * im - W[P_G * STRIDE + j]
        d9 = (mx - W[(P_KD + 3) * STRIDE + j] * x9 - x10 * x11 * cx) * ijx
        d10 = (my - W[(P_KD + 4) * STRIDE + j] * x10 - x9 * x11 * cy) * ijy
        d11 = (mz - W[(P_KD + 5) * STRIDE + j] * x11 - x9 * x10 * cz) * ijz
    else:
        d3 = tm * (cp * st * cf + sp * sf)
        d4 = tm * (sp * st * cf - cp * sf)
        d5 = tm * ct * cf - W[P_G * STRIDE + j]
        d9 = (mx - x10 * x11 * cx) * ijx
        d10 = (my - x9 * x11 * cy) * ijy
        d11 = (mz - x9 * x10 * cz) * ijz
    if rigid:  # body rates in the state: the angles move by Eq. 2-17
        ic = 1.0 / ct
        d6, d7, d8 = x9 + (sf * x10 + cf * x11) * st * ic, cf * x10 - sf * x11, (sf * x10 + cf * x11) * ic
    else:
        d6, d7, d8 = x9, x10, x11
    return x3, x4, x5, d3, d4, d5, d6, d7, d8, d9, d10, d11


@njit(cache=True, inline="always", error_model="numpy")
def _trig(x6, x7, x8, small):
    """Sines and cosines of roll, pitch and yaw, and whether the cheap ones were taken where they do
    not serve (an angle outside pi/4: the step is then taken again with the general ones)."""
    if small:
        sf, cf = sincos_small(x6)
        st, ct = sincos_small(x7)
        sp, cp = sincos_small(x8)
        out = not ((abs(x6) < QUARTER_PI) & (abs(x7) < QUARTER_PI) & (abs(x8) < QUARTER_PI))
    else:
        sf, cf = sincos(x6)
        st, ct = sincos(x7)
        sp, cp = sincos(x8)
        out = False
    return sf, cf, st, ct, sp, cp, out


@njit(cache=True, inline="always", error_model="numpy")
def _ahead(s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, hs, k):
    """The state s + hs k (an RK4 stage's, or the step's end with hs = h/6 and k the stages' sum)."""
    return (
        s0 + hs * k[0], s1 + hs * k[1], s2 + hs * k[2], s3 + hs * k[3], s4 + hs * k[4], s5 + hs * k[5],
        s6 + hs * k[6], s7 + hs * k[7], s8 + hs * k[8], s9 + hs * k[9], s10 + hs * k[10], s11 + hs * k[11],
    )  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _summed(a, c, k):
    """The stages' sum a + c k (c = 2 for the middle stages: k1 + 2 k2 + 2 k3 + k4 in that order)."""
    if c == 1.0:
        return (
            a[0] + k[0], a[1] + k[1], a[2] + k[2], a[3] + k[3], a[4] + k[4], a[5] + k[5],
            a[6] + k[6], a[7] + k[7], a[8] + k[8], a[9] + k[9], a[10] + k[10], a[11] + k[11],
        )  # fmt: skip
    return (
        a[0] + c * k[0], a[1] + c * k[1], a[2] + c * k[2], a[3] + c * k[3], a[4] + c * k[4], a[5] + c * k[5],
        a[6] + c * k[6], a[7] + c * k[7], a[8] + c * k[8], a[9] + c * k[9], a[10] + c * k[10], a[11] + c * k[11],
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _steps(W, h, rigid, drag, small, again):
    """One RK4 step of the plant for every lane, its four stages in one pass over the lanes: the
    state and the stages' sums stay in registers, and only the new state is stored (the sum
    k1 + 2 k2 + 2 k3 + k4 in that order, each stage's state s + c h k, as the single-trial engine).
    The first stage's sines and cosines are in R_TRIG (_measure's, or _trig_rows'). ``small``: the
    other stages' without reduction (sincos_small, the same bits where every angle is within pi/4);
    a lane where one is not keeps its old state and R_REDO flagged, and the pass returns True.
    ``again`` (not a compiled variant: selects): the pass after that one, which steps only the
    flagged lanes."""
    h2 = 0.5 * h
    h6 = h / 6.0
    redo = 0
    for j in range(LANES):
        s0, s1, s2 = W[R_S * STRIDE + j], W[(R_S + 1) * STRIDE + j], W[(R_S + 2) * STRIDE + j]
        s3, s4, s5 = W[(R_S + 3) * STRIDE + j], W[(R_S + 4) * STRIDE + j], W[(R_S + 5) * STRIDE + j]
        s6, s7, s8 = W[(R_S + 6) * STRIDE + j], W[(R_S + 7) * STRIDE + j], W[(R_S + 8) * STRIDE + j]
        s9, s10, s11 = W[(R_S + 9) * STRIDE + j], W[(R_S + 10) * STRIDE + j], W[(R_S + 11) * STRIDE + j]
        sf, cf = W[R_TRIG * STRIDE + j], W[(R_TRIG + 1) * STRIDE + j]
        st, ct = W[(R_TRIG + 2) * STRIDE + j], W[(R_TRIG + 3) * STRIDE + j]
        sp, cp = W[(R_TRIG + 4) * STRIDE + j], W[(R_TRIG + 5) * STRIDE + j]
        k = _rhs(W, j, (s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11), sf, cf, st, ct, sp, cp, rigid, drag)
        a = k
        x = _ahead(s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, h2, k)
        sf, cf, st, ct, sp, cp, o2 = _trig(x[6], x[7], x[8], small)
        k = _rhs(W, j, x, sf, cf, st, ct, sp, cp, rigid, drag)
        a = _summed(a, 2.0, k)
        x = _ahead(s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, h2, k)
        sf, cf, st, ct, sp, cp, o3 = _trig(x[6], x[7], x[8], small)
        k = _rhs(W, j, x, sf, cf, st, ct, sp, cp, rigid, drag)
        a = _summed(a, 2.0, k)
        x = _ahead(s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, h, k)
        sf, cf, st, ct, sp, cp, o4 = _trig(x[6], x[7], x[8], small)
        k = _rhs(W, j, x, sf, cf, st, ct, sp, cp, rigid, drag)
        a = _summed(a, 1.0, k)
        n = _ahead(s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, h6, a)
        out = o2 | o3 | o4
        # the ground: no sinking, no downward speed
        hit = (W[P_GROUND * STRIDE + j] != 0.0) & (n[2] < 0.0)
        z = 0.0 if hit else n[2]
        vz = (n[5] if n[5] > 0.0 else 0.0) if hit else n[5]
        flag = W[R_REDO * STRIDE + j]
        keep = (flag == 0.0) if again else out
        W[R_REDO * STRIDE + j] = flag if again else (1.0 if out else 0.0)
        redo += 1 if out else 0
        W[R_S * STRIDE + j] = s0 if keep else n[0]
        W[(R_S + 1) * STRIDE + j] = s1 if keep else n[1]
        W[(R_S + 2) * STRIDE + j] = s2 if keep else z
        W[(R_S + 3) * STRIDE + j] = s3 if keep else n[3]
        W[(R_S + 4) * STRIDE + j] = s4 if keep else n[4]
        W[(R_S + 5) * STRIDE + j] = s5 if keep else vz
        W[(R_S + 6) * STRIDE + j] = s6 if keep else n[6]
        W[(R_S + 7) * STRIDE + j] = s7 if keep else n[7]
        W[(R_S + 8) * STRIDE + j] = s8 if keep else n[8]
        W[(R_S + 9) * STRIDE + j] = s9 if keep else n[9]
        W[(R_S + 10) * STRIDE + j] = s10 if keep else n[10]
        W[(R_S + 11) * STRIDE + j] = s11 if keep else n[11]
    return redo > 0


@njit(cache=True, error_model="numpy")
def _trig_rows(W, small):
    """R_TRIG for a state _measure did not see (a physics substep after the first)."""
    for j in range(LANES):
        sf, cf, st, ct, sp, cp, _ = _trig(
            W[(R_S + 6) * STRIDE + j], W[(R_S + 7) * STRIDE + j], W[(R_S + 8) * STRIDE + j], small
        )
        W[R_TRIG * STRIDE + j], W[(R_TRIG + 1) * STRIDE + j] = sf, cf
        W[(R_TRIG + 2) * STRIDE + j], W[(R_TRIG + 3) * STRIDE + j] = st, ct
        W[(R_TRIG + 4) * STRIDE + j], W[(R_TRIG + 5) * STRIDE + j] = sp, cp


@njit(cache=True, error_model="numpy")
def _rk4(W, h, rigid, drag, fresh):
    """One RK4 step of the plant (_steps); ``fresh``: the state is the one _measure saw (its first
    step), whose sines and cosines are at hand. The cheaper sines and cosines are tried where every
    lane's attitude starts within pi/4; the lanes a stage took out of that range are stepped again
    with the general ones."""
    small = _small(W, R_S)
    if not fresh:
        if small:
            _trig_rows(W, True)
        else:
            _trig_rows(W, False)
    again = False  # (a variable, not a literal: the second pass is one compiled variant, not two)
    if small:
        again = _steps(W, h, rigid, drag, True, False)
        if not again:
            return
    _steps(W, h, rigid, drag, False, again)


@njit(cache=True, error_model="numpy")
def _ramps(W, rotors, t_ns):
    """FaultState.at: each rotor's effectiveness at the step's time where a degradation ramp is
    under way (from its start value to its target, linearly), its target otherwise."""
    for j in range(LANES):
        for i in range(len(rotors[:4])):
            _ramped(W, j, i, t_ns)
        for i in range(len(rotors[4:])):
            _ramped(W, j, SHIFT + i, t_ns)


@njit(cache=True, inline="always", error_model="numpy")
def _ramped(W, j, o, t_ns):
    start, end = W[(G_RAMP + o) * STRIDE + j], W[(G_RAMP + 4 + o) * STRIDE + j]
    b0, target = W[(G_RAMP + 8 + o) * STRIDE + j], W[(G_RAMP + 12 + o) * STRIDE + j]
    x = (t_ns - start) / (end - start)  # (whole nanoseconds, exact in doubles)
    x = x if x > 0.0 else 0.0
    W[(G_B + o) * STRIDE + j] = b0 + (target - b0) * x if t_ns < end else target


@njit(cache=True, error_model="numpy")  # (1 / 0: inf, for a rotor the allocation leaves out)
def _load_segment(W, j, mm, q, entries, annunciated, rotors):
    """Fault entry q of member mm into lane j: its dynamics, effectiveness, ramps and the allocation
    the annunciated faults leave (the allocator knows nothing unless they are annunciated to it)."""
    seg_b, seg_c, seg_dyn, seg_m, seg_known, seg_flags, seg_ramp = entries
    for i in range(7):
        W[(G_DYN + i) * STRIDE + j] = seg_dyn[mm, q, i]
    for i in range(4):
        W[(G_INV + i) * STRIDE + j] = 1.0 / seg_dyn[mm, q, i]
    plain = True
    for i in range(4):
        W[(G_C + i) * STRIDE + j] = seg_c[mm, q, i]
        plain = plain and seg_c[mm, q, i] == 1.0
    for i in range(len(rotors)):
        o = rotor_row(i)
        W[(G_B + o) * STRIDE + j] = seg_b[mm, q, i]
        W[(G_KNOWN + o) * STRIDE + j] = seg_known[mm, q, i] if annunciated else 1.0
        for c in range(4):
            W[(G_M + 4 * c + o) * STRIDE + j] = seg_m[mm, q, i, c]
        W[(G_INV_D + o) * STRIDE + j] = 1.0 / (0.0 + seg_m[mm, q, i, 0] * 1.0)
        W[(G_INV_M3 + o) * STRIDE + j] = 1.0 / seg_m[mm, q, i, 3]
        for c in range(3):
            W[(G_RAMP + 4 * c + o) * STRIDE + j] = seg_ramp[mm, q, i, c]
        W[(G_RAMP + 12 + o) * STRIDE + j] = seg_b[mm, q, i]
    W[G_CPLAIN * STRIDE + j] = 1.0 if plain else 0.0
    if len(rotors) == 4:
        pair_rows(W, j)
    else:  # (the closed form of _given_up_yaw is a quadrotor's)
        W[G_PAIR * STRIDE + j] = 0.0
    W[G_YAW * STRIDE + j] = seg_flags[mm, q, 0]
    W[G_PLAIN * STRIDE + j] = seg_flags[mm, q, 1]


@njit(cache=True)
def _kinds(W):
    """Whether any lane has a plain allocator (no limits), and whether any has a channel loss: the
    passes skip what no lane needs."""
    plain = channels = False
    for j in range(LANES):
        plain = plain or W[G_PLAIN * STRIDE + j] != 0.0
        channels = channels or W[G_CPLAIN * STRIDE + j] == 0.0
    return plain, channels


@njit(cache=True)
def _finish(W, j, o, k, t, reason, adaptive, pos):
    """The member's results, as the one-by-one loop writes them at the end of a trial: the metrics'
    accumulators (core/sim/metrics.py) and the rest of the out row (layout.OUT)."""
    acc = K.O_METRICS
    for i in range(4):
        o[acc + FINAL + i] = W[(M_E + i) * STRIDE + j]
        o[acc + FIRST + i] = W[(M_E0 + i) * STRIDE + j]
        o[acc + OVER + i] = W[(M_OMAX + i) * STRIDE + j]
        o[acc + SQUARES + i] = W[(M_RMS_S + i) * STRIDE + j]
        o[acc + COUNT + i] = k + 1.0  # every step's error, finite where the trial did not diverge
        o[acc + PEAK + i] = W[(M_PEAK + i) * STRIDE + j]
        o[acc + LAST_OUT + i] = W[(M_LAST_OUT + i) * STRIDE + j]
        o[K.O_ESTIMATES + i] = W[(A_ALPHA + i) * STRIDE + j] if adaptive else np.nan
    o[acc + POS_FINAL] = W[M_POS * STRIDE + j] if pos else np.nan
    o[acc + POS_PEAK] = W[(M_POS + 1) * STRIDE + j] if pos else np.nan
    o[acc + TILT_PEAK] = W[(M_POS + 2) * STRIDE + j] if pos else np.nan
    o[K.O_DIVERGED] = 1.0 if reason != 0 else 0.0
    o[K.O_REASON] = reason
    o[K.O_STEPS] = k
    o[K.O_FINAL_TIME] = t
    for i in range(12):
        o[K.O_STATE + i] = W[(R_S + i) * STRIDE + j]
    o[K.O_FAILSAFE_TIME] = np.nan
    o[K.O_TRACKS_POSITION] = 1.0 if pos else 0.0


@njit(cache=True)
def _load_waypoint(W, j, mm, q, wp):
    for i in range(4):
        W[(R_WP + i) * STRIDE + j] = wp[mm, q, 1 + i]
    W[(R_WP + 4) * STRIDE + j] = math.cos(wp[mm, q, 4])  # libm's, as the position loop's
    W[(R_WP + 5) * STRIDE + j] = math.sin(wp[mm, q, 4])


@njit(cache=True)
def _engage(j, mm, t, known, rec, spin, deliv):
    """The spin recovery's engagement check for lane j (member mm) told ``known``: the one-by-one
    loop's (recovery.engagement); engaged, its state into ``spin`` and its engagement into the
    member's out row."""
    settings, pairs, npairs, axis, out = rec[0], rec[1], rec[2], rec[7], rec[8]
    q, partner, ax, delta, lost = engagement(
        known, settings[mm, 0], pairs[mm, : npairs[mm]], settings[mm, 2], axis[mm], deliv[j]
    )
    if q >= 0:
        on, pair, partner_now, delta_hat, axes, _, _ = spin
        on[j], pair[j], partner_now[j], delta_hat[j] = True, q, partner, delta
        axes[j, 0], axes[j, 1], axes[j, 2] = ax
        out[mm, 0], out[mm, 1], out[mm, 2], out[mm, 3] = t, q, partner, lost


@njit(cache=True)
def _recover(W, idx, count, dt, unit, lo, hi, rec, spin, deliv, f):
    """The spin recovery (RecoveryStep, SpinRecovery.update): the lanes where it is engaged fly on
    its step (recovery.spin_step, the one-by-one loop's, lane by lane: its schedule and trigonometry
    are the member's own) in place of the law's and the allocation's, and their tracked reference
    and errors are its; the lanes where it waits follow the rotors' lagged thrusts, where it will
    start from."""
    settings, pairs, sign, rates, gains, ng = rec[0], rec[1], rec[3], rec[4], rec[5], rec[6]
    on, pair, partner, delta_hat, axes, armed, integral = spin
    for j in range(count):
        mm = idx[j]
        rs = settings[mm]
        if on[j]:
            m = (
                W[R_MEAS * STRIDE + j], W[(R_MEAS + 1) * STRIDE + j], W[(R_MEAS + 2) * STRIDE + j],
                W[(R_MEAS + 3) * STRIDE + j], W[(R_MEAS + 4) * STRIDE + j], W[(R_MEAS + 5) * STRIDE + j],
                W[(R_MEAS + 6) * STRIDE + j], W[(R_MEAS + 7) * STRIDE + j], W[(R_MEAS + 8) * STRIDE + j],
                W[(R_MEAS + 9) * STRIDE + j], W[(R_MEAS + 10) * STRIDE + j], W[(R_MEAS + 11) * STRIDE + j],
            )  # fmt: skip
            tx = W[P_ORIGIN * STRIDE + j] + W[R_WP * STRIDE + j]
            ty = W[(P_ORIGIN + 1) * STRIDE + j] + W[(R_WP + 1) * STRIDE + j]
            tz = W[(P_ORIGIN + 2) * STRIDE + j] + W[(R_WP + 2) * STRIDE + j]
            q = pair[j]
            delta_hat[j], partner[j], _, roll_d, pitch_d = spin_step(
                m, (tx, ty, tz), (0.0, 0.0, 0.0), integral[j], rates[mm], gains[mm, q], ng[mm], sign[mm, q],
                delta_hat[j], (rs[6], rs[7], rs[8], rs[9], rs[3], rs[10]), (pairs[mm, q, 0], pairs[mm, q, 1]),
                partner[j], (axes[j, 0], axes[j, 1], axes[j, 2]), (rs[1], rs[2], dt, rs[4], rs[5]), lo[mm], hi[mm],
                f,
            )  # fmt: skip
            for i in range(f.shape[0]):
                W[(R_CMD + rotor_row(i)) * STRIDE + j] = f[i]
            u = virtual(unit[mm], f)
            for i in range(4):
                W[(R_U + i) * STRIDE + j] = u[i]
            ref = (tx, ty, tz, roll_d, pitch_d, m[8])  # the yaw given up: where the body points now
            for i in range(6):
                W[(R_REF + i) * STRIDE + j] = ref[i]
            e = metrics.step_errors(m, ref)
            for i in range(4):
                W[(M_E + i) * STRIDE + j] = e[i]
                W[(A_ALPHA + i) * STRIDE + j] = np.nan  # the adaptive law's estimates: none (its trace's)
        elif armed[j]:
            for i in range(f.shape[0]):
                x = deliv[j, i]
                deliv[j, i] = x + rs[5] * (W[(R_CMD + rotor_row(i)) * STRIDE + j] - x)


def run_block(idx, M, recovery):
    """Members idx of the batch's arrays M (layout.Members; at most LANES, alike in controller,
    model, steps, dt, substeps, position loop and lag: batch/engine.py forms the blocks) side by
    side, ``recovery`` their spin recovery's arrays (layout.RecoveryArrays; one row that no member
    uses where none has it, so that the lanes compile once). Lanes past len(idx) repeat its last
    member and write nothing."""
    rotors = tuple(range(M.unit.shape[2]))  # (its length compiles the passes for the rotor count)
    _run_block(
        idx, M.ints, M.floats, M.drag, M.unit, M.allocation, M.low, M.high, M.tau, M.waypoints, M.seg_ns, M.seg_b,
        M.seg_c, M.seg_dyn, M.seg_m, M.seg_known, M.seg_flags, M.seg_ramp, M.out, tuple(recovery), rotors,
    )  # fmt: skip


@njit(cache=True, nogil=True)
def _run_block(idx, ip, fp, kd, unit, galloc, lo, hi, tau, wp, seg_ns, seg_b, seg_c, seg_dyn, seg_m, seg_known, seg_flags, seg_ramp, out, rec, rotors):  # noqa: E501, C901  (the lanes' driver: one pass per stage over the block)  # fmt: skip
    count = idx.shape[0]
    entries = (seg_b, seg_c, seg_dyn, seg_m, seg_known, seg_flags, seg_ramp)
    W = np.zeros(NR * STRIDE)
    alive = np.zeros(LANES, np.bool_)
    seg = np.zeros(LANES, np.int64)
    first = idx[0]
    steps, substeps, dt_ns = ip[first, K.I_STEPS], ip[first, K.I_SUBSTEPS], ip[first, K.I_DT_NS]
    adaptive = ip[first, K.I_CONTROLLER] == 1
    rigid = ip[first, K.I_MODEL] == 2
    pos = ip[first, K.I_POSITION] != 0
    lagged = ip[first, K.I_LAGGED] != 0
    h = dt_ns * 1e-9 / substeps
    drag = kd[first, 0] != 0.0  # (not the literal False: numba would compile the passes for it too)
    for j in range(count):
        for i in range(6):
            drag = drag or kd[idx[j], i] != 0.0
    for j in range(LANES):
        mm = idx[j if j < count else count - 1]
        alive[j] = j < count
        f = fp[mm]
        for i in range(12):
            W[(R_S + i) * STRIDE + j] = f[K.F_INITIAL + i]
        for i in range(8):
            W[(P_MASS + i) * STRIDE + j] = f[K.F_CONTROL + i]  # mass, g, J, scales: the same order
        for i in range(4):
            W[(P_KA + i) * STRIDE + j] = f[K.F_KA + i]
            W[(P_KB + i) * STRIDE + j] = f[K.F_KB + i]
            W[(P_C1 + i) * STRIDE + j] = f[K.F_C1 + i]
            W[(P_C2 + i) * STRIDE + j] = f[K.F_C2 + i]
            W[(P_GAMMA + i) * STRIDE + j] = f[K.F_GAMMA + i]
            W[(A_ALPHA + i) * STRIDE + j] = f[K.F_ALPHA0 + i]
            W[(P_BAND + i) * STRIDE + j] = f[K.F_BANDS + i]
            W[(M_LAST_OUT + i) * STRIDE + j] = -1.0
            W[(M_PEAK + i) * STRIDE + j] = np.nan
        for i in range(len(rotors)):
            o = rotor_row(i)
            W[(P_LO + o) * STRIDE + j] = lo[mm, i]
            W[(P_HI + o) * STRIDE + j] = hi[mm, i]
            for c in range(4):
                W[(P_UNIT + 4 * c + o) * STRIDE + j] = unit[mm, c, i]
                W[(P_GA + 4 * c + o) * STRIDE + j] = galloc[mm, i, c]
        W[P_AMIN * STRIDE + j] = f[K.F_ALPHA_LOW]
        W[P_AMAX * STRIDE + j] = f[K.F_ALPHA_HIGH]
        W[P_ALT0 * STRIDE + j] = f[K.F_ALTITUDE0]
        W[P_ALTRATE * STRIDE + j] = f[K.F_ALTITUDE_RATE]
        for i in range(3):
            W[(P_ATT + i) * STRIDE + j] = f[K.F_ATTITUDE + i]
        W[P_FAULT_T * STRIDE + j] = f[K.F_FAULT_TIME]
        W[P_ATT_LIMIT * STRIDE + j] = f[K.F_ATTITUDE_LIMIT]
        for i in range(6):
            W[(P_KD + i) * STRIDE + j] = kd[mm, i]
        for i in range(3):
            W[(P_INV_S + i) * STRIDE + j] = 1.0 / f[(K.F_CONTROL + 5) + i]
        W[P_FREEZE * STRIDE + j] = ip[mm, K.I_FREEZE]
        W[P_GROUND * STRIDE + j] = ip[mm, K.I_GROUND]
        W[P_LIMITED * STRIDE + j] = ip[mm, K.I_LIMITED]
        W[P_ODOM * STRIDE + j] = ip[mm, K.I_ODOMETRY]
        for i in range(7):
            W[(P_POS + i) * STRIDE + j] = f[K.F_POSITION_GAINS + i]  # kp kd ki i_max i_band tan_tilt climb: fp's order
        for i in range(3):
            W[(P_ORIGIN + i) * STRIDE + j] = f[K.F_INITIAL + i]  # (the loop's origin: its first measurement)
            W[(M_POS + i) * STRIDE + j] = np.nan
        W[P_BOX * STRIDE + j] = f[K.F_BOX]
        for i in range(len(rotors)):
            o = rotor_row(i)
            W[(P_TAU0 + o) * STRIDE + j] = 1.0 if tau[mm, i] == 0.0 else 0.0
            W[(P_DECAY + o) * STRIDE + j] = math.exp(-h / tau[mm, i]) if tau[mm, i] != 0.0 else 0.0
        if pos:
            _load_waypoint(W, j, mm, 0, wp)
        else:  # what _reference leaves as it is
            W[R_REF * STRIDE + j], W[(R_REF + 1) * STRIDE + j] = np.nan, np.nan
            for i in range(3):
                W[(R_REF + 3 + i) * STRIDE + j] = f[K.F_ATTITUDE + i]
            W[R_ALT_RATE * STRIDE + j] = f[K.F_ALTITUDE_RATE]
        _load_segment(W, j, mm, 0, entries, ip[mm, K.I_FAULT_SOURCE] == 1, rotors)
    # scratch for the scalar paths
    n = len(rotors)
    s12 = np.empty(12)
    u4, kn, lo_n, hi_n, cmd_n = np.empty(4), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    mat, work, sat_n = np.empty((n, 4)), np.empty((6, n)), np.zeros(n, np.bool_)
    # the spin recovery, lane by lane: engaged, its pair, braking partner, lagged thrust difference,
    # the partner's axis; armed (it may engage: annunciated faults), its position integral; and the
    # rotors' lagged thrusts it starts from
    spin = (
        np.zeros(LANES, np.bool_), np.zeros(LANES, np.int64), np.full(LANES, -1, np.int64), np.zeros(LANES),
        np.zeros((LANES, 3)), np.zeros(LANES, np.bool_), np.zeros((LANES, 3)),
    )  # fmt: skip
    deliv, f_n = np.zeros((LANES, n)), np.zeros(n)
    armed = spin[5]
    allocating = alive.copy()  # the lanes whose allocation is the allocator's (not the recovery's)
    for j in range(count):
        mm = idx[j]
        armed[j] = ip[mm, K.I_RECOVERY] != 0 and ip[mm, K.I_FAULT_SOURCE] == 1 and rec[2][mm] > 0
    recovering = False
    for j in range(count):
        recovering = recovering or armed[j]
    dt = dt_ns * 1e-9
    left = count
    t_prev = 0.0
    next_ns = 0  # the next time a lane's fault segment ends
    wq = np.zeros(LANES, np.int64)
    next_wp = -INF  # the next time a lane's waypoint changes
    plain = channels = True
    ramp_end = -1.0
    for k in range(steps + 1):
        t_ns = k * dt_ns
        t = t_ns * 1e-9
        if t_ns >= next_ns:
            next_ns = NEVER
            for j in range(count):
                mm = idx[j]
                q = seg[j]
                moved = False
                while q + 1 < ip[mm, K.I_SEGMENTS] and seg_ns[mm, q + 1] <= t_ns:
                    q += 1
                    moved = True
                if moved:
                    seg[j] = q
                    _load_segment(W, j, mm, q, entries, ip[mm, K.I_FAULT_SOURCE] == 1, rotors)
                if armed[j] and not spin[0][j] and (moved or k == 0):  # what it is told changes with the entry
                    _engage(j, mm, t, seg_known[mm, q], rec, spin, deliv)
                    allocating[j] = not spin[0][j]  # engaged, the allocator's scalar path is not its
                if q + 1 < ip[mm, K.I_SEGMENTS] and seg_ns[mm, q + 1] < next_ns:
                    next_ns = seg_ns[mm, q + 1]
            plain, channels = _kinds(W)
            ramp_end = -1.0
            for j in range(count):
                for i in range(n):
                    ramp_end = max(ramp_end, W[(G_RAMP + 4 + rotor_row(i)) * STRIDE + j])
        if pos and t + 1e-12 >= next_wp:
            next_wp = INF
            for j in range(count):
                mm = idx[j]
                q = wq[j]
                moved = False
                while q + 1 < ip[mm, K.I_WAYPOINTS] and wp[mm, q + 1, 0] <= t + 1e-12:
                    q += 1
                    moved = True
                if moved:
                    wq[j] = q
                    _load_waypoint(W, j, mm, q, wp)
                if q + 1 < ip[mm, K.I_WAYPOINTS] and wp[mm, q + 1, 0] < next_wp:
                    next_wp = wp[mm, q + 1, 0]
        _measure(W, rigid, _small(W, R_S))
        _measure_scalar(W, alive, rigid, s12)
        flying = not recovering  # any lane the law and the allocator fly (not the recovery)
        for j in range(count if recovering else 0):
            flying = flying or allocating[j]
        if flying:
            if pos:
                _position(W, t - t_prev, k > 0)
            else:
                _reference(W, t)
            if adaptive:
                _adaptive(W, t - t_prev, k > 0)
            else:
                _lyapunov(W, pos)
            _allocate(W, rotors, plain)
            _given_up_yaw(W, rotors)
            _vertices(W, rotors)
            _allocate_scalar(W, allocating, u4, mat, kn, lo_n, hi_n, cmd_n, sat_n, work)
        t_prev = t
        if recovering:
            _recover(W, idx, count, dt, unit, lo, hi, rec, spin, deliv, f_n)
        if k == 0:  # (a literal: the pass's first-step branch is compiled out of the others)
            _metrics(W, t, True, not adaptive)
        else:
            _metrics(W, t, False, not adaptive)
        _divergence(W)
        if pos:
            _position_metrics(W, t)
            _left_the_box(W)
        for j in range(count):
            if alive[j]:
                reason = int(W[R_FLAG * STRIDE + j])
                if reason or k == steps:
                    _finish(W, j, out[idx[j]], k, t, reason, adaptive, pos)
                    alive[j] = False
                    spin[0][j] = armed[j] = allocating[j] = False
                    left -= 1
                    # a level vehicle at rest from here on: no NaN left in the lane to keep the
                    # block's stages off the cheap trigonometry (_small) or flag it (_measure)
                    for i in range(12):
                        W[(R_S + i) * STRIDE + j] = 0.0
                    for i in range(4):
                        W[(A_ALPHA + i) * STRIDE + j] = 1.0
                        W[(A_DOT + i) * STRIDE + j] = 0.0
                    for i in range(n):
                        W[(R_ROTOR + rotor_row(i)) * STRIDE + j] = 0.0
                    for i in range(3):
                        W[(A_INT + i) * STRIDE + j] = 0.0
        if left == 0:
            break
        if t_ns <= ramp_end:  # a lane's ramp under way (and at its end, where it leaves the target)
            _ramps(W, rotors, t_ns)
        if not lagged:
            _forces(W, rotors, channels)
        for sub in range(substeps):
            if lagged:  # the rotors move on towards their targets each physics step
                _forces_lagged(W, rotors, channels)
            _rk4(W, h, rigid, drag, sub == 0)
