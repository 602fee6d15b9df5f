"""Control allocation under rotor limits: virtual control u -> rotor thrust commands F.

Unlimited and healthy (the thesis): F = B_u^+ u, exactly ``Geometry.allocate``. With limits,
priorities in the manner of PX4's sequential desaturation (our own formulation):

1. thrust, roll and pitch: F_rp = B_u^+ (u1, u2, u3, 0). If it leaves the limits, shift every
   rotor along the pure-thrust direction d = B_u^+ (1, 0, 0, 0) by the smallest amount that fits;
   if no shift fits, scale roll and pitch down (bisection) until one does.
2. yaw is given up first: the largest fraction s of B_u^+ (0, 0, 0, u4) that still fits.
3. what is left outside the limits (an infeasible thrust demand) is clipped.

The result carries the achieved virtual control B_u F (what the vehicle will get if the rotors
are as assumed), the per-rotor saturation and the shortfall u - achieved, for the controller's
anti-windup and for /quadftc/saturation.

Known effectiveness (an annunciated fault, b_i per rotor): the allocation uses B_u diag(b), so
the wrench is redistributed over the healthy rotors. When b leaves B_u diag(b) without full rank
(a quadrotor that lost a rotor), yaw is given up: the allocation solves thrust, roll and pitch
only.
"""

from typing import NamedTuple

from ..errors import ParameterError
from ..vehicle.geometry import pseudo_inverse

EPS = 1e-12
ZERO4 = (0.0, 0.0, 0.0, 0.0)


TOL = 1e-12  # relative pivot below which A A^T counts as singular (float allocations)


class Allocation(NamedTuple):
    """thrust     rotor thrust commands, N (within the limits)
    achieved      virtual control they give on the assumed effectiveness, (N, u2, u3, u4)
    saturated     per rotor: at a limit
    shortfall     requested minus achieved virtual control
    yaw_scale     fraction of the requested yaw kept (1 = all)
    (a NamedTuple: one is made every control step)"""

    thrust: tuple
    achieved: tuple
    saturated: tuple
    shortfall: tuple
    yaw_scale: float = 1.0

    @property
    def any_saturated(self):
        return any(self.saturated)


class Allocator:
    """Allocation for one geometry; ``set_effectiveness`` tells it of known rotor faults."""

    def __init__(self, geometry):
        self.geometry = geometry
        lo, hi = geometry.thrust_limits()
        n = geometry.count
        self.lo = tuple(-float("inf") if x is None else x for x in lo)
        self.hi = tuple(float("inf") if x is None else x for x in hi)
        self.limited = geometry.limited
        self.effectiveness = (1.0,) * n
        self._m = [list(r) for r in geometry.allocation]  # N x 4
        self._yaw = True
        self._plain = not self.limited  # unlimited and healthy: the geometry's own allocation
        self._none_saturated = (False,) * n

    def set_effectiveness(self, b):
        """Allocate on B_u diag(b) from now on (b: one factor per rotor in [0, 1])."""
        b = tuple(float(x) for x in b)
        if len(b) != self.geometry.count or not all(0.0 <= x <= 1.0 for x in b):
            raise ParameterError(f"effectiveness: expected {self.geometry.count} values in [0, 1], got {list(b)}")
        self.effectiveness = b
        healthy = all(x == 1.0 for x in b)
        self._plain = healthy and not self.limited
        if healthy:
            self._m, self._yaw = [list(r) for r in self.geometry.allocation], True
            return
        rows = [[c * bi for c, bi in zip(row, b)] for row in self.geometry.unit]
        m = pseudo_inverse(rows, TOL)
        self._yaw = m is not None
        if m is None:  # no independent yaw left: thrust, roll and pitch only, yaw given up
            m3 = pseudo_inverse(rows[:3], TOL)
            if m3 is None:
                raise ParameterError(f"effectiveness {list(b)} leaves thrust, roll and pitch uncontrollable")
            m = [r + [0.0] for r in m3]
        self._m = m

    def _apply(self, u):
        return [sum(c * x for c, x in zip(row, u)) for row in self._m]

    def _fits(self, f):
        return all(lo - EPS <= x <= hi + EPS for x, lo, hi in zip(f, self.lo, self.hi))

    def _shift_interval(self, f, d):
        """[kmin, kmax] such that f + k d is within the limits (kmin > kmax: none)."""
        kmin, kmax = -float("inf"), float("inf")
        for x, di, lo, hi in zip(f, d, self.lo, self.hi):
            if abs(di) < EPS:
                if not lo - EPS <= x <= hi + EPS:
                    return 1.0, -1.0
                continue
            a, b = (lo - x) / di, (hi - x) / di
            if a > b:
                a, b = b, a
            kmin, kmax = max(kmin, a), min(kmax, b)
        return kmin, kmax

    def _shifted(self, f, d):
        kmin, kmax = self._shift_interval(f, d)
        if kmin > kmax:
            return None
        k = min(max(0.0, kmin), kmax)  # the smallest change of thrust that fits
        return [x + k * di for x, di in zip(f, d)]

    def allocate(self, u):
        """An Allocation for virtual control u (see the module docstring)."""
        geo = self.geometry
        if self._plain:
            return Allocation(geo._allocate(u), u, self._none_saturated, ZERO4)  # the thesis' path, bit for bit
        d = self._apply((1.0, 0.0, 0.0, 0.0))
        base = self._apply((u[0], 0.0, 0.0, 0.0))
        rp = self._apply((0.0, u[1], u[2], 0.0))
        yaw = self._apply((0.0, 0.0, 0.0, u[3])) if self._yaw else [0.0] * geo.count

        def with_rp(s):
            return [a + s * b for a, b in zip(base, rp)]

        f = self._shifted(with_rp(1.0), d)
        if f is None:  # roll and pitch do not fit at any thrust: keep the largest fraction that does
            lo_s, hi_s = 0.0, 1.0
            for _ in range(40):
                mid = 0.5 * (lo_s + hi_s)
                lo_s, hi_s = (mid, hi_s) if self._shifted(with_rp(mid), d) is not None else (lo_s, mid)
            f = self._shifted(with_rp(lo_s), d) or with_rp(lo_s)
        s_yaw = 1.0
        if not self._fits([a + b for a, b in zip(f, yaw)]):
            lo_s, hi_s = 0.0, 1.0
            for _ in range(40):
                mid = 0.5 * (lo_s + hi_s)
                lo_s, hi_s = (mid, hi_s) if self._fits([a + mid * b for a, b in zip(f, yaw)]) else (lo_s, mid)
            s_yaw = lo_s
        f = [a + s_yaw * b for a, b in zip(f, yaw)]
        out, sat = [], []
        for x, lo, hi, b in zip(f, self.lo, self.hi, self.effectiveness):
            c = min(max(x, lo), hi)
            out.append(c)
            sat.append(b > 0.0 and (c <= lo + 1e-9 or c >= hi - 1e-9))  # a failed rotor is not "saturated"
        applied = tuple(c * b for c, b in zip(out, self.effectiveness))
        achieved = geo.virtual(applied)
        return Allocation(tuple(out), achieved, tuple(sat), tuple(r - a for r, a in zip(u, achieved)), s_yaw)


