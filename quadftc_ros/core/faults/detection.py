"""Fault detection and isolation: each rotor's effectiveness estimated online from what a
controller has (the measured state and its own rotor commands), a rotor declared faulty when its
estimate stays low.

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

Assumptions: the vehicle's nominal mass, inertia and geometry (a mass error reads as a change of
every b_i alike); rigid body without drag; the filter's approximation that the attitude changes
slowly within tau. A stuck or floating rotor is not an effectiveness: it shows as a b_i that
follows the ratio of delivered to commanded thrust.

The decision: rotor i is declared faulty once its estimate has stayed below ``threshold`` for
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


class FaultDetector:
    """update(t, state, command) once per control step: ``state`` the VehicleState the controller
    sees at t, ``command`` the rotor thrusts it commanded at the previous step (None at the
    first). ``estimate`` (b_1..b_N) and ``detections`` follow."""

    def __init__(self, vehicle, settings=DetectorSettings()):
        """The step length comes from the states' times (the ROS controller knows no control
        rate), so both engines, stepping the same times, compute the same coefficients."""
        geo = vehicle.geometry
        self.settings = settings
        self.n = n = geo.count
        self.m, self.g = vehicle.mass, vehicle.gravity
        self.J = vehicle.inertia
        # wrench of a unit force on each rotor: (thrust, Mx, My, Mz) columns
        cols = [geo.wrench(geo.virtual(tuple(1.0 if j == i else 0.0 for j in range(n)))) for i in range(n)]
        arm = max(math.hypot(r.position[0], r.position[1]) for r in geo.rotors) or 1.0
        self._scale = (1.0 / (self.m * self.g), *(1.0 / (self.m * self.g * arm),) * 3)
        self._B = [[cols[i][row] * self._scale[row] for i in range(n)] for row in range(4)]
        self._lo, self._hi = geo.thrust_limits()
        self._tau = [r.time_constant for r in geo.rotors]
        self._t_prev = None
        self._Ar = self._cr = None  # the reduced regression, once max_faults rotors are declared
        self._prior = settings.prior_weight
        self.estimate = [1.0] * n
        rho = max(self._prior, 1e-9)  # the information starts as the prior alone: b = 1
        self._A = [[rho if i == j else 0.0 for j in range(n)] for i in range(n)]
        self._c = [rho] * n
        self._f = [0.0] * n  # modelled healthy thrust per rotor (the lag state: motors start at rest)
        self._vf = None  # filtered world velocity, body rates, gravity projection, gyroscopic term
        self._wf = None
        self._gf = 0.0
        self._gyro_f = [0.0, 0.0, 0.0]
        self._ff = None  # filtered modelled thrust
        self._low_since = [None] * n
        self.detections = []
        self.faulty = set()
        self.t0 = None

    def _healthy_thrust(self, command):
        """What each rotor delivers over the last step when healthy: clipped, then lagged."""
        out = []
        for i, c in enumerate(command):
            lo, hi = self._lo[i], self._hi[i]
            if c < lo:
                c = lo
            elif c > hi:
                c = hi
            tau = self._tau[i]
            if tau:
                c = c + (self._f[i] - c) * self._lag[i]
            out.append(c)
        self._f = out
        return out

    def update(self, t, state, command):
        s = self.settings
        if self.t0 is None:
            self.t0 = t
        roll, pitch, yaw = state.euler
        w = body_rates_from_euler_rates(roll, pitch, *state.euler_rates)
        R = rotation_body_to_world(roll, pitch, yaw)
        zb = (R[0][2], R[1][2], R[2][2])
        v = state.velocity
        J = self.J
        gyro = (
            (J[2] - J[1]) * w[1] * w[2],
            (J[0] - J[2]) * w[2] * w[0],
            (J[1] - J[0]) * w[0] * w[1],
        )
        if self._vf is None:  # start the filters at the first sample: no transient
            self._vf, self._wf = list(v), list(w)
            self._gf = self.g * zb[2]
            self._gyro_f = list(gyro)
        if command is None or self._t_prev is None or t <= self._t_prev:  # nothing commanded yet
            self._t_prev = t if self._t_prev is None else max(self._t_prev, t)
            return self.estimate
        dt = t - self._t_prev
        self._t_prev = t
        a = math.exp(-dt / s.filter_time)
        self._lam = math.exp(-dt / s.forgetting_time)
        self._lag = [math.exp(-dt / tau) if tau else 0.0 for tau in self._tau]
        f = self._healthy_thrust(command)
        if self._ff is None:
            self._ff = list(f)
        self._vf = [a * x + (1 - a) * y for x, y in zip(self._vf, v)]
        self._wf = [a * x + (1 - a) * y for x, y in zip(self._wf, w)]
        self._gf = a * self._gf + (1 - a) * self.g * zb[2]
        self._gyro_f = [a * x + (1 - a) * y for x, y in zip(self._gyro_f, gyro)]
        self._ff = [a * x + (1 - a) * y for x, y in zip(self._ff, f)]
        tau = s.filter_time
        acc = [(x - y) / tau for x, y in zip(v, self._vf)]  # H s v
        dw = [(x - y) / tau for x, y in zip(w, self._wf)]  # H s w
        y = (
            self.m * (zb[0] * acc[0] + zb[1] * acc[1] + zb[2] * acc[2] + self._gf),
            J[0] * dw[0] + self._gyro_f[0],
            J[1] * dw[1] + self._gyro_f[1],
            J[2] * dw[2] + self._gyro_f[2],
        )
        if len(self.faulty) >= s.max_faults:
            self._reduced(y)
        else:
            self._rls(y)
            if t - self.t0 >= s.settle_time:
                self._decide(t)
        if self.faulty:
            self._reclassify(t)
        return self.estimate

    def _regressors(self):
        """The four normalised rows of the regression (thrust, three moments) at this step."""
        return [[self._B[r][i] * self._ff[i] for i in range(self.n)] for r in range(4)]

    def _rls(self, y):
        n, A, c, lam, rho = self.n, self._A, self._c, self._lam, self._prior
        phis = self._regressors()
        ys = [y[r] * self._scale[r] for r in range(4)]
        for i in range(n):
            Ai = A[i]
            for j in range(i, n):
                v = lam * Ai[j] + phis[0][i] * phis[0][j] + phis[1][i] * phis[1][j]
                v += phis[2][i] * phis[2][j] + phis[3][i] * phis[3][j]
                if i == j:
                    v += rho
                Ai[j] = v
                A[j][i] = v
            c[i] = lam * c[i] + sum(phis[r][i] * ys[r] for r in range(4)) + rho
        self.estimate = solve(A, c)

    def _reduced(self, y):
        """Least squares in the declared rotors' effectiveness alone, the others at 1."""
        n, lam, rho = self.n, self._lam, self._prior
        F = sorted(self.faulty)
        if self._Ar is None:  # start from the full estimate's values, weighted as the prior
            self._Ar = [[rho if a == b else 0.0 for b in range(len(F))] for a in range(len(F))]
            self._cr = [rho * self.estimate[i] for i in F]
        phis = self._regressors()
        res = [y[r] * self._scale[r] - sum(phis[r][j] for j in range(n) if j not in self.faulty) for r in range(4)]
        for a, i in enumerate(F):
            for b, j in enumerate(F):
                self._Ar[a][b] = lam * self._Ar[a][b] + sum(phis[r][i] * phis[r][j] for r in range(4))
            self._cr[a] = lam * self._cr[a] + sum(phis[r][i] * res[r] for r in range(4))
        x = solve(self._Ar, self._cr)
        self.estimate = [x[F.index(i)] if i in self.faulty else 1.0 for i in range(n)]

    def _decide(self, t):
        """Declare, isolate and classify a new fault."""
        s = self.settings
        for i, bi in enumerate(self.estimate):
            if bi < s.threshold:
                if self._low_since[i] is None:
                    self._low_since[i] = t
            else:
                self._low_since[i] = None
        due = [i for i in range(self.n) if self._low_since[i] is not None and t - self._low_since[i] >= s.persistence]
        new = [i for i in due if i not in self.faulty]
        if new:
            i = min(new, key=lambda j: self.estimate[j])  # isolation: the lowest estimate
            self.faulty.add(i)
            b = self.estimate[i]
            self.detections.append(Detection(i + 1, t, "failure" if b < s.failure_below else "loss", b))

    def _reclassify(self, t):
        """A declared loss whose estimate falls below failure_below is reported again, as a failure."""
        s = self.settings
        for i in sorted(self.faulty):
            b = self.estimate[i]
            last = next(d for d in reversed(self.detections) if d.rotor == i + 1)
            if last.kind == "loss" and b < s.failure_below:
                self.detections.append(Detection(i + 1, t, "failure", b))

    def believed_effectiveness(self):
        """What an active controller hands its allocator: 1 for rotors not declared faulty, the
        estimate (in [0, 1], rounded to 0.05 so the allocator is not redone every step) for
        those that are."""
        out = []
        for i, b in enumerate(self.estimate):
            if i in self.faulty:
                out.append(min(1.0, max(0.0, round(b * 20.0) / 20.0)))
            else:
                out.append(1.0)
        return tuple(out)


def solve(A, c):
    """x with A x = c (Gaussian elimination with partial pivoting; A is n x n, small)."""
    n = len(c)
    M = [list(A[i]) + [c[i]] for i in range(n)]
    for k in range(n):
        piv = max(range(k, n), key=lambda i: abs(M[i][k]))
        M[k], M[piv] = M[piv], M[k]
        pk = M[k]
        d = pk[k]
        for i in range(k + 1, n):
            f = M[i][k] / d
            if f:
                Mi = M[i]
                for j in range(k, n + 1):
                    Mi[j] -= f * pk[j]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        x[i] = (M[i][n] - sum(M[i][j] * x[j] for j in range(i + 1, n))) / M[i][i]
    return x
