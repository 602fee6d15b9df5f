"""Control allocation under rotor limits: virtual control u -> rotor thrust commands F.

Unlimited and healthy (the thesis): F = B_u^+ u, exactly ``Geometry.allocate``. With limits,
priorities in the manner of PX4's sequential desaturation (our own formulation):

1. thrust, roll and pitch: F_rp = B_u^+ (u1, u2, u3, 0). If it leaves the limits, shift every
   rotor along the pure-thrust direction d = B_u^+ (1, 0, 0, 0) by the smallest amount that fits.
2. yaw is given up first: the largest fraction s of B_u^+ (0, 0, 0, u4) that still fits.
   When F_rp itself leaves the limits, its zero yaw moment is given up before thrust, roll and
   pitch are: F = F_rp + c y + k d with y = B_u^+ (0, 0, 0, 1) (a yaw moment c, nothing else) and
   c the yaw moment nearest u4 that needs no thrust shift k, else the one that needs the least.
   This keeps a hexarotor that lost a rotor in the air: its zero-yaw hover lies outside or on the
   edge of the attainable set (the opposite rotor at 0 N, or above its limit), a hover with some
   yaw moment inside it (0.8 N of margin on the flight hexa_x and hexa_ppnnpn).
   Only if no c fits at any thrust are roll and pitch scaled down: to the largest fraction that
   fits at some yaw moment (bisection).
3. what is left outside the limits (an infeasible thrust demand) is clipped.

The result carries the achieved virtual control B_u F (what the vehicle will get if the rotors
are as assumed), the per-rotor saturation and the shortfall u - achieved, for the controller's
anti-windup and for /quadftc/saturation.

Known effectiveness (an annunciated fault, b_i per rotor): the allocation uses B_u diag(b), so
the wrench is redistributed over the healthy rotors. When b leaves B_u diag(b) without full rank
(a quadrotor that lost a rotor), yaw is given up: the allocation solves thrust, roll and pitch
only.
"""

import math
from typing import NamedTuple

from ..errors import ParameterError
from ..vehicle.geometry import allocate_into, pseudo_inverse, pseudo_inverse_into, virtual

EPS = 1e-12
TOL = 1e-12  # relative pivot below which A A^T counts as singular (float allocations)
FULL, YAW_GIVEN_UP, UNCONTROLLABLE = 1, 0, -1  # what allocation_matrix could keep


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


def allocation_matrix(unit, b, rows, g, inv, out):
    """The allocation on B_u diag(b) into out (n x 4): its pseudo-inverse (FULL), or, when b leaves
    it without full rank (a quadrotor that lost a rotor), that of thrust, roll and pitch alone with
    a zero yaw column (YAW_GIVEN_UP); UNCONTROLLABLE when not even those can be set. rows: 4 x n,
    g and inv: 4 x 4 work."""
    n = len(b)
    for k in range(4):
        for i in range(n):
            rows[k][i] = unit[k][i] * b[i]
    if pseudo_inverse_into(rows, 4, n, TOL, 0.0, 1.0, g, inv, out):
        return FULL
    if not pseudo_inverse_into(rows, 3, n, TOL, 0.0, 1.0, g, inv, out):
        return UNCONTROLLABLE
    for i in range(n):
        out[i][3] = 0.0
    return YAW_GIVEN_UP


def _times(m, u0, u1, u2, u3, out):
    # sum(c * x for c, x in zip(row, u)) of each row of the n x 4 matrix m
    for i in range(len(out)):
        row = m[i]
        out[i] = 0.0 + row[0] * u0 + row[1] * u1 + row[2] * u2 + row[3] * u3


def _fits(f, lo, hi):
    for i in range(len(f)):
        if not lo[i] - EPS <= f[i] <= hi[i] + EPS:
            return False
    return True


def _shifted(f, d, lo, hi, out):
    """f moved along d by the smallest amount that puts it within the limits, into out; False when
    no shift does."""
    kmin, kmax = -math.inf, math.inf
    for i in range(len(f)):
        x, di = f[i], d[i]
        if abs(di) < EPS:
            if not lo[i] - EPS <= x <= hi[i] + EPS:
                return False
            continue
        a, b = (lo[i] - x) / di, (hi[i] - x) / di
        if a > b:
            a, b = b, a
        kmin = a if a > kmin else kmin
        kmax = b if b < kmax else kmax
    if kmin > kmax:
        return False
    k = kmin if kmin > 0.0 else 0.0  # the smallest change of thrust that fits: min(max(0, kmin), kmax)
    k = kmax if kmax < k else k
    for i in range(len(f)):
        out[i] = f[i] + k * d[i]
    return True


