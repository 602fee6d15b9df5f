"""The multirotor plant (Ch. 2 and Eq. 3-3) and its fixed-step RK4 integrator.

The step's parts are plain functions over floats and tuples (``forces``, ``derivative``, ``rk4``):
the single-trial engine and the nodes run them as Python, the batch engine compiles these very
functions (batch/compile.py). Inside them the state travels as 12 floats in the order of
``TrueState.to_vector``: position (x, y, z) m and velocity (vx, vy, vz) m/s in the world frame
(ENU), ZYX Euler angles (roll, pitch, yaw) rad, and the rates, rad/s (Euler angle rates for the
thesis' models, body rates for the rigid body).

Models:
    simplified  Eq. 3-3: Eq. 2-20/2-21 with all drag coefficients zero (what the thesis simulates)
    full        Eq. 2-20/2-21 with the drag coefficients kd1..kd6 of the vehicle parameters
                (Eq. 2-19 is the same translational motion written in body axes)
    rigid_body  Eq. 2-14/2-15 in body rates with the exact Euler kinematics of Eq. 2-17 and the
                navigation equations 2-21; no small-angle assumption
The first two take the Euler angle rates for the body rates, as the thesis does after Eq. 2-17;
their state carries Euler rates, the rigid body's carries body rates.

Forces and moments come from the vehicle's rotor geometry: u = B_u F (core/vehicle/geometry.py),
thrust u1 along body z, moments (s_x u2, s_y u3, s_z u4). For the thesis' '+' frame these are
Eq. 3-2's sums, so the thesis scenarios keep their results bit for bit.

Parameter uncertainty readings (how mass_scale / inertia_scale enter the plant):
    physical    the plant's mass and inertias are scaled everywhere (m' = s m, J' = s J)
    printed     Eq. 3-14 / 5-29 exactly as printed: only the gyroscopic terms use J', the
                altitude equation keeps the nominal m and the denominators keep the nominal J
"""

import math
from dataclasses import dataclass

from .frames import body_rates_from_euler_rates, euler_rates_from_body_rates
from .geometry import virtual
from .params import VehicleParams

MODELS = ("simplified", "full", "rigid_body")
UNCERTAINTY_READINGS = ("physical", "printed")
RATES_KIND = {"simplified": "euler", "full": "euler", "rigid_body": "body"}
STILL_AIR = (0.0, 0.0, 0.0)  # the air's velocity (world, m/s) without wind
# Where the state vector keeps what (TrueState.to_vector): for the plant's hot loop only.
Z, VZ, ROLL, PITCH = 2, 5, 6, 7


@dataclass(frozen=True)
class TrueState:
    """The true state of the vehicle.

    position    (x, y, z) in the world frame (ENU), m
    velocity    (vx, vy, vz) in the world frame, m/s
    euler       (roll, pitch, yaw), ZYX Euler angles of body -> world, rad
    rates       angular rates, rad/s: Euler angle rates (roll_dot, pitch_dot, yaw_dot) when
                ``rates_kind`` is 'euler' (the thesis' models), body rates (P, Q, R) when 'body'
    rates_kind  'euler' | 'body' (RATES_KIND of the model)
    """

    position: tuple
    velocity: tuple
    euler: tuple
    rates: tuple
    rates_kind: str = "euler"

    @classmethod
    def initial(
        cls,
        position=(0.0, 0.0, 0.0),
        velocity=(0.0, 0.0, 0.0),
        attitude=(0.0, 0.0, 0.0),
        euler_rates=(0.0, 0.0, 0.0),
        model="simplified",
    ):
        """From initial conditions; ``euler_rates`` are Euler angle rates (rad/s), stored as body
        rates when the model keeps those."""
        kind = RATES_KIND[model]
        att = tuple(map(float, attitude))
        rates = tuple(map(float, euler_rates))
        if kind == "body":
            rates = body_rates_from_euler_rates(att[0], att[1], *rates)
        return cls(tuple(map(float, position)), tuple(map(float, velocity)), att, rates, kind)

    def to_vector(self):
        return (*self.position, *self.velocity, *self.euler, *self.rates)

    @classmethod
    def from_vector(cls, s, rates_kind):
        return cls((s[0], s[1], s[2]), (s[3], s[4], s[5]), (s[6], s[7], s[8]), (s[9], s[10], s[11]), rates_kind)

    def euler_rates(self):
        if self.rates_kind == "body":
            return euler_rates_from_body_rates(self.euler[0], self.euler[1], *self.rates)
        return self.rates

    def body_rates(self):
        """Body rates (P, Q, R); for the Euler-rate models via Eq. 2-17."""
        if self.rates_kind == "body":
            return self.rates
        return body_rates_from_euler_rates(self.euler[0], self.euler[1], *self.rates)


