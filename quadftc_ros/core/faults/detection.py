"""Fault detection and isolation: each rotor's effectiveness estimated online from what a
controller has (the measured state and its own rotor commands), a rotor declared faulty by a
sequential test on the residuals (or, the earlier scheme, when its estimate stays low).

The estimator. The rigid body gives, at every control step, four equations linear in the rotor
effectiveness b (N unknowns):

    m z_b . (dv/dt + g e3)        = sum_i b_i f_i          (thrust along body z)
    J dw/dt + w x J w             = sum_i b_i f_i c_i      (the body moments; c_i = rotor i's moment arm)

with v the world velocity, w the body rates, z_b the body z axis and f_i the thrust rotor i
delivers when healthy: its command, clipped to the rotor limits and through the motor lag (the
detector models both from the geometry). Derivatives of noisy measurements are never taken
directly: both sides go through the same first-order filter 1/(tau s + 1) (so d/dt becomes
(x - x_filtered) / tau), which leaves the linear relation intact. b is then the exponentially
weighted least-squares solution (forgetting factor per step), the rows normalised (thrust by
m g, moments by m g times the arm), plus a weak pull of every b_i towards 1 (Tikhonov): where
the data leave a direction of b unexcited (a hexarotor in hover has six unknowns and four
equations) the estimate stays near healthy instead of drifting. It is kept in information form,
A = sum of weighted phi phi^T, c = sum of weighted phi y, and solved each step: the covariance
form of recursive least squares, updated row by row with forgetting, lost positive definiteness
here within seconds of hover (its covariance grew to 270 and went negative).

Assumptions: the vehicle's nominal mass, inertia and geometry (under the estimate test a mass
error reads as a change of every b_i alike); rigid body, of the airframe's drag only the rate
damping (the linear drag and the wind act on the thrust row, which the residual test leaves to its
mass term); the filter's approximation that the attitude changes
slowly within tau. A stuck or floating rotor is not an effectiveness: it shows as a b_i that
follows the ratio of delivered to commanded thrust.

Two decisions (``test``). **glr**, the default: a sequential test on the residuals e = y - B f
(the measured rows less what healthy rotors would give), whitened by their noise level (measured
during ``settle_time``, then followed slowly while nothing is suspected, never below
``residual_floor``). Per rotor, the generalised log-likelihood ratio of "rotor i delivers (1 - d)
of its modelled thrust" against "healthy", over an exponential window of ``window_time``, with d
and the nuisance fitted together: in the window a mass error (the thrust row in proportion to
thrust) and an inertia error per axis (each moment row in proportion to the angular acceleration
the model predicts: zero in steady flight, where a fault's residual is not), each bounded to a
relative error of ``model_error`` (unbounded, the inertia term absorbed the fault's own transient
and a loss on rotor 1 read as one on its neighbour; at 50% a failure during the start's transient
was still named as its neighbour); and, slowly (``nuisance_time``, frozen while a rotor is
suspected), a moment per unit thrust on each axis (a centre of gravity off the rotors' centre).
A payload taken on changes the mass and inertia within the window, which no constant error fits:
each row's fast nuisance may change within the window, its coefficient at age a being
u + (v - u) rho^a (u the older value, v the newer, both within the bounds; rho's time constant
residuals.CHANGE_TIME windows), and the moment rows' spread grows with the predicted angular
acceleration by half of what the bound allows (0.5 model_error / (1 - model_error) of it: what the
change's shape leaves). Without either, 78 of 1,800 healthy 20 s flights raised a false alarm,
each within 0.15 s of a payload change just after a waypoint step; with a constant nuisance and a
fixed 10% spread, 4 of 1,800 in wind with a centre of gravity offset, and 2 of 1,800 more on
seeds drawn afresh with the spread alone raised to half of model_error.
The nominal rate damping kd4..kd6 is part of the model. Rotor i is declared once its loss ratio
(d > 0) has stayed above ``glr_threshold`` for ``persistence``; the largest loss ratio above it
then names the rotor, once it beats the next rotor's by ISOLATION_MARGIN. Only losses are
declared: in roll and pitch an excess (more thrust than modelled) on one rotor reads nearly as a
loss on the rotor opposite it, and an inertia change in the middle of a manoeuvre read as an
excess on two rotors (false alarms, while excesses were declared). A stuck or floating rotor
fits no hypothesis of the fast test (its thrust is a constant or a draw, not a share of its
command): on a quad_x it is first named as a loss of the rotor opposite it about half the time.
Once a rotor is declared, a slower test (``verify_time``) fits each rotor's thrust as x times its
modelled thrust plus a constant, from the declaration on: another rotor that fits better by
VERIFY_MARGIN takes the verdict over (once), and a declared rotor whose thrust follows its
command's changes by STUCK_GAP less than its command while it still delivers is reported stuck. A
payload dropped off the centre at once reads, in roll and pitch, as a rotor fault; only the yaw
row tells them apart, and weakly. Mid-manoeuvre the axis being manoeuvred on is what the inertia term may explain, so a
small loss is isolated from the other axis, which two neighbouring rotors share: in waypoint
flight 85.6% of losses within 1.5 s of a waypoint step are named right, 99.8% in steady flight.

**estimate**, the earlier scheme: rotor i is declared faulty once its estimate has stayed below ``threshold`` for
``persistence`` seconds; the detection names the rotor with the lowest estimate (isolation), the
time, and the kind (failure below ``failure_below``, else loss). Detections latch. Once
``max_faults`` rotors are declared (1: the single-fault assumption), the regression keeps only
their effectiveness as unknowns, the others held at 1: on a hexarotor the full estimate spreads a
failure over the failed rotor's neighbours (six unknowns, four equations: rotor 1 failed reads
0.37, its neighbours 0.7), the reduced one does not.
"""