def _with_rp(base, rp, s, out):
    for i in range(len(out)):
        out[i] = base[i] + s * rp[i]
    return out


def _yaw_interval(base, rp, s, y, lo, hi):
    """The yaw moments c for which base + s rp + c y is within the limits as it is (no thrust
    change): (c_lo, c_hi), empty when c_lo > c_hi."""
    c_lo, c_hi = -math.inf, math.inf
    for i in range(len(base)):
        x, yi = base[i] + s * rp[i], y[i]
        if abs(yi) < EPS:
            if not lo[i] - EPS <= x <= hi[i] + EPS:
                return math.inf, -math.inf
            continue
        a, b = (lo[i] - x) / yi, (hi[i] - x) / yi
        if a > b:
            a, b = b, a
        c_lo = a if a > c_lo else c_lo
        c_hi = b if b < c_hi else c_hi
    return c_lo, c_hi


FEAS = 1e-9  # N: how far outside a limit a vertex of the (c, k) polygon may lie by rounding


def _vertex_fits(x, y, d, lo, hi, c, k):
    for i in range(len(x)):
        v = x[i] + c * y[i] + k * d[i]
        if v < lo[i] - FEAS or v > hi[i] + FEAS:
            return False
    return True


def _least_shift(x, y, d, lo, hi):
    """The least thrust shift |k| for which x + c y + k d is within the limits at some yaw moment c:
    (c, k, True) at a vertex of the feasible polygon in (c, k) (a linear programme in two
    variables, so its optimum is a vertex: two rotors at a limit), (0, 0, False) when the polygon
    is empty."""
    best_c, best_k, found = 0.0, 0.0, False
    n = len(x)
    for i in range(n):
        for j in range(i + 1, n):
            det = y[i] * d[j] - y[j] * d[i]
            if abs(det) < EPS:
                continue
            for li in (lo[i], hi[i]):
                ri = li - x[i]
                for lj in (lo[j], hi[j]):
                    rj = lj - x[j]
                    c = (ri * d[j] - rj * d[i]) / det
                    k = (y[i] * rj - y[j] * ri) / det
                    if (not found or abs(k) < abs(best_k)) and _vertex_fits(x, y, d, lo, hi, c, k):
                        best_c, best_k, found = c, k, True
    return best_c, best_k, found


def _yaw_moment(base, rp, s, y, d, lo, hi, u3, x):
    """Step 2's second case (module docstring) at a fraction s of roll and pitch: the yaw moment c
    and thrust shift k for base + s rp + c y + k d, and whether they fit. Thrust comes before yaw:
    c nearest u3 among those that need no thrust change, else among those that need the least.
    x: work (n)."""
    c_lo, c_hi = _yaw_interval(base, rp, s, y, lo, hi)
    if c_lo <= c_hi:
        c = c_lo if c_lo > u3 else u3  # min(max(u3, c_lo), c_hi)
        return (c_hi if c_hi < c else c), 0.0, True
    for i in range(len(x)):
        x[i] = base[i] + s * rp[i]
    c, k, found = _least_shift(x, y, d, lo, hi)
    if not found:
        return c, k, False
    # the yaw moments that fit at that shift: more than the vertex's when an edge lies along it
    for i in range(len(x)):
        x[i] = base[i] + s * rp[i] + k * d[i]
    c_lo, c_hi = _yaw_interval(x, rp, 0.0, y, lo, hi)
    if c_lo <= c_hi:
        c = c_lo if c_lo > u3 else u3
        c = c_hi if c_hi < c else c
    return c, k, True


