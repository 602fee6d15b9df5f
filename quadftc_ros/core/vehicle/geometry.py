"""Rotor geometry as data: where each rotor sits, which way it pushes and spins, and its limits.

Frames: body x forward, y left, z up (FLU, REP-103). A rotor i at position p_i (m) with unit
thrust axis a_i and signed torque-to-thrust ratio k_i (m) produces, for thrust F_i (N),

    force   a_i F_i                     moment   (p_i x a_i + k_i a_i) F_i

k_i > 0: the rotor's reaction moment turns the body positively about its axis (z up: yaw to the
left), which a rotor spinning clockwise seen from above does. |k_i| = k_m / k_f, the drag-torque
coefficient over the thrust coefficient: about 0.01-0.05 m on real propellers.

The effectiveness matrix B (rows: thrust along body z, roll, pitch and yaw moment; one column per
rotor) follows. Controllers and allocation work on the *virtual control* u = (T, Mx/s_x, My/s_y,
Mz/s_z) in newtons, with s the largest |entry| of each moment row, so u = B_u F with B_u = diag(1,
1/s) B. For the thesis' '+' frame s = (l, l, k) and B_u is exactly P_A of Eq. 4-4 (u is the
thesis' U), and the allocation B_u^+ is exactly P_A^-1: both are computed in exact rational
arithmetic and rounded once, so every thesis result is kept bit for bit.
"""

import math
from dataclasses import dataclass
from fractions import Fraction

from ..errors import ParameterError
from ..paramspec import spec

AXIS_Z = (0.0, 0.0, 1.0)
DIRECTIONS = {"cw": 1.0, "ccw": -1.0}  # sign of k_i for a rotor pushing along +z


def _finite(name, value, low=None, high=None):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"{name}: expected a finite number, got {value!r}")
    if low is not None and value < low:
        raise ParameterError(f"{name}: must be >= {low}, got {value}")
    if high is not None and value > high:
        raise ParameterError(f"{name}: must be <= {high}, got {value}")
    return float(value)


def _vec3(name, value):
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ParameterError(f"{name}: expected 3 numbers (x, y, z), got {value!r}")
    return tuple(_finite(f"{name}[{i}]", v, -100.0, 100.0) for i, v in enumerate(value))


@dataclass(frozen=True)
class Rotor:
    """One rotor.

    position       (x, y, z) in the body frame, m
    km             signed torque-to-thrust ratio k_m/k_f, m (> 0: spins clockwise seen from
                   above when the axis is +z)
    axis           unit thrust direction in the body frame (default +z)
    thrust_min     lowest thrust it can produce, N (-inf: unlimited, as in the thesis; None is
                   read as that)
    thrust_max     highest thrust, N (inf: unlimited; None is read as that)
    time_constant  first-order motor lag from command to thrust, s (0: none, as in the thesis)
    """

    position: tuple
    km: float
    axis: tuple = AXIS_Z
    thrust_min: float = -math.inf
    thrust_max: float = math.inf
    time_constant: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "position", _vec3("position", self.position))
        object.__setattr__(self, "km", _finite("km", self.km, -10.0, 10.0))
        axis = _vec3("axis", self.axis)
        n = math.sqrt(sum(a * a for a in axis))
        if abs(n - 1.0) > 1e-9:
            raise ParameterError(f"axis: must be a unit vector, got {axis} (norm {n:.6g})")
        object.__setattr__(self, "axis", axis)
        for name, unlimited in (("thrust_min", -math.inf), ("thrust_max", math.inf)):
            v = getattr(self, name)
            v = unlimited if v is None or v == unlimited else _finite(name, v, -1e4, 1e4)
            object.__setattr__(self, name, v)
        if self.thrust_min >= self.thrust_max:
            raise ParameterError(f"thrust_min ({self.thrust_min}) must be below thrust_max ({self.thrust_max})")
        object.__setattr__(self, "time_constant", _finite("time_constant", self.time_constant, 0.0, 10.0))

    @property
    def direction(self):
        return "cw" if self.km > 0 else "ccw"


