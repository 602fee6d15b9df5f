"""The residual test of the fault detector (core/faults/detection.py, whose docstring says what it
decides and why): per step, the regression's rows less what healthy rotors would give, whitened by
their noise level, and per rotor the generalised log-likelihood ratio of "rotor i delivers (1 - d)
of its modelled thrust" against "healthy" over an exponential window, with the mass and inertia
errors (bounded by ``model_error``) and the slow centre-of-gravity offsets fitted alongside; and,
once a rotor is declared, the slower fit of each rotor's thrust as x times its modelled thrust
plus a constant that re-isolates the verdict and tells a stuck rotor from a loss. The functions
update the detector's buffers in place (the layout below); detection.py decides from them.
"""

import math

# The residual test's rows (buffer 16, 4 x 8 per row of the regression): noise variance, slow offset
# (per unit thrust), its information and data, the window's nuisance information and data, samples
# of the variance, the residual's square; per rotor (buffer 17, n x 12): window sums of the rotor's
# column x nuisance, x residual, squared (4 rows each); per rotor (buffer 18, n x 2): statistic and
# loss estimate.
VAR, OFS, OFS_A, OFS_C, NU_A, NU_C, NVAR, EE = range(8)
G_STAT, G_LOSS = 0, 1
# The slower test (buffer 19, n x 16: per row, window sums of the rotor's modelled thrust f against
# itself, 1, the row's nuisance regressor, the residual; buffer 20, 4 x 7: per row, window sums of
# 1, the nuisance regressor, its square, the residual, nuisance x residual, the residual squared,
# and of the unweighted count;
# buffer 21, n x 5: per rotor, statistic, x, c, since when it beats the declared rotor, the standard
# error of x). The sums start when a rotor is declared (detector_step runs the test only then):
# the fit's model (a rotor's thrust off since the window began) does not hold across the onset.
V_STAT, V_X, V_C, V_SINCE, V_X_SD = range(5)
MANOEUVRE_SPREAD = 0.1  # residual spread per unit predicted moment on the moment rows (see glr_statistics)


def glr_statistics(buffers, settled, warm, dt, window, nuisance, floor, error, freeze, scale, y, drift):
    """The residual test's statistics (module docstring): per rotor, the log-likelihood ratio of
    "rotor i delivers (1 - d) of its modelled thrust since recently" against "healthy", in the
    window, after what mass and inertia errors explain (fast nuisance) and the slow offsets.
    y: the regression's rows; drift: the gyroscopic and damping moments in them (filtered)."""
    rows, rot, stat, phis, est = buffers[16], buffers[17], buffers[18], buffers[15], buffers[3]
    n = len(est)
    ys = (y[0] * scale[0], y[1] * scale[1], y[2] * scale[2], y[3] * scale[3])
    thrust = 0.0
    for i in range(n):
        thrust += phis[0][i]
    lw = math.exp(-dt / window)
    ln = math.exp(-dt / nuisance)
    e = [0.0, 0.0, 0.0, 0.0]
    raw = [0.0, 0.0, 0.0, 0.0]
    psi = [0.0, 0.0, 0.0, 0.0]
    inv = [0.0, 0.0, 0.0, 0.0]
    for r in range(4):
        model_r = 0.0
        for i in range(n):
            model_r += phis[r][i]
        raw[r] = ys[r] - model_r
        e[r] = raw[r] - rows[r][OFS] * thrust
        # fast nuisance regressors: a mass error scales the thrust row, an inertia error the
        # angular acceleration the model predicts (the rotors' moment and the offset's, less the
        # gyroscopic and damping moments): zero in steady flight, where a fault's residual is not
        psi[r] = thrust if r == 0 else model_r + rows[r][OFS] * thrust - drift[r - 1] * scale[r]
        f = floor * 10.0 if r == 0 else floor
        # (a moment row's spread grows with the predicted angular acceleration: an inertia that
        # changes within the window, a payload taken on mid-manoeuvre, is no constant error)
        spread = 0.0 if r == 0 else MANOEUVRE_SPREAD * psi[r]
        inv[r] = 1.0 / ((rows[r][VAR] if rows[r][VAR] > f * f else f * f) + spread * spread)
    if not settled:  # the slow offsets from the start, the noise level once the start's transient is over
        if warm:
            k = rows[0][NVAR]
            for r in range(4):
                rows[r][VAR] = (rows[r][VAR] * k + e[r] * e[r]) / (k + 1.0)
            rows[0][NVAR] = k + 1.0
        _offsets(rows, ln, thrust, raw)
        return
    # a true mass or inertia (1 + u) times the model's leaves -u / (1 + u) of the row's regressor
    lo, hi = -error / (1.0 + error), error / (1.0 - error)
    gmax = 0.0
    sse0 = 0.0  # the window's misfit with the nuisance alone (bounded), whitened
    for r in range(4):
        rows[r][NU_A] = lw * rows[r][NU_A] + psi[r] * psi[r] * inv[r]
        rows[r][NU_C] = lw * rows[r][NU_C] + psi[r] * e[r] * inv[r]
        rows[r][EE] = lw * rows[r][EE] + e[r] * e[r] * inv[r]
        th = _nuisance(rows[r], rows[r][NU_C], lo, hi)
        sse0 += rows[r][EE] - 2.0 * th * rows[r][NU_C] + th * th * rows[r][NU_A]
    for i in range(n):
        ri = rot[i]
        den = 0.0
        for r in range(4):
            w = phis[r][i]
            ri[r] = lw * ri[r] + w * psi[r] * inv[r]
            ri[4 + r] = lw * ri[4 + r] + w * e[r] * inv[r]
            ri[8 + r] = lw * ri[8 + r] + w * w * inv[r]
            den += ri[8 + r]
        # rotor i's change x of delivered thrust and the bounded nuisance: alternating least squares
        x = 0.0
        for _ in range(4):
            num = 0.0
            for r in range(4):
                num += ri[4 + r] - _nuisance(rows[r], rows[r][NU_C] - x * ri[r], lo, hi) * ri[r]
            x = num / den if den > 1e-300 else 0.0
        sse1 = 0.0
        for r in range(4):
            a = rows[r][NU_A]
            th = _nuisance(rows[r], rows[r][NU_C] - x * ri[r], lo, hi)
            sse1 += rows[r][EE] - 2.0 * x * ri[4 + r] - 2.0 * th * rows[r][NU_C]
            sse1 += x * x * ri[8 + r] + 2.0 * x * th * ri[r] + th * th * a
        g = sse0 - sse1
        g = g if g > 0.0 else 0.0
        stat[i][G_STAT] = g
        stat[i][G_LOSS] = -x
        est[i] = 1.0 + x
        gmax = g if g > gmax else gmax
    if gmax < freeze:  # nothing suspected: the slow parts follow
        _offsets(rows, ln, thrust, raw)
        for r in range(4):
            rows[r][VAR] = ln * rows[r][VAR] + (1.0 - ln) * e[r] * e[r]