def _given_up_yaw(base, rp, y, d, lo, hi, u3, tmp, f):
    """Roll and pitch before the zero yaw moment (step 2's second case), into f: the largest fraction
    of roll and pitch that fits at some yaw moment and thrust (bisection), at the yaw moment it
    needs nearest u3. Returns that yaw moment."""
    c, k, fits = _yaw_moment(base, rp, 1.0, y, d, lo, hi, u3, tmp)
    s = 1.0
    if not fits:
        lo_s, hi_s = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo_s + hi_s)
            if _yaw_moment(base, rp, mid, y, d, lo, hi, u3, tmp)[2]:
                lo_s = mid
            else:
                hi_s = mid
        s = lo_s
        c, k, fits = _yaw_moment(base, rp, s, y, d, lo, hi, u3, tmp)
    for i in range(len(tmp)):
        tmp[i] = base[i] + s * rp[i] + c * y[i]
    if not _shifted(tmp, d, lo, hi, f):  # on the polygon's edge, rounding may leave no interval
        for i in range(len(tmp)):
            f[i] = tmp[i] + k * d[i]
    return c


def _finish(f, yaw, s_yaw, known, lo, hi, out, saturated):
    """out = f + s_yaw yaw clipped to the limits; saturated: whether each working rotor is at one."""
    for i in range(len(out)):
        x = f[i] + s_yaw * yaw[i]
        c = lo[i] if lo[i] > x else x  # min(max(x, lo), hi)
        c = hi[i] if hi[i] < c else c
        out[i] = c
        saturated[i] = known[i] > 0.0 and (c <= lo[i] + 1e-9 or c >= hi[i] - 1e-9)


def _kept(c, u3):
    """The fraction of the requested yaw moment u3 that the moment c keeps (0 when c opposes it)."""
    if c == u3:
        return 1.0
    if u3 == 0.0:
        return 0.0
    r = c / u3
    return 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)


def _scaled_roll_pitch(base, rp, d, lo, hi, tmp, f):
    """Roll and pitch do not fit at any thrust: the largest fraction of them that does, into f."""
    lo_s, hi_s = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo_s + hi_s)
        if _shifted(_with_rp(base, rp, mid, tmp), d, lo, hi, f):
            lo_s = mid
        else:
            hi_s = mid
    if not _shifted(_with_rp(base, rp, lo_s, tmp), d, lo, hi, f):
        _with_rp(base, rp, lo_s, f)


def allocate(u, m, yaw_kept, known, lo, hi, work, out, saturated):
    """Rotor thrust commands for virtual control u on the limits lo, hi (see the module docstring)
    into out, and whether each is at a limit into saturated (a failed rotor, known 0, is not).
    m: the allocation (n x 4) on the known effectiveness; work: 6 x n. Returns the fraction of the
    yaw kept."""
    n = len(out)
    d, base, rp, yaw, f, tmp = work[0], work[1], work[2], work[3], work[4], work[5]
    _times(m, 1.0, 0.0, 0.0, 0.0, d)
    _times(m, u[0], 0.0, 0.0, 0.0, base)
    _times(m, 0.0, u[1], u[2], 0.0, rp)
    if yaw_kept:
        _times(m, 0.0, 0.0, 0.0, u[3], yaw)
    else:
        for i in range(n):
            yaw[i] = 0.0
    if yaw_kept and not _fits(_with_rp(base, rp, 1.0, tmp), lo, hi):
        # give up the zero yaw moment before thrust, roll and pitch (step 2's second case)
        _times(m, 0.0, 0.0, 0.0, 1.0, yaw)  # y: a unit of yaw moment and nothing else
        c = _given_up_yaw(base, rp, yaw, d, lo, hi, u[3], tmp, f)
        _finish(f, yaw, 0.0, known, lo, hi, out, saturated)
        return _kept(c, u[3])
    if not _shifted(_with_rp(base, rp, 1.0, tmp), d, lo, hi, f):
        _scaled_roll_pitch(base, rp, d, lo, hi, tmp, f)
    for i in range(n):
        tmp[i] = f[i] + yaw[i]
    s_yaw = 1.0
    if not _fits(tmp, lo, hi):  # yaw is given up first: the largest fraction that fits
        lo_s, hi_s = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo_s + hi_s)
            for i in range(n):
                tmp[i] = f[i] + mid * yaw[i]
            if _fits(tmp, lo, hi):
                lo_s = mid
            else:
                hi_s = mid
        s_yaw = lo_s
    _finish(f, yaw, s_yaw, known, lo, hi, out, saturated)
    return s_yaw