def pseudo_inverse(rows, tol=0.0):
    """Moore-Penrose pseudo-inverse A^T (A A^T)^-1 of a full-row-rank matrix (m x n, given as rows),
    as n rows of m entries; None when A A^T is singular (a pivot at or under ``tol`` times its
    largest entry). Exact for Fractions (tol 0: the geometry's matrices, rounded once); plain
    floats for the allocator's updates (``pseudo_inverse_into``, which the batch engine compiles)."""
    m, n = len(rows), len(rows[0])
    zero = rows[0][0] - rows[0][0]
    out = [[zero] * m for _ in range(n)]
    work = [[[zero] * m for _ in range(m)] for _ in range(2)]
    ok = pseudo_inverse_into(rows, m, n, tol, zero, zero + 1, work[0], work[1], out)
    return out if ok else None


def pseudo_inverse_into(rows, m, n, tol, zero, one, g, inv, out):
    """``pseudo_inverse`` of the first m rows (of n entries) of ``rows`` into out (n x m), by
    Gauss-Jordan on A A^T with the largest pivot; g, inv: m x m work. False when singular. Written
    for Python numbers of any kind (``zero``, ``one`` of that kind) and for the compiler alike."""
    for i in range(m):
        for j in range(m):
            acc = zero
            for k in range(n):
                acc = acc + rows[i][k] * rows[j][k]
            g[i][j] = acc
            inv[i][j] = one if i == j else zero
    largest = zero
    for i in range(m):
        for j in range(m):
            x = abs(g[i][j])
            if x > largest:
                largest = x
    limit = tol * (largest if largest != zero else one)
    for c in range(m):
        p, best = c, abs(g[c][c])
        for r in range(c + 1, m):
            if abs(g[r][c]) > best:
                p, best = r, abs(g[r][c])
        if best <= limit:
            return False
        for j in range(m):
            g[c][j], g[p][j] = g[p][j], g[c][j]
            inv[c][j], inv[p][j] = inv[p][j], inv[c][j]
        piv = g[c][c]
        for j in range(m):
            g[c][j] = g[c][j] / piv
            inv[c][j] = inv[c][j] / piv
        for r in range(m):
            if r != c and g[r][c] != zero:
                f = g[r][c]
                for j in range(m):
                    g[r][j] = g[r][j] - f * g[c][j]
                    inv[r][j] = inv[r][j] - f * inv[c][j]
    for i in range(n):
        for j in range(m):
            acc = zero
            for k in range(m):
                acc = acc + rows[k][i] * inv[k][j]
            out[i][j] = acc
    return True


def rotor_names(n):
    """rotor_1 .. rotor_n: the JointState names on the rotor topics, and the viewer's series."""
    return tuple(f"rotor_{i + 1}" for i in range(n))


def virtual(unit, f):
    """u = B_u f: (total thrust N, Mx/s_x, My/s_y, Mz/s_z) of rotor thrusts f (N), a dense sum in
    column order (for finite f the thesis' sums of Eq. 3-2 bit for bit). A step function: plain
    Python over sequences, compiled as it is by the batch engine."""
    r0, r1, r2, r3 = unit[0], unit[1], unit[2], unit[3]
    u0 = u1 = u2 = u3 = 0.0
    for i in range(len(f)):
        fi = f[i]
        u0 += r0[i] * fi
        u1 += r1[i] * fi
        u2 += r2[i] * fi
        u3 += r3[i] * fi
    return u0, u1, u2, u3


def allocate_into(allocation, u, out):
    """out = B_u^+ u (N per rotor), row by row (the healthy rotors' allocation)."""
    for i in range(len(out)):
        row = allocation[i]
        out[i] = 0.0 + row[0] * u[0] + row[1] * u[1] + row[2] * u[2] + row[3] * u[3]
    return out


