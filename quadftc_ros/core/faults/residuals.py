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

# The residual test's rows (buffer 16, 4 x 11 per row of the regression): noise variance, slow
# offset (per unit thrust), its information and data, the window's nuisance information and data,
# samples of the variance, the residual's square, and the nuisance sums weighted by the change
# factor rho^age (information rho^a and rho^2a, data rho^a); per rotor (buffer 17, n x 16):
# window sums of the rotor's column x nuisance, x residual, squared, and x nuisance rho^age (4 rows
# each); per rotor (buffer 18, n x 2): statistic and loss estimate.
VAR, OFS, OFS_A, OFS_C, NU_A, NU_C, NVAR, EE, NU_AZ, NU_ZZ, NU_CZ = range(11)
CHANGE_TIME = 0.5  # time constant of the nuisance's change within the window, in windows (glr_statistics)
G_STAT, G_LOSS = 0, 1
# The slower test (buffer 19, n x 16: per row, window sums of the rotor's modelled thrust f against
# itself, 1, the row's nuisance regressor, the residual; buffer 20, 4 x 7: per row, window sums of
# 1, the nuisance regressor, its square, the residual, nuisance x residual, the residual squared,
# and of the unweighted count;
# buffer 21, n x 5: per rotor, statistic, x, c, since when it beats the declared rotor, the standard
# error of x). The sums start when a rotor is declared (detector_step runs the test only then):
# the fit's model (a rotor's thrust off since the window began) does not hold across the onset.
V_STAT, V_X, V_C, V_SINCE, V_X_SD = range(5)


def glr_statistics(buffers, settled, warm, dt, window, nuisance, floor, error, freeze, scale, y, drift):
    """The residual test's statistics (module docstring): per rotor, the log-likelihood ratio of
    "rotor i delivers (1 - d) of its modelled thrust since recently" against "healthy", in the
    window, after what mass and inertia errors explain (fast nuisance) and the slow offsets.
    y: the regression's rows; drift: the gyroscopic and damping moments in them (filtered).

    The fast nuisance may change within the window (a payload taken on): a row's coefficient of
    its regressor at age a is u + (v - u) rho^a, u the older value and v the newer, both within
    the model_error bounds (u = v: a constant error), rho's time constant CHANGE_TIME windows."""
    rows, rot, stat, phis, est = buffers[16], buffers[17], buffers[18], buffers[15], buffers[3]
    n = len(est)
    ys = (y[0] * scale[0], y[1] * scale[1], y[2] * scale[2], y[3] * scale[3])
    thrust = 0.0
    for i in range(n):
        thrust += phis[0][i]
    lw = math.exp(-dt / window)
    ln = math.exp(-dt / nuisance)
    rho = math.exp(-dt / (CHANGE_TIME * window))
    # a true mass or inertia (1 + u) times the model's leaves -u / (1 + u) of the row's regressor
    lo, hi = -error / (1.0 + error), error / (1.0 - error)
    # per row: the raw residual, the residual less the slow offset, the nuisance regressor and the
    # weight (tuples, not lists: compiled, a list is allocated and freed on every step)
    t0 = _row_terms(rows, phis, 0, ys, thrust, drift, scale, floor, hi)
    t1 = _row_terms(rows, phis, 1, ys, thrust, drift, scale, floor, hi)
    t2 = _row_terms(rows, phis, 2, ys, thrust, drift, scale, floor, hi)
    t3 = _row_terms(rows, phis, 3, ys, thrust, drift, scale, floor, hi)
    raw, e = (t0[0], t1[0], t2[0], t3[0]), (t0[1], t1[1], t2[1], t3[1])
    psi, inv = (t0[2], t1[2], t2[2], t3[2]), (t0[3], t1[3], t2[3], t3[3])
    if not settled:  # the slow offsets from the start, the noise level once the start's transient is over
        if warm:
            k = rows[0][NVAR]
            for r in range(4):
                rows[r][VAR] = (rows[r][VAR] * k + e[r] * e[r]) / (k + 1.0)
            rows[0][NVAR] = k + 1.0
        _offsets(rows, ln, thrust, raw)
        return
    gmax = 0.0
    sse0 = 0.0  # the window's misfit with the nuisance alone (bounded), whitened
    for r in range(4):
        row = rows[r]
        pp = psi[r] * psi[r] * inv[r]
        pe = psi[r] * e[r] * inv[r]
        row[NU_A] = lw * row[NU_A] + pp
        row[NU_AZ] = lw * rho * row[NU_AZ] + pp
        row[NU_ZZ] = lw * rho * rho * row[NU_ZZ] + pp
        row[NU_C] = lw * row[NU_C] + pe
        row[NU_CZ] = lw * rho * row[NU_CZ] + pe
        row[EE] = lw * row[EE] + e[r] * e[r] * inv[r]
    grams = (_gram(rows[0]), _gram(rows[1]), _gram(rows[2]), _gram(rows[3]))  # (once a step: the fits reuse them)
    for r in range(4):
        sse0 += _misfit(rows[r], grams[r], 0.0, 0.0, 0.0, 0.0, 0.0, lo, hi)
    for i in range(n):
        ri = rot[i]
        den = 0.0
        for r in range(4):
            w = phis[r][i]
            ri[r] = lw * ri[r] + w * psi[r] * inv[r]
            ri[4 + r] = lw * ri[4 + r] + w * e[r] * inv[r]
            ri[8 + r] = lw * ri[8 + r] + w * w * inv[r]
            ri[12 + r] = lw * rho * ri[12 + r] + w * psi[r] * inv[r]
            den += ri[8 + r]
        # rotor i's change x of delivered thrust and the bounded nuisance: alternating least squares
        # (ro, rn: the rotor's column against the older and the newer regressor)
        x = 0.0
        for _ in range(4):
            num = 0.0
            for r in range(4):
                row = rows[r]
                ro, rn = ri[r] - ri[12 + r], ri[12 + r]
                u, v = _nuisance(grams[r], row[NU_C] - row[NU_CZ] - x * ro, row[NU_CZ] - x * rn, lo, hi)
                num += ri[4 + r] - u * ro - v * rn
            x = num / den if den > 1e-300 else 0.0
        sse1 = 0.0
        for r in range(4):
            sse1 += _misfit(rows[r], grams[r], x, ri[r] - ri[12 + r], ri[12 + r], ri[4 + r], ri[8 + r], lo, hi)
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