class Allocator:
    """Allocation for one geometry; ``set_effectiveness`` tells it of known rotor faults."""

    def __init__(self, geometry):
        self.geometry = geometry
        n = geometry.count
        self.lo, self.hi = geometry.thrust_limits()
        self.limited = geometry.limited
        self.effectiveness = (1.0,) * n
        self._m = geometry.allocation  # N x 4
        self._yaw = True
        self._plain = not self.limited  # unlimited and healthy: the geometry's own allocation
        self._none_saturated = (False,) * n
        self._work = [[0.0] * n for _ in range(6)]
        self._zero4 = (0.0, 0.0, 0.0, 0.0)
        self._out = [0.0] * n
        self.stuck = None  # {rotor index: N} of rotors known to deliver a constant thrust
        self._stuck_wrench = None

    @property
    def matrix(self):
        """The allocation in use (n x 4) and whether it keeps yaw."""
        return self._m, self._yaw

    def set_effectiveness(self, b):
        """Allocate on B_u diag(b) from now on (b: one factor per rotor in [0, 1])."""
        b = tuple(float(x) for x in b)
        n = self.geometry.count
        if len(b) != n or not all(0.0 <= x <= 1.0 for x in b):
            raise ParameterError(f"effectiveness: expected {n} values in [0, 1], got {list(b)}")
        healthy = all(x == 1.0 for x in b)
        if healthy:
            m, kept = self.geometry.allocation, FULL
        else:
            m = [[0.0] * 4 for _ in range(n)]
            work = [[0.0] * n for _ in range(4)], [[0.0] * 4 for _ in range(4)], [[0.0] * 4 for _ in range(4)]
            kept = allocation_matrix(self.geometry.unit, b, *work, m)
            if kept == UNCONTROLLABLE:
                raise ParameterError(f"effectiveness {list(b)} leaves thrust, roll and pitch uncontrollable")
        self.effectiveness = b
        self._plain = healthy and not self.limited
        self._m, self._yaw = m, kept == FULL

    def set_stuck(self, stuck):
        """``stuck``: {rotor index: thrust N} of rotors known to deliver that thrust whatever they are
        commanded (None: none). Their effectiveness must be 0 here (unusable); their wrench is
        taken off what the other rotors must give, and counted in what is achieved."""
        if stuck and any(self.effectiveness[i] != 0.0 for i in stuck):
            raise ParameterError("a rotor known stuck must have effectiveness 0 in the allocation")
        self.stuck = dict(stuck) if stuck else None
        self._stuck_wrench = None
        if self.stuck:
            f = [self.stuck.get(i, 0.0) for i in range(self.geometry.count)]
            self._stuck_wrench = virtual(self.geometry.unit, f)

    def allocate(self, u):
        """An Allocation for virtual control u (see the module docstring)."""
        if self._stuck_wrench is not None:
            return self._around_stuck(u)
        return self._allocate(u)

    def _allocate(self, u):
        geo = self.geometry
        n = geo.count
        if self._plain:  # the thesis' path: B_u^+ u (an Allocation, made as a tuple is: every step)
            return tuple.__new__(
                Allocation, (tuple(allocate_into(self._m, u, self._out)), u, self._none_saturated, self._zero4, 1.0)
            )
        out, sat = [0.0] * n, [False] * n
        s_yaw = allocate(u, self._m, self._yaw, self.effectiveness, self.lo, self.hi, self._work, out, sat)
        b = self.effectiveness
        achieved = virtual(geo.unit, [out[i] * b[i] for i in range(n)])
        return Allocation(tuple(out), achieved, tuple(sat), tuple(r - a for r, a in zip(u, achieved)), s_yaw)

    def _around_stuck(self, u):
        """What the other rotors must give is u less the stuck rotors' wrench."""
        w = self._stuck_wrench
        rest = self._allocate(tuple(a - b for a, b in zip(u, w)))
        thrust = list(rest.thrust)
        for i, f in self.stuck.items():
            thrust[i] = f  # (what it is commanded does not matter; this is what it gives)
        achieved = tuple(a + b for a, b in zip(rest.achieved, w))
        shortfall = tuple(r - a for r, a in zip(u, achieved))
        return Allocation(tuple(thrust), achieved, rest.saturated, shortfall, rest.yaw_scale)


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
    lo_l = [max(lo[i], -1e9) for i in live]  # a finite span for the search
    hi_l = [min(hi[i], 1e9) for i in live]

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