import math
from dataclasses import dataclass

from ..paramspec import check, spec
from ..vehicle.frames import body_rates_from_euler_rates, rotation_body_to_world
from .residuals import G_LOSS, G_STAT, OFS, V_C, V_SINCE, V_STAT, V_X, V_X_SD, glr_statistics, verify_statistics

TESTS = ("glr", "estimate")


@dataclass(frozen=True)
class DetectorSettings:
    forgetting_time: float = spec(
        0.1, "RLS memory: forgetting factor exp(-dt / forgetting_time) per control step", "s", 0.005, 1000.0
    )
    filter_time: float = spec(0.03, "time constant of the filter on both sides of the regression", "s", 0.001, 1.0)
    prior_weight: float = spec(
        0.02, "weight of the pull of every estimate towards 1 (per step, against the normalised rows)", "", 0.0, 10.0
    )
    threshold: float = spec(0.8, "a rotor whose estimated effectiveness stays below this is faulty", "", 0.0, 1.0)
    persistence: float = spec(0.03, "how long the estimate must stay below the threshold", "s", 0.0, 10.0)
    failure_below: float = spec(0.25, "a detected rotor below this is reported as a failure, else a loss", "", 0.0, 1.0)
    max_faults: int = spec(
        1,
        "rotors that may be declared faulty (1: the single-fault assumption); once that many are, only "
        "their effectiveness is estimated, the others held at 1",
        "",
        1,
        16,
        integer=True,
    )
    settle_time: float = spec(
        0.5, "no decision before this much time after the start (the filters and the estimate settle)", "s", 0.0, 100.0
    )
    test: str = spec(
        "glr",
        "the decision: glr (a sequential test on the residuals, robust to payload, centre of gravity and wind) "
        "or estimate (threshold on the effectiveness estimate, the earlier scheme)",
        choices=TESTS,
    )
    glr_threshold: float = spec(
        100.0, "glr: a rotor is faulty once its log-likelihood ratio stays above this", "", 1.0, 1e9
    )
    window_time: float = spec(0.05, "glr: memory of the test statistics", "s", 0.005, 10.0)
    nuisance_time: float = spec(
        2.0,
        "glr: memory of the slow disturbance estimate (centre-of-gravity moment) and of the noise level",
        "s",
        0.05,
        1000.0,
    )
    model_error: float = spec(
        0.3,
        "glr: the largest relative error of mass and of each inertia (a payload, also one taken on within the "
        "window) the test explains away",
        "",
        0.0,
        0.9,
    )
    residual_floor: float = spec(
        0.001,
        "glr: smallest residual spread assumed on the moment rows (x10 on the thrust row), normalised",
        "",
        1e-9,
        1.0,
    )
    verify_time: float = spec(
        1.0,
        "glr: memory of the slower test that re-isolates a declared fault and tells a rotor stuck (its thrust "
        "not following its command) from a loss (0: off)",
        "s",
        0.0,
        100.0,
    )

    def __post_init__(self):
        check(DetectorSettings, vars(self), "detector.")