@dataclass(frozen=True)
class Geometry:
    """A multirotor's rotors and the matrices that follow from them (see the module docstring).

    ``name`` is the preset it came from, or 'custom'.
    """

    rotors: tuple
    name: str = "custom"

    def __post_init__(self):
        rotors = tuple(self.rotors)
        if len(rotors) < 4:
            raise ParameterError(f"geometry: needs at least 4 rotors, got {len(rotors)}")
        if len(rotors) > 16:
            raise ParameterError(f"geometry: at most 16 rotors, got {len(rotors)}")
        object.__setattr__(self, "rotors", rotors)
        exact = []  # rows Fx, Fy, Fz, Mx, My, Mz
        for r in rotors:
            (px, py, pz), (ax, ay, az), k = (
                [Fraction(v) for v in r.position],
                [Fraction(v) for v in r.axis],
                Fraction(r.km),
            )
            exact.append(
                (ax, ay, az, py * az - pz * ay + k * ax, pz * ax - px * az + k * ay, px * ay - py * ax + k * az)
            )
        cols = list(zip(*exact))
        self_b = [list(cols[2]), list(cols[3]), list(cols[4]), list(cols[5])]
        scales = []
        for row in self_b[1:]:
            s = max(abs(x) for x in row)
            if s == 0:
                raise ParameterError("geometry: the rotors produce no moment about one body axis")
            scales.append(s)
        unit = [self_b[0]] + [[x / s for x in row] for row, s in zip(self_b[1:], scales)]
        pinv = pseudo_inverse(unit)
        if pinv is None:
            raise ParameterError(
                "geometry: thrust, roll, pitch and yaw moment cannot be set independently "
                "(the effectiveness matrix has rank < 4)"
            )
        object.__setattr__(self, "scales", tuple(float(s) for s in scales))
        object.__setattr__(self, "B", tuple(tuple(float(x) for x in row) for row in self_b))
        object.__setattr__(self, "unit", tuple(tuple(float(x) for x in row) for row in unit))
        object.__setattr__(self, "allocation", tuple(tuple(float(x) for x in row) for row in pinv))
        object.__setattr__(self, "lateral", tuple(tuple(float(x) for x in row) for row in cols[:2]))
        object.__setattr__(self, "has_lateral_force", any(x != 0.0 for row in self.lateral for x in row))

    @property
    def count(self):
        return len(self.rotors)

    @property
    def names(self):
        return rotor_names(self.count)

    def virtual(self, thrust):
        """u = B_u F: (total thrust N, Mx/s_x, My/s_y, Mz/s_z) for rotor thrusts F (N)."""
        return virtual(self.unit, thrust)

    def allocate(self, u):
        """Rotor thrusts F = B_u^+ u (N) that realise virtual control u with healthy rotors:
        the least-squares (smallest-norm) solution; exact for a quadrotor."""
        return tuple(allocate_into(self.allocation, u, [0.0] * self.count))

    def wrench(self, u):
        """Thrust (N) and body moments (N m) of virtual control u."""
        s = self.scales
        return (u[0], u[1] * s[0], u[2] * s[1], u[3] * s[2])

    def thrust_limits(self):
        """(lows, highs) of the rotors' thrust, N (+-inf where unlimited)."""
        return tuple(r.thrust_min for r in self.rotors), tuple(r.thrust_max for r in self.rotors)

    @property
    def limited(self):
        return any(math.isfinite(r.thrust_min) or math.isfinite(r.thrust_max) for r in self.rotors)

    @property
    def lagged(self):
        return any(r.time_constant > 0.0 for r in self.rotors)

    def describe(self):
        """Plain data for JSON and docs."""
        return {
            "name": self.name,
            "rotors": [
                {
                    "position": list(r.position),
                    "axis": list(r.axis),
                    "km": r.km,
                    "direction": r.direction,
                    "thrust_min": r.thrust_min if math.isfinite(r.thrust_min) else None,
                    "thrust_max": r.thrust_max if math.isfinite(r.thrust_max) else None,
                    "time_constant": r.time_constant,
                }
                for r in self.rotors
            ],
        }


