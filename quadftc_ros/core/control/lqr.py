"""A discrete LQR in plain Python for set-up time (the spin recovery's gain schedule): small dense
matrices as lists of rows, the zero-order-hold discretisation by a matrix exponential, and the
Riccati equation by the structure-preserving doubling algorithm. No numpy: the core has none."""

import math


def _mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))] for i in range(len(a))]


def _add(a, b, s=1.0):
    return [[a[i][j] + s * b[i][j] for j in range(len(a[0]))] for i in range(len(a))]


def _t(a):
    return [list(r) for r in zip(*a)]


def eye(n, s=1.0):
    return [[s if i == j else 0.0 for j in range(n)] for i in range(n)]


def _inv(a):
    """Gauss-Jordan with partial pivoting (the matrices here are small and well conditioned)."""
    n = len(a)
    m = [list(r) + e for r, e in zip(a, eye(n))]
    for c in range(n):
        p = max(range(c, n), key=lambda i: abs(m[i][c]))
        m[c], m[p] = m[p], m[c]
        pivot = m[c][c]
        m[c] = [x / pivot for x in m[c]]
        for i in range(n):
            if i != c and m[i][c] != 0.0:
                f = m[i][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[c])]
    return [r[n:] for r in m]


def _expm(a):
    """exp(a) by scaling and squaring a Taylor series."""
    norm = max(sum(abs(x) for x in r) for r in a)
    k = max(0, math.ceil(math.log2(norm)) + 1) if norm > 0.5 else 0
    s = [[x / 2.0**k for x in r] for r in a]
    out, term = eye(len(a)), eye(len(a))
    for i in range(1, 20):
        term = [[x / i for x in r] for r in _mul(term, s)]
        out = _add(out, term)
    for _ in range(k):
        out = _mul(out, out)
    return out


def discretise(a, b, dt):
    """(A_d, B_d) of dx/dt = a x + b u with u held over dt (the augmented matrix exponential)."""
    n, m = len(a), len(b[0])
    aug = [list(a[i]) + list(b[i]) for i in range(n)] + [[0.0] * (n + m) for _ in range(m)]
    e = _expm([[x * dt for x in r] for r in aug])
    return [r[:n] for r in e[:n]], [r[n:] for r in e[:n]]


def dlqr(a, b, q, r, iterations=60):
    """The discrete LQR gain K (u = -K x) and the Riccati solution X, by the structure-preserving
    doubling algorithm (quadratic convergence)."""
    n = len(a)
    ak, gk, hk = a, _mul(_mul(b, _inv(r)), _t(b)), q
    for _ in range(iterations):
        w = _inv(_add(eye(n), _mul(gk, hk)))
        a_next = _mul(_mul(ak, w), ak)
        g_next = _add(gk, _mul(_mul(_mul(ak, w), gk), _t(ak)))
        h_next = _add(hk, _mul(_mul(_mul(_t(ak), hk), w), ak))
        done = max(abs(x - y) for r1, r2 in zip(h_next, hk) for x, y in zip(r1, r2)) <= 1e-12 * (
            1.0 + max(abs(x) for row in h_next for x in row)
        )
        ak, gk, hk = a_next, g_next, h_next
        if done:
            break
    x = hk
    btx = _mul(_t(b), x)
    k = _mul(_inv(_add(r, _mul(btx, b))), _mul(btx, a))
    return k, x