def _row_terms(rows, phis, r, ys, thrust, drift, scale, floor, hi):
    """Row r's raw residual (ys less what healthy rotors would give), the residual less the slow
    offset, the fast nuisance regressor and the weight (glr_statistics)."""
    model_r = 0.0
    for i in range(len(phis[r])):
        model_r += phis[r][i]
    row = rows[r]
    raw = ys[r] - model_r
    e = raw - row[OFS] * thrust
    # fast nuisance regressors: a mass error scales the thrust row, an inertia error the
    # angular acceleration the model predicts (the rotors' moment and the offset's, less the
    # gyroscopic and damping moments): zero in steady flight, where a fault's residual is not
    psi = thrust if r == 0 else model_r + row[OFS] * thrust - drift[r - 1] * scale[r]
    f = floor * 10.0 if r == 0 else floor
    # (a moment row's spread grows with the predicted angular acceleration: what the two
    # coefficients leave of an inertia that changed within the window. From the model's
    # inertia to the bound's the coefficient steps by up to hi; a constant fit leaves half)
    spread = 0.0 if r == 0 else 0.5 * hi * psi
    return raw, e, psi, 1.0 / ((row[VAR] if row[VAR] > f * f else f * f) + spread * spread)


def _gram(row):
    """A row's nuisance information against the older and the newer regressor, psi (1 - rho^a)
    and psi rho^a: (older x older, older x newer, newer x newer), and psi x psi."""
    return row[NU_A] - 2.0 * row[NU_AZ] + row[NU_ZZ], row[NU_AZ] - row[NU_ZZ], row[NU_ZZ], row[NU_A]


def _misfit(row, gram, x, ro, rn, re, rr, lo, hi):
    """A row's whitened misfit in the window after the bounded nuisance and a rotor's change x:
    the rotor column's sums against the older and the newer regressor (ro, rn), the residual (re)
    and itself (rr); x = 0: the nuisance alone. gram: _gram(row)."""
    co, cn = row[NU_C] - row[NU_CZ] - x * ro, row[NU_CZ] - x * rn
    u, v = _nuisance(gram, co, cn, lo, hi)
    goo, gon, gnn = gram[0], gram[1], gram[2]
    # (co, cn hold the rotor's cross terms with the nuisance already)
    return row[EE] - 2.0 * x * re + x * x * rr - 2.0 * (u * co + v * cn) + u * u * goo + 2.0 * u * v * gon + v * v * gnn


def _nuisance(gram, co, cn, lo, hi):
    """A row's bounded nuisance coefficients (u older, v newer): the least-squares fit of the data
    co, cn on the older and the newer regressor (gram: _gram(row)) over the box [lo, hi]^2.
    Exact: the unconstrained minimum if inside, else the best of the four edges, each minimised
    along it; 0, 0 where the window holds no excitation."""
    if not gram[3] > 0.0:
        return 0.0, 0.0
    goo, gon, gnn = gram[0], gram[1], gram[2]
    det = goo * gnn - gon * gon
    if goo > 0.0 and gnn > 0.0 and det > 1e-12 * (goo * gnn):
        u = (gnn * co - gon * cn) / det
        v = (goo * cn - gon * co) / det
        if lo <= u <= hi and lo <= v <= hi:
            return u, v
    best, bu, bv = math.inf, 0.0, 0.0
    for k in range(4):
        b = lo if k % 2 == 0 else hi
        if k < 2:  # u at a bound, v along the edge
            u = b
            v = _clip((cn - gon * u) / gnn, lo, hi) if gnn > 0.0 else _clip(u, lo, hi)
        else:
            v = b
            u = _clip((co - gon * v) / goo, lo, hi) if goo > 0.0 else _clip(v, lo, hi)
        q = u * u * goo + 2.0 * u * v * gon + v * v * gnn - 2.0 * (u * co + v * cn)
        if q < best:
            best, bu, bv = q, u, v
    return bu, bv


def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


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