# --- presets -------------------------------------------------------------------------------------
# Each: rotor angles (deg, from the nose, positive to the left i.e. counter-clockwise seen from
# above) and spin directions, in the numbering of its source; default arm length and k_m/k_f.
PRESETS = {
    # Thesis Table 3-1 / Eq. 3-2: 1 rear, 2 left, 3 front, 4 right; U4 = F1 + F3 - F2 - F4 means
    # rotors 1 and 3 give the positive yaw moment, i.e. spin clockwise seen from above (the thesis'
    # text calls them counter-clockwise; the equations are what is simulated). The thesis takes the
    # yaw moment arm equal to l (Eq. 2-15), so k = l = 0.305 m.
    "thesis_plus": {
        "angles": (180.0, 90.0, 0.0, -90.0),
        "spins": ("cw", "ccw", "cw", "ccw"),
        "arm_length": 0.305,
        "km": 0.305,
        "source": "thesis Table 3-1 and Eq. 3-2 (yaw moment arm = l)",
    },
    # PX4 'Quadrotor x': 1 front right, 2 rear left, 3 front left, 4 rear right; 1 and 2 CCW.
    "quad_x": {
        "angles": (-45.0, 135.0, 45.0, -135.0),
        "spins": ("ccw", "ccw", "cw", "cw"),
        "arm_length": 0.305,
        "km": 0.02,
        "source": "PX4 airframe reference, Quadrotor x",
    },
    # PX4 'Hexarotor x': 1 right, 2 left, 3 front left, 4 rear right, 5 front right, 6 rear left;
    # spins alternate around the frame (PNPNPN).
    "hexa_x": {
        "angles": (-90.0, 90.0, 30.0, -150.0, -30.0, 150.0),
        "spins": ("cw", "ccw", "cw", "ccw", "ccw", "cw"),
        "arm_length": 0.305,
        "km": 0.02,
        "source": "PX4 airframe reference, Hexarotor x",
    },
    # Hexarotor with the PPNNPN spin pattern (numbered counter-clockwise from the front right):
    # every rotor but two has a same-spin neighbour, so its loss keeps a zero-moment hover
    # (Michieletto, Ryll, Franchi, IEEE T-RO 2018).
    "hexa_ppnnpn": {
        "angles": (-30.0, 30.0, 90.0, 150.0, -150.0, -90.0),
        "spins": ("ccw", "ccw", "cw", "cw", "ccw", "cw"),
        "arm_length": 0.305,
        "km": 0.02,
        "source": "Michieletto et al., IEEE T-RO 2018 (PPNNPN star hexarotor)",
    },
    # PX4 'Octorotor x': spins alternate around the frame.
    "octa_x": {
        "angles": (-22.5, 157.5, 22.5, -157.5, -67.5, 112.5, 67.5, -112.5),
        "spins": ("ccw", "ccw", "cw", "cw", "cw", "cw", "ccw", "ccw"),
        "arm_length": 0.305,
        "km": 0.02,
        "source": "PX4 airframe reference, Octorotor x",
    },
}


def _round(x):
    """cos/sin of multiples of 90 deg as exact 0 and 1 (so the '+' frame has no 1e-17 entries)."""
    r = round(x)
    return float(r) if abs(x - r) < 1e-12 else x


def _per_rotor(name, value, n):
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ParameterError(f"geometry.{name}: expected one value or {n} (one per rotor), got {len(value)}")
        return list(value)
    return [value] * n


def preset(name, arm_length=None, km=None, thrust_min=None, thrust_max=None, time_constant=0.0):
    """The geometry of a named preset, optionally with its own arm length (m), |k_m/k_f| (m), and
    thrust limits (N) and motor time constants (s), each one value or one per rotor."""
    if name not in PRESETS:
        raise ParameterError(f"geometry: unknown preset {name!r} (known: {', '.join(PRESETS)})")
    spec = PRESETS[name]
    arm = spec["arm_length"] if arm_length is None else _finite("arm_length", arm_length, 1e-6, 100.0)
    k = spec["km"] if km is None else _finite("torque_ratio", km, 0.0, 10.0)
    n = len(spec["angles"])
    lo, hi, tc = (
        _per_rotor("thrust_min", thrust_min, n),
        _per_rotor("thrust_max", thrust_max, n),
        _per_rotor("time_constant", time_constant, n),
    )
    key = (name, arm, k, tuple(lo), tuple(hi), tuple(tc))
    try:
        if key in _PRESETS_BUILT:  # a Geometry is immutable: one per preset and arguments (a study
            return _PRESETS_BUILT[key]  # parses thousands of scenarios of one vehicle)
    except TypeError:  # an unhashable argument: the rotors will refuse it below
        key = None
    rotors = []
    for i, (angle, spin) in enumerate(zip(spec["angles"], spec["spins"])):
        a = math.radians(angle)
        pos = (arm * _round(math.cos(a)), arm * _round(math.sin(a)), 0.0)
        try:
            rotors.append(Rotor(pos, DIRECTIONS[spin] * k, AXIS_Z, lo[i], hi[i], tc[i]))
        except ParameterError as exc:
            raise ParameterError(f"geometry rotor {i + 1}: {exc}") from None
    g = Geometry(tuple(rotors), name)
    object.__setattr__(g, "preset_args", (arm, k))  # (arm length, |k_m/k_f|) it was built with
    if key is not None:
        if len(_PRESETS_BUILT) >= 256:
            _PRESETS_BUILT.clear()
        _PRESETS_BUILT[key] = g
    return g