def _solve(rows, rhs):
    """A least-squares-exact particular solution x of rows x = rhs (full row rank), or None."""
    m = pseudo_inverse(rows, TOL)
    if m is None:
        return None
    return [sum(c * r for c, r in zip(row, rhs)) for row in m]


def _null_basis(rows, n):
    """An orthonormal-ish basis (unit vectors) of the null space of ``rows`` (m x n), by
    elimination; one vector per free column."""
    a = [list(r) for r in rows]
    piv_cols, r = [], 0
    for c in range(n):
        if r == len(a):
            break
        p = max(range(r, len(a)), key=lambda i: abs(a[i][c]))
        if abs(a[p][c]) < 1e-12:
            continue
        a[r], a[p] = a[p], a[r]
        a[r] = [x / a[r][c] for x in a[r]]
        for i in range(len(a)):
            if i != r and a[i][c] != 0.0:
                f = a[i][c]
                a[i] = [x - f * y for x, y in zip(a[i], a[r])]
        piv_cols.append(c)
        r += 1
    basis = []
    for fc in (c for c in range(n) if c not in piv_cols):
        v = [0.0] * n
        v[fc] = 1.0
        for i, c in enumerate(piv_cols):
            v[c] = -a[i][fc]
        norm = sum(x * x for x in v) ** 0.5
        basis.append([x / norm for x in v])
    return basis


def _ternary_max(f, a, b, iters=100):
    """The maximiser of a concave function on [a, b]."""
    for _ in range(iters):
        m1, m2 = a + (b - a) / 3, b - (b - a) / 3
        if f(m1) < f(m2):
            a = m1
        else:
            b = m2
    return 0.5 * (a + b)


def hover_margin(geometry, effectiveness, weight, with_yaw=True):
    """Can the rotors hold a zero-moment hover (thrust ``weight`` N, no roll, pitch or -- with
    ``with_yaw`` -- yaw moment) inside their limits with effectiveness b? The attainable-set
    question: the hover is attainable when the largest margin by which every working rotor stays
    inside its limits, over all rotor thrusts that give that wrench, is >= 0. The margin is concave
    on the affine set of solutions; up to two spare degrees of freedom (a hexarotor with one rotor
    lost, with or without yaw) it is maximised by nested ternary searches.

    Returns (margin N, rotor thrusts); (None, None) beyond two spare degrees of freedom.
    """
    lo, hi = geometry.thrust_limits()
    live = [i for i, b in enumerate(effectiveness) if b > 0.0]
    rows = [[geometry.unit[k][i] * effectiveness[i] for i in live] for k in range(4 if with_yaw else 3)]
    rhs = [weight, 0.0, 0.0, 0.0][: len(rows)]
    x0 = _solve(rows, rhs)
    if x0 is None:
        return -float("inf"), None  # the remaining rotors cannot set these independently
    lo_l = [(-1e9 if lo[i] is None else lo[i]) for i in live]
    hi_l = [(1e9 if hi[i] is None else hi[i]) for i in live]

    def margin(x):
        return min(min(xi - a, b - xi) for xi, a, b in zip(x, lo_l, hi_l))

    basis = _null_basis(rows, len(live))
    if len(basis) > 2:
        return None, None
    span = 4 * (max(abs(b - a) for a, b in zip(lo_l, hi_l)) + max(abs(x) for x in x0) + 1.0)

    def point(coeffs):
        return [p + sum(c * v[i] for c, v in zip(coeffs, basis)) for i, p in enumerate(x0)]

    if len(basis) == 0:
        x = x0
    elif len(basis) == 1:
        x = point([_ternary_max(lambda s1: margin(point([s1])), -span, span)])
    else:

        def best_s2(s1):
            return _ternary_max(lambda s2: margin(point([s1, s2])), -span, span, 60)

        s1 = _ternary_max(lambda s: margin(point([s, best_s2(s)])), -span, span, 60)
        x = point([s1, best_s2(s1)])
    full = [0.0] * geometry.count
    for i, xi in zip(live, x):
        full[i] = xi
    return margin(x), tuple(full)