class Dynamics:
    """The constants of the chosen model for one vehicle and one mass/inertia condition, as the
    step functions take them: ``constants`` = (m, Jx, Jy, Jz, cx, cy, cz) with the gyroscopic
    coefficients c = (Jz' - Jy', Jx' - Jz', Jy' - Jx') of the scaled inertias J'."""

    def __init__(
        self,
        params: VehicleParams,
        model="simplified",
        mass_scale=1.0,
        inertia_scale=1.0,
        uncertainty_reading="physical",
    ):
        if model not in MODELS:
            raise ValueError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
        if uncertainty_reading not in UNCERTAINTY_READINGS:
            raise ValueError(
                f"uncertainty_reading must be one of {', '.join(UNCERTAINTY_READINGS)}, got {uncertainty_reading!r}"
            )
        self.params = params
        self.rigid = model == "rigid_body"
        jx, jy, jz = params.inertia
        gx, gy, gz = (j * inertia_scale for j in params.inertia)  # gyroscopic terms
        if uncertainty_reading == "physical":
            m = params.mass * mass_scale
            jx, jy, jz = gx, gy, gz
        else:
            m = params.mass
        self.m, self.g = m, params.gravity
        self.constants = (m, jx, jy, jz, gz - gy, gx - gz, gy - gx)
        self.geometry = geo = params.geometry
        self.kd = params.drag if model != "simplified" else (0.0,) * 6
        self.model = (self.constants, self.kd, self.g, geo.has_lateral_force, self.rigid)  # what derivative takes

    def wrench(self, f):
        """(thrust, mx, my, mz, bx, by) of rotor forces f (N): what derivative takes."""
        geo = self.geometry
        thrust, mx, my, mz = forces(geo.unit, geo.scales, f)
        bx, by = lateral_force(geo.lateral, f) if geo.has_lateral_force else (0.0, 0.0)
        return thrust, mx, my, mz, bx, by

    def __call__(self, s, f, air=None):
        """The state's time derivative under rotor forces f (N), in still air unless ``air``."""
        return derivative(s, self.wrench(f), self.model, STILL_AIR if air is None else air)


def forces(unit, scales, f):
    """(thrust N along body z, moments mx, my, mz N m) of rotor forces f (N): u = B_u f, a dense sum
    in column order (the thesis' sums bit for bit for finite f), the moments scaled by s."""
    u0, u1, u2, u3 = virtual(unit, f)
    return u0, u1 * scales[0], u2 * scales[1], u3 * scales[2]


def lateral_force(lateral, f):
    """Body x and y force (N) of tilted rotors."""
    bx = by = 0.0
    for i in range(len(f)):
        bx += lateral[0][i] * f[i]
        by += lateral[1][i] * f[i]
    return bx, by