_PRESETS_BUILT = {}


def custom(positions, directions=None, km=None, axes=None, thrust_min=None, thrust_max=None, time_constant=0.0):
    """A geometry from per-rotor lists. ``directions`` ('cw'/'ccw') with a magnitude ``km`` (m), or
    ``km`` as a list of signed ratios. Limits and time constants: one value or one per rotor."""
    n = len(positions) if isinstance(positions, (list, tuple)) else 0
    if n < 4:
        raise ParameterError(f"geometry.positions: expected a list of >= 4 [x, y, z] positions, got {positions!r}")

    def per_rotor(name, value):
        return _per_rotor(name, value, n)

    if directions is not None:
        dirs = per_rotor("directions", directions)
        bad = [d for d in dirs if d not in DIRECTIONS]
        if bad:
            raise ParameterError(f"geometry.directions: each must be 'cw' or 'ccw', got {bad[0]!r}")
        if km is None or isinstance(km, (list, tuple)):
            raise ParameterError("geometry.km: with 'directions', give one magnitude k_m/k_f (m)")
        mag = _finite("geometry.km", km, 0.0, 10.0)
        kms = [DIRECTIONS[d] * mag for d in dirs]
    elif isinstance(km, (list, tuple)):
        kms = per_rotor("km", km)
    else:
        raise ParameterError(
            "geometry: give 'directions' (cw/ccw) with a 'km' magnitude, or 'km' as a list of signed ratios"
        )
    axes = per_rotor("axes", axes) if axes is not None else [AXIS_Z] * n
    lo, hi, tc = (
        per_rotor("thrust_min", thrust_min),
        per_rotor("thrust_max", thrust_max),
        per_rotor("time_constant", time_constant),
    )
    rotors = []
    for i in range(n):
        try:
            rotors.append(Rotor(positions[i], kms[i], axes[i], lo[i], hi[i], tc[i]))
        except ParameterError as exc:
            raise ParameterError(f"geometry rotor {i + 1}: {exc}") from None
    return Geometry(tuple(rotors), "custom")


THESIS_GEOMETRY = preset("thesis_plus")


@dataclass(frozen=True)
class GeometrySpec:
    """How a scenario's 'vehicle' section (and the nodes' vehicle.* parameters) name the rotor
    geometry; custom frames add 'rotors' (positions, directions or km, axes)."""

    geometry: str = spec(
        "thesis_plus",
        "rotor geometry: a preset (docs/scenarios.md, 'Bring your own vehicle') or 'custom'",
        choices=(*PRESETS, "custom"),
    )
    arm_length: float = spec(
        None, "preset: centre of gravity to rotor hub (unset: the preset's own)", "m", 1e-6, 100.0, optional=True
    )
    torque_ratio: float = spec(
        None,
        "the rotors' |k_m/k_f|: yaw moment per newton of thrust (unset: the preset's "
        "own; thesis_plus: l, as in Eq. 2-15)",
        "m",
        1e-6,
        10.0,
        optional=True,
    )


@dataclass(frozen=True)
class ActuatorSpec:
    """A scenario's 'actuators' section: rotor limits and motor lag, one value or one per rotor."""

    thrust_min: object = spec(
        None,
        "lowest thrust of each rotor (unset: unlimited, as in the thesis)",
        "N",
        -1e4,
        1e4,
        per_rotor=True,
        optional=True,
    )
    thrust_max: object = spec(
        None, "highest thrust of each rotor (unset: unlimited)", "N", -1e4, 1e4, per_rotor=True, optional=True
    )
    time_constant: object = spec(
        0.0, "first-order motor lag from command to thrust (0: none, as in the thesis)", "s", 0.0, 10.0, per_rotor=True
    )