def _nuisance(row, c, lo, hi):
    """A row's bounded nuisance coefficient: its least-squares value c / NU_A, clipped to [lo, hi]
    (0 where the window holds no excitation)."""
    a = row[NU_A]
    if not a > 0.0:
        return 0.0
    v = c / a
    return lo if v < lo else (hi if v > hi else v)


def _offsets(rows, ln, thrust, raw):
    """The slow offsets of the moment rows per unit thrust (a centre of gravity off the rotors'
    centre: its moment grows with thrust), least squares with forgetting."""
    for r in range(1, 4):
        rows[r][OFS_A] = ln * rows[r][OFS_A] + thrust * thrust
        rows[r][OFS_C] = ln * rows[r][OFS_C] + thrust * raw[r]
        rows[r][OFS] = rows[r][OFS_C] / rows[r][OFS_A] if rows[r][OFS_A] > 0.0 else 0.0


def verify_statistics(buffers, dt, memory, floor, B, scale, y):
    """The slower test (module docstring): per rotor i, over an exponential window of ``memory``,
    the whitened least-squares fit of the residuals by rotor i's thrust off by x times what it is
    commanded plus a constant c (along its column of B), with a free nuisance per row (the thrust
    row in proportion to thrust: a mass error; a constant on each moment row: a centre of gravity).
    Its statistic is the misfit the fit removes (h' G^-1 h over the two parameters, the nuisance
    projected out)."""
    rows, phis, ff, vr, vs, vst = buffers[16], buffers[15], buffers[7], buffers[19], buffers[20], buffers[21]
    n = len(ff)
    lam = math.exp(-dt / memory)
    thrust = 0.0
    for i in range(n):
        thrust += phis[0][i]
    for r in range(4):
        model_r = 0.0
        for i in range(n):
            model_r += phis[r][i]
        e = y[r] * scale[r] - model_r
        f = floor * 10.0 if r == 0 else floor
        w = 1.0 / (rows[r][VAR] if rows[r][VAR] > f * f else f * f)
        nu = thrust if r == 0 else 1.0
        v = vs[r]
        v[0] = lam * v[0] + w
        v[1] = lam * v[1] + w * nu
        v[2] = lam * v[2] + w * nu * nu
        v[3] = lam * v[3] + w * e
        v[4] = lam * v[4] + w * nu * e
        v[5] = lam * v[5] + w * e * e
        v[6] = lam * v[6] + 1.0
        for i in range(n):
            q = vr[i]
            k = 4 * r
            q[k] = lam * q[k] + w * ff[i] * ff[i]
            q[k + 1] = lam * q[k + 1] + w * ff[i]
            q[k + 2] = lam * q[k + 2] + w * ff[i] * nu
            q[k + 3] = lam * q[k + 3] + w * ff[i] * e
    for i in range(n):
        q = vr[i]
        g00 = g01 = g11 = h0 = h1 = 0.0
        for r in range(4):
            v, k, bi = vs[r], 4 * r, B[r][i]
            # the row's regressors a = B f (for x) and b = B (for c), the nuisance projected out
            p = 1.0 / v[2] if v[2] > 0.0 else 0.0
            fa, fb = bi * q[k + 2], bi * v[1]  # (nuisance . a, nuisance . b)
            g00 += bi * bi * q[k] - fa * fa * p
            g01 += bi * bi * q[k + 1] - fa * fb * p
            g11 += bi * bi * v[0] - fb * fb * p
            h0 += bi * q[k + 3] - fa * v[4] * p
            h1 += bi * v[3] - fb * v[4] * p
        det = g00 * g11 - g01 * g01
        st = vst[i]
        if g00 > 0.0 and g11 > 0.0 and det > 1e-12 * (g00 * g11):
            x = (g11 * h0 - g01 * h1) / det
            c = (g00 * h1 - g01 * h0) / det
            st[V_STAT], st[V_X], st[V_C], st[V_X_SD] = x * h0 + c * h1, x, c, math.sqrt(g11 / det)
        else:
            st[V_STAT], st[V_X], st[V_C], st[V_X_SD] = 0.0, 0.0, 0.0, math.inf