def derivative(s, w, model, air):
    """The model's right-hand side at state s under the wrench w = (thrust N along body z, moments
    mx, my, mz N m, body x and y forces bx, by N). ``model``: Dynamics.model, (its constants (m, Jx,
    Jy, Jz, cx, cy, cz), drag kd1..kd6, g, whether rotors push sideways (bx, by count), whether the
    state holds body rates (the rigid body) rather than Euler rates). ``air``: the air's velocity
    (world, m/s; STILL_AIR without wind): the linear drag acts on the velocity relative to it."""
    thrust, mx, my, mz, bx, by = w
    dyn, kd, g, lateral, rigid = model
    m, jx, jy, jz, cx, cy, cz = dyn
    vx, vy, vz = s[3], s[4], s[5]
    w1, w2, w3 = s[9], s[10], s[11]
    cf, sf = math.cos(s[6]), math.sin(s[6])
    ct, st = math.cos(s[7]), math.sin(s[7])
    cp, sp = math.cos(s[8]), math.sin(s[8])
    tm = thrust / m
    # (v - 0.0 is v: still air leaves every result as it was, bit for bit)
    ax = tm * (cp * st * cf + sp * sf) - kd[0] * (vx - air[0]) / m
    ay = tm * (sp * st * cf - cp * sf) - kd[1] * (vy - air[1]) / m
    az = tm * ct * cf - kd[2] * (vz - air[2]) / m - g
    if lateral:  # tilted rotors: body x/y force, rotated to the world frame
        bxm, bym = bx / m, by / m
        ax += cp * ct * bxm + (cp * st * sf - sp * cf) * bym
        ay += sp * ct * bxm + (sp * st * sf + cp * cf) * bym
        az += -st * bxm + ct * sf * bym
    if rigid:
        # Eq. 2-14 in body rates; Euler angle rates from Eq. 2-17.
        dp = (mx - kd[3] * w1 - w2 * w3 * cx) / jx
        dq = (my - kd[4] * w2 - w1 * w3 * cy) / jy
        dr = (mz - kd[5] * w3 - w1 * w2 * cz) / jz
        tt = st / ct
        droll = w1 + sf * tt * w2 + cf * tt * w3
        dpitch = cf * w2 - sf * w3
        dyaw = (sf * w2 + cf * w3) / ct
        return (vx, vy, vz, ax, ay, az, droll, dpitch, dyaw, dp, dq, dr)
    # Eq. 2-20 / 3-3: Euler rates stand in for body rates.
    dw1 = (mx - kd[3] * w1 - w2 * w3 * cx) / jx
    dw2 = (my - kd[4] * w2 - w1 * w3 * cy) / jy
    dw3 = (mz - kd[5] * w3 - w2 * w1 * cz) / jz
    return (vx, vy, vz, ax, ay, az, w1, w2, w3, dw1, dw2, dw3)


def _along(s, k, c):
    """s + c k for 12-vectors."""
    return (
        s[0] + c * k[0], s[1] + c * k[1], s[2] + c * k[2], s[3] + c * k[3], s[4] + c * k[4], s[5] + c * k[5],
        s[6] + c * k[6], s[7] + c * k[7], s[8] + c * k[8], s[9] + c * k[9], s[10] + c * k[10], s[11] + c * k[11],
    )  # fmt: skip


def rk4(s, h, w, model, air):
    """One classical Runge-Kutta step of length h with the wrench w and the air's velocity held
    constant (see derivative)."""
    k1 = derivative(s, w, model, air)
    k2 = derivative(_along(s, k1, 0.5 * h), w, model, air)
    k3 = derivative(_along(s, k2, 0.5 * h), w, model, air)
    k4 = derivative(_along(s, k3, h), w, model, air)
    c = h / 6.0
    return (
        s[0] + c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        s[1] + c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        s[2] + c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        s[3] + c * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        s[4] + c * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
        s[5] + c * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
        s[6] + c * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
        s[7] + c * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]),
        s[8] + c * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8]),
        s[9] + c * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9]),
        s[10] + c * (k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10]),
        s[11] + c * (k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11]),
    )


def on_ground(s, slide=0.0):
    """The floor at z = 0: a state below it is put on it, no longer falling (max(vz, 0)).
    ``slide``: the horizontal speed its Coulomb friction takes away while in contact this step,
    mu g h (m/s; 0: a frictionless floor, the thesis' Ch. 6 one); the speed stops at zero."""
    if not s[2] < 0.0:
        return s
    vz = s[5] if not 0.0 > s[5] else 0.0
    vx, vy = s[3], s[4]
    if slide > 0.0:
        v = math.sqrt(vx * vx + vy * vy)
        keep = 0.0 if v <= slide else 1.0 - slide / v
        vx, vy = vx * keep, vy * keep
    return (s[0], s[1], 0.0, vx, vy, vz, s[6], s[7], s[8], s[9], s[10], s[11])