@dataclass(frozen=True)
class Detection:
    rotor: int  # 1..N
    time: float  # s, the step at which it was declared
    kind: str  # "loss" or "failure"
    estimate: float  # the rotor's estimated effectiveness then

    def to_dict(self):
        return {"rotor": self.rotor, "time": self.time, "kind": self.kind, "estimate": self.estimate}


LOSS, FAILURE = 0, 1  # a detection's kind
STUCK = 2  # (a rotor whose thrust does not follow its command: stuck, or floating about a mean)
KINDS = ("loss", "failure", "stuck")
# The detector's scalars (buffer 0): start time and last step time (NaN: none yet), the filtered
# gravity projection, the forgetting factor of the step, whether the filters, the filtered thrust and
# the reduced regression have started, and how many detections there are.
T0, T_PREV, GF, LAM, STARTED, FF_STARTED, REDUCED, N_DET = range(8)
VERIFY_MARGIN = 100.0  # statistic by which another rotor must beat the declared one to take it over
STUCK_GAP = 0.25  # a stuck rotor's thrust follows this much less of its command's changes than of its command
ISOLATION_MARGIN = 20.0  # log-likelihood ratio by which the named rotor must beat the next


def detector_buffers(n):
    """The detector's state for n rotors, as lists (the batch engine keeps arrays of the same
    shapes): scalars, A, c, estimate, modelled thrust, lag factors, filters (vf, wf, gyro: 9),
    filtered thrust, low since (NaN: not low), faulty (0/1), the reduced A and c, detections (2n x
    (rotor 1..N, time, kind, estimate)), work for the solver (n x n+1, n) and regressors (4 x n), and
    the residual test's rows (4 x 11), rotors (n x 16) and statistics (n x 2), and the slower test's
    rotors (n x 16), rows (4 x 7) and statistics (n x 5)."""
    rho0 = 0.0  # the prior's weight is put in by detector_reset
    zeros = [0.0] * n

    def grid(r, c):
        return [[rho0] * c for _ in range(r)]

    return (
        [math.nan, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        grid(n, n), list(zeros), [1.0] * n, list(zeros), list(zeros), [0.0] * 9, list(zeros),
        [math.nan] * n, list(zeros), grid(n, n), list(zeros), grid(2 * n, 4), grid(n, n + 1), list(zeros), grid(4, n),
        grid(4, 11), grid(n, 16), grid(n, 2),
        grid(n, 16), grid(4, 7), [[0.0, 0.0, 0.0, math.nan, 0.0] for _ in range(n)],
    )  # fmt: skip


def detector_reset(buffers, prior):
    """The information at the start: the prior alone, b = 1 (its weight at least 1e-9)."""
    A, c = buffers[1], buffers[2]
    rho = prior if prior > 1e-9 else 1e-9  # max(prior, 1e-9)
    n = len(c)
    for i in range(n):
        for j in range(n):
            A[i][j] = rho if i == j else 0.0
        c[i] = rho
    return buffers


def solve_into(A, c, n, M, x):
    """x with A x = c for the first n rows and columns (Gaussian elimination with partial pivoting);
    M: n x (n + 1) work."""
    for i in range(n):
        for j in range(n):
            M[i][j] = A[i][j]
        M[i][n] = c[i]
    for k in range(n):
        piv, best = k, abs(M[k][k])
        for i in range(k + 1, n):
            if abs(M[i][k]) > best:
                piv, best = i, abs(M[i][k])
        for j in range(n + 1):
            M[k][j], M[piv][j] = M[piv][j], M[k][j]
        d = M[k][k]
        for i in range(k + 1, n):
            f = M[i][k] / d
            if f != 0.0:
                for j in range(k, n + 1):
                    M[i][j] -= f * M[k][j]
    for i in range(n - 1, -1, -1):
        acc = 0.0
        for j in range(i + 1, n):
            acc += M[i][j] * x[j]
        x[i] = (M[i][n] - acc) / M[i][i]
    return x


def solve(A, c):
    """x with A x = c (Gaussian elimination with partial pivoting; A is n x n, small)."""
    n = len(c)
    return solve_into(A, c, n, [[0.0] * (n + 1) for _ in range(n)], [0.0] * n)


def detector_step(settings, model, buffers, t, m, command, commanded):
    """One control step of the detector: the state it measures at t (m: 12 values), the rotor thrusts
    ``command`` commanded at the step before (``commanded``: whether there was one).
    settings: (forgetting_time, filter_time, prior_weight, threshold, persistence, failure_below,
    max_faults, settle_time); model: (mass, g, J (3), B (4 x n, normalised), scale (4), lo, hi, tau)."""
    forgetting, tau_f, prior, threshold, persistence, failure_below, max_faults, settle = settings[:8]
    test, glr_h, window, nuisance, model_error, floor, verify = settings[8:]
    mass, g, J, B, scale, lo, hi, tau, damping = model
    sc, A, c, est, fm, lag, filt, ff, low, faulty, Ar, cr, det, M, x, phis = buffers[:16]
    n = len(est)
    if math.isnan(sc[T0]):
        sc[T0] = t
    roll, pitch, yaw = m[6], m[7], m[8]
    w0, w1, w2 = body_rates_from_euler_rates(roll, pitch, m[9], m[10], m[11])
    R = rotation_body_to_world(roll, pitch, yaw)
    zb0, zb1, zb2 = R[0][2], R[1][2], R[2][2]
    v0, v1, v2 = m[3], m[4], m[5]
    gy0 = (J[2] - J[1]) * w1 * w2
    gy1 = (J[0] - J[2]) * w2 * w0
    gy2 = (J[1] - J[0]) * w0 * w1
    if sc[STARTED] == 0.0:  # start the filters at the first sample: no transient
        filt[0], filt[1], filt[2], filt[3], filt[4], filt[5] = v0, v1, v2, w0, w1, w2
        filt[6], filt[7], filt[8] = gy0, gy1, gy2
        sc[GF] = g * zb2
        sc[STARTED] = 1.0
    if not commanded or math.isnan(sc[T_PREV]) or t <= sc[T_PREV]:  # nothing commanded yet
        sc[T_PREV] = t if math.isnan(sc[T_PREV]) else (t if t > sc[T_PREV] else sc[T_PREV])
        return est
    dt = t - sc[T_PREV]
    sc[T_PREV] = t
    a = math.exp(-dt / tau_f)
    lam = math.exp(-dt / forgetting)
    sc[LAM] = lam
    for i in range(n):  # what each rotor delivers when healthy: clipped, then lagged
        lag[i] = math.exp(-dt / tau[i]) if tau[i] != 0.0 else 0.0
        ci = command[i]
        if ci < lo[i]:
            ci = lo[i]
        elif ci > hi[i]:
            ci = hi[i]
        if tau[i] != 0.0:
            ci = ci + (fm[i] - ci) * lag[i]
        fm[i] = ci
    if sc[FF_STARTED] == 0.0:
        for i in range(n):
            ff[i] = fm[i]
        sc[FF_STARTED] = 1.0
    b = 1 - a
    filt[0], filt[1], filt[2] = a * filt[0] + b * v0, a * filt[1] + b * v1, a * filt[2] + b * v2
    filt[3], filt[4], filt[5] = a * filt[3] + b * w0, a * filt[4] + b * w1, a * filt[5] + b * w2
    sc[GF] = a * sc[GF] + b * g * zb2
    filt[6], filt[7], filt[8] = a * filt[6] + b * gy0, a * filt[7] + b * gy1, a * filt[8] + b * gy2
    for i in range(n):
        ff[i] = a * ff[i] + b * fm[i]
    y0 = mass * (
        zb0 * ((v0 - filt[0]) / tau_f) + zb1 * ((v1 - filt[1]) / tau_f) + zb2 * ((v2 - filt[2]) / tau_f) + sc[GF]
    )
    y1 = J[0] * ((w0 - filt[3]) / tau_f) + filt[6] + damping[0] * filt[3]  # (rate damping: filtered like the rest)
    y2 = J[1] * ((w1 - filt[4]) / tau_f) + filt[7] + damping[1] * filt[4]
    y3 = J[2] * ((w2 - filt[5]) / tau_f) + filt[8] + damping[2] * filt[5]
    for r in range(4):  # the four normalised rows of the regression (thrust, three moments)
        for i in range(n):
            phis[r][i] = B[r][i] * ff[i]
    nf = 0
    for i in range(n):
        if faulty[i] != 0.0:
            nf += 1
    settled = t - sc[T0] >= settle
    if nf >= max_faults:
        _reduced(buffers, nf, prior, scale, y0, y1, y2, y3)
        if test == GLR and verify > 0.0 and nf == 1:  # the slower test, from the declaration on
            verify_statistics(buffers, dt, verify, floor, B, scale, (y0, y1, y2, y3))
            _reisolate(buffers, t, glr_h, persistence, failure_below, forgetting, verify)
    elif test == GLR:
        drift = (
            filt[6] + damping[0] * filt[3], filt[7] + damping[1] * filt[4], filt[8] + damping[2] * filt[5],
        )  # fmt: skip
        warm = t - sc[T0] >= 0.5 * settle  # the noise level from the settling time's second half
        ys = (y0, y1, y2, y3)
        glr_statistics(buffers, settled, warm, dt, window, nuisance, floor, model_error, 0.3 * glr_h, scale, ys, drift)
        if settled:
            _decide_glr(buffers, t, glr_h, persistence, failure_below)
    else:
        _rls(buffers, prior, scale, y0, y1, y2, y3)
        if settled:
            _decide(buffers, t, threshold, persistence, failure_below)
    if nf > 0 or sc[N_DET] > 0.0:
        _reclassify(buffers, t, failure_below)
    return est


GLR = 0  # TESTS.index("glr")


def _decide_glr(buffers, t, h, persistence, failure_below):
    """Declare, isolate and classify under the residual test: once a rotor's loss statistic (its
    d > 0) has stayed above h for ``persistence``, the rotor with the largest loss statistic above
    h now (the one that became due first need not be the best). Only losses are declared: in roll
    and pitch an excess (more thrust than modelled: stuck or floating) on one rotor reads nearly as
    a loss on the rotor opposite it, and an inertia change in the middle of a manoeuvre reads as an
    excess on two rotors."""
    sc, est, low, faulty, det, stat = buffers[0], buffers[3], buffers[8], buffers[9], buffers[12], buffers[18]
    n = len(est)
    for i in range(n):
        if stat[i][G_STAT] > h and stat[i][G_LOSS] > 0.0:
            if math.isnan(low[i]):
                low[i] = t
        else:
            low[i] = math.nan
    due = False
    for i in range(n):
        due = due or (not math.isnan(low[i]) and t - low[i] >= persistence and faulty[i] == 0.0)
    if not due:
        return
    pick = -1
    for i in range(n):
        if not math.isnan(low[i]) and faulty[i] == 0.0:
            pick = i if pick < 0 or stat[i][G_STAT] > stat[pick][G_STAT] else pick
    second = 0.0  # the next best loss: isolation waits until the evidence tells the two apart
    for i in range(n):
        if i != pick and faulty[i] == 0.0 and stat[i][G_LOSS] > 0.0 and stat[i][G_STAT] > second:
            second = stat[i][G_STAT]
    if stat[pick][G_STAT] - second < ISOLATION_MARGIN:
        return
    faulty[pick] = 1.0
    b = est[pick]
    _record(sc, det, pick, t, FAILURE if b < failure_below else LOSS, b)


def _reisolate(buffers, t, h, persistence, failure_below, memory, verify):
    """With one rotor declared: another rotor whose slower statistic beats the declared one's by
    VERIFY_MARGIN (times the misfit per sample) for ``persistence``, from ``verify`` after the
    declaration on, takes a verdict of a loss over, once (the fast test names the rotor opposite a
    stuck one while the stuck one delivers more than it is commanded); and a declared rotor that
    _is_stuck finds stuck is reported so."""
    sc, est, faulty, det, vst = buffers[0], buffers[3], buffers[9], buffers[12], buffers[21]
    n = len(est)
    j = -1
    for i in range(n):
        j = i if faulty[i] != 0.0 else j
    best = -1
    for i in range(n):
        if i != j and (best < 0 or vst[i][V_STAT] > vst[best][V_STAT]):
            best = i
    # the misfit left by the best fit, per sample and row: 1 where the noise level is right, more
    # where a rotor's thrust is a draw (floating): the evidence between rotors is weighed by it
    vs = buffers[20]
    sse, count = 0.0, 0.0
    for r in range(4):
        sse += vs[r][5] - (vs[r][4] * vs[r][4] / vs[r][2] if vs[r][2] > 0.0 else 0.0)
        count += vs[r][6]
    top = vst[best][V_STAT] if vst[best][V_STAT] > vst[j][V_STAT] else vst[j][V_STAT]
    spread = (sse - top) / (count - 6.0) if count > 12.0 else 1.0
    margin = VERIFY_MARGIN * (spread if spread > 1.0 else 1.0)
    for i in range(n):
        if i != best or vst[i][V_STAT] - vst[j][V_STAT] <= margin:
            vst[i][V_SINCE] = math.nan
        elif math.isnan(vst[i][V_SINCE]):
            vst[i][V_SINCE] = t
    last, since, switched = LOSS, math.nan, False  # j's latest kind, its first verdict's time
    for k in range(int(sc[N_DET])):
        if det[k][0] == j + 1.0:
            last = det[k][2]
            since = det[k][1] if math.isnan(since) else since
        switched = switched or det[k][0] != j + 1.0
    # (the slower sums start at the declaration; the reduced regression's estimate settles within a
    # few of its memories: before, a failure's first steps still read as a rotor delivering
    # something. A verdict moves only once the slower window has filled: earlier, the rotor
    # opposite a loss of 40% took it in 2 of 100 flights, and a floating rotor's kept it in 14%)
    settled = t - since >= 3.0 * memory
    due = best >= 0 and not math.isnan(vst[best][V_SINCE]) and t - vst[best][V_SINCE] >= persistence
    # (once: a verdict moved is not moved again, a floating rotor's draws would move it back and
    # forth between it and the rotor opposite; and only a loss: what the rotor opposite a stuck one
    # is read as. A failure is not moved: a hexarotor's intermittent failure, its thrust neither a
    # share of its command nor a constant, fitted another rotor better and lost the vehicle)
    if due and t - since >= verify and not switched and last == LOSS:
        faulty[j], faulty[best] = 0.0, 1.0
        sc[REDUCED] = 0.0  # the reduced regression starts again, for the new rotor
        vst[best][V_SINCE] = math.nan
        # (reported as a loss, its estimate the slower fit's share of its command's changes, until the
        # reduced regression, started afresh, reads a failure or the slower fit a stuck rotor)
        b = 1.0 + vst[best][V_X]
        _record(sc, det, best, t, LOSS, b if b > 0.0 else 0.0)
        return
    full = t - det[0][1] >= verify  # (the kind too waits for the window: the rotor opposite may move it)
    # (only a loss is told apart as stuck: a rotor reported failed that delivers again is an
    # intermittent failure, its thrust neither a share of its command nor a constant; on the
    # hexarotor, reported stuck, it was allocated around a thrust it did not hold, 0.33 m off)
    if full and settled and last == LOSS and vst[j][V_STAT] > h and _is_stuck(vst[j], est[j], failure_below):
        _record(sc, det, j, t, STUCK, est[j])


def _is_stuck(st, estimate, failure_below):
    """What the slower fit says of a rotor: stuck when the share of its command's changes its
    thrust follows (1 + x, to two standard errors) is STUCK_GAP below the share of its command it
    delivers (its estimated effectiveness), which is above failure_below. A loss delivers the same
    share of both (a 70% loss on a hexarotor, its x near -0.9 with a share of 0.3, read as stuck
    when x alone was judged); a rotor held at its limit shows neither (a loss and a stuck rotor
    then deliver the same constant)."""
    follows = 1.0 + st[V_X] + 2.0 * st[V_X_SD]
    return estimate > failure_below and follows < estimate - STUCK_GAP


def _rls(buffers, rho, scale, y0, y1, y2, y3):
    sc, A, c, est, phis, M = buffers[0], buffers[1], buffers[2], buffers[3], buffers[15], buffers[13]
    lam = sc[LAM]
    n = len(est)
    p0, p1, p2, p3 = phis[0], phis[1], phis[2], phis[3]
    ys0, ys1, ys2, ys3 = y0 * scale[0], y1 * scale[1], y2 * scale[2], y3 * scale[3]
    for i in range(n):
        for j in range(i, n):
            v = lam * A[i][j] + p0[i] * p0[j] + p1[i] * p1[j]
            v += p2[i] * p2[j] + p3[i] * p3[j]
            if i == j:
                v += rho
            A[i][j] = v
            A[j][i] = v
        c[i] = lam * c[i] + (0.0 + p0[i] * ys0 + p1[i] * ys1 + p2[i] * ys2 + p3[i] * ys3) + rho
    solve_into(A, c, n, M, est)


def _reduced(buffers, k, rho, scale, y0, y1, y2, y3):
    """Least squares in the declared rotors' effectiveness alone (k of them), the others at 1."""
    sc, est, faulty, Ar, cr, M, x, phis = (
        buffers[0], buffers[3], buffers[9], buffers[10], buffers[11], buffers[13], buffers[14], buffers[15],
    )  # fmt: skip
    lam = sc[LAM]
    n = len(est)
    if sc[REDUCED] == 0.0:  # start from the full estimate's values, weighted as the prior
        a = 0
        for i in range(n):
            if faulty[i] != 0.0:
                for b in range(k):
                    Ar[a][b] = rho if a == b else 0.0
                cr[a] = rho * est[i]
                a += 1
        sc[REDUCED] = 1.0
    rows = buffers[16]
    thrust = 0.0
    for j in range(n):
        thrust += phis[0][j]
    # (the residual test's slow offsets, held since the detection: zero under the estimate test)
    ys = (
        y0 * scale[0],
        y1 * scale[1] - rows[1][OFS] * thrust,
        y2 * scale[2] - rows[2][OFS] * thrust,
        y3 * scale[3] - rows[3][OFS] * thrust,
    )
    r0 = r1 = r2 = r3 = 0.0  # the measured rows less what the healthy rotors give
    for j in range(n):
        if faulty[j] == 0.0:
            r0 += phis[0][j]
            r1 += phis[1][j]
            r2 += phis[2][j]
            r3 += phis[3][j]
    res = (ys[0] - r0, ys[1] - r1, ys[2] - r2, ys[3] - r3)
    a = 0
    for i in range(n):
        if faulty[i] == 0.0:
            continue
        b = 0
        for j in range(n):
            if faulty[j] == 0.0:
                continue
            s = 0.0 + phis[0][i] * phis[0][j] + phis[1][i] * phis[1][j] + phis[2][i] * phis[2][j]
            Ar[a][b] = lam * Ar[a][b] + (s + phis[3][i] * phis[3][j])
            b += 1
        s = 0.0 + phis[0][i] * res[0] + phis[1][i] * res[1] + phis[2][i] * res[2]
        cr[a] = lam * cr[a] + (s + phis[3][i] * res[3])
        a += 1
    solve_into(Ar, cr, k, M, x)
    a = 0
    for i in range(n):
        if faulty[i] != 0.0:
            est[i] = x[a]
            a += 1
        else:
            est[i] = 1.0


def _decide(buffers, t, threshold, persistence, failure_below):
    """Declare, isolate and classify a new fault: the rotor lowest among those low for long enough."""
    sc, est, low, faulty, det = buffers[0], buffers[3], buffers[8], buffers[9], buffers[12]
    n = len(est)
    for i in range(n):
        if est[i] < threshold:
            if math.isnan(low[i]):
                low[i] = t
        else:
            low[i] = math.nan
    pick = -1
    for i in range(n):  # isolation: the lowest estimate of the new ones due
        if not math.isnan(low[i]) and t - low[i] >= persistence and faulty[i] == 0.0:
            if pick < 0 or est[i] < est[pick]:
                pick = i
    if pick >= 0:
        faulty[pick] = 1.0
        _record(sc, det, pick, t, FAILURE if est[pick] < failure_below else LOSS, est[pick])


def _record(sc, det, i, t, kind, estimate):
    k = int(sc[N_DET])
    if k < len(det):
        det[k][0], det[k][1], det[k][2], det[k][3] = i + 1.0, t, kind, estimate
        sc[N_DET] = k + 1.0


def _last_kind(sc, det, i):
    """The kind of rotor i's latest detection (LOSS when it has none)."""
    last = LOSS
    for k in range(int(sc[N_DET])):
        if det[k][0] == i + 1.0:
            last = det[k][2]
    return last


def _reclassify(buffers, t, failure_below):
    """A declared loss whose estimate falls below failure_below is reported again, as a failure."""
    sc, est, faulty, det = buffers[0], buffers[3], buffers[9], buffers[12]
    for i in range(len(est)):
        if faulty[i] == 0.0:
            continue
        if _last_kind(sc, det, i) == LOSS and est[i] < failure_below:
            _record(sc, det, i, t, FAILURE, est[i])


def believed_effectiveness(est, faulty, out):
    """What an active controller hands its allocator: 1 for rotors not declared faulty, the
    estimate (in [0, 1], rounded to 0.05 so the allocator is not redone every step) for those that
    are."""
    for i in range(len(est)):
        if faulty[i] != 0.0:
            b = round(est[i] * 20.0) / 20.0
            b = b if b > 0.0 else 0.0  # min(1.0, max(0.0, b))
            out[i] = b if b < 1.0 else 1.0
        else:
            out[i] = 1.0
    return out


def believed_stuck(buffers, out):
    """What an active controller tells its allocator of rotors the detector reports stuck: per
    rotor the thrust it delivers (N: the slower fit's constant, rounded to 0.05 N so that the
    allocation is not redone every step), NaN for the others. Returns whether any is."""
    sc, faulty, det, vst = buffers[0], buffers[9], buffers[12], buffers[21]
    told = False
    for i in range(len(out)):
        out[i] = math.nan
        if faulty[i] == 0.0:
            continue
        if _last_kind(sc, det, i) == STUCK:
            c = round(vst[i][V_C] * 20.0) / 20.0
            out[i] = c if c > 0.0 else 0.0  # max(0.0, c)
            told = True
    return told


class FaultDetector:
    """update(t, state, command) once per control step: ``state`` the VehicleState the controller
    sees at t, ``command`` the rotor thrusts it commanded at the previous step (None at the
    first). ``estimate`` (b_1..b_N) and ``detections`` follow. The arithmetic is detector_step's
    (a step function the batch engine compiles)."""

    def __init__(self, vehicle, settings=DetectorSettings()):
        """The step length comes from the states' times (the ROS controller knows no control
        rate), so both engines, stepping the same times, compute the same coefficients."""
        self.settings = settings
        self.n = vehicle.geometry.count
        self.model = detector_model(vehicle)
        self.buffers = detector_reset(detector_buffers(self.n), settings.prior_weight)
        self._believed = [1.0] * self.n
        self._stuck = [math.nan] * self.n

    @property
    def estimate(self):
        return self.buffers[3]

    @property
    def faulty(self):
        return {i for i, f in enumerate(self.buffers[9]) if f}

    @property
    def detections(self):
        det = self.buffers[12]
        return [
            Detection(int(det[k][0]), det[k][1], KINDS[int(det[k][2])], det[k][3])
            for k in range(int(self.buffers[0][N_DET]))
        ]

    def update(self, t, state, command):
        detector_step(
            settings_tuple(self.settings), self.model, self.buffers, t, state.values, command, command is not None
        )
        return self.estimate

    def believed_effectiveness(self):
        """What an active controller hands its allocator: the effectiveness (0 for a rotor reported
        stuck) and {rotor index: thrust N} of those (None: none)."""
        b = believed_effectiveness(self.buffers[3], self.buffers[9], self._believed)
        if not believed_stuck(self.buffers, self._stuck):
            return tuple(b), None
        stuck = {i: f for i, f in enumerate(self._stuck) if not math.isnan(f)}
        return tuple(0.0 if i in stuck else x for i, x in enumerate(b)), stuck


def settings_tuple(s):
    """What detector_step takes of DetectorSettings."""
    return (
        s.forgetting_time, s.filter_time, s.prior_weight, s.threshold, s.persistence, s.failure_below,
        s.max_faults, s.settle_time, TESTS.index(s.test), s.glr_threshold, s.window_time, s.nuisance_time,
        s.model_error, s.residual_floor, s.verify_time,
    )  # fmt: skip


def detector_model(vehicle):
    """What detector_step takes of the vehicle: (mass, g, J, B, scale, lo, hi, tau, rate damping
    kd4..kd6), B the wrench of a unit force on each rotor (thrust, Mx, My, Mz rows), normalised:
    thrust by m g, moments by m g times the arm."""
    geo = vehicle.geometry
    n = geo.count
    m, g = vehicle.mass, vehicle.gravity
    cols = [geo.wrench(geo.virtual(tuple(1.0 if j == i else 0.0 for j in range(n)))) for i in range(n)]
    arm = max(math.hypot(r.position[0], r.position[1]) for r in geo.rotors) or 1.0
    scale = (1.0 / (m * g), *(1.0 / (m * g * arm),) * 3)
    B = tuple(tuple(cols[i][row] * scale[row] for i in range(n)) for row in range(4))
    lo, hi = geo.thrust_limits()
    damping = tuple(vehicle.drag[3:6]) if vehicle.drag else (0.0, 0.0, 0.0)
    return (m, g, vehicle.inertia, B, scale, lo, hi, tuple(r.time_constant for r in geo.rotors), damping)
