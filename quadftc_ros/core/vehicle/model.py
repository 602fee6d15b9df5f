"""The multirotor plant (Ch. 2 and Eq. 3-3) and its fixed-step RK4 integrator.

The plant's state is a ``PlantState`` (named fields, frames and units below). Inside this module
and the integrator it travels as a flat list of 12 floats in the order of ``PlantState.to_vector``
(position, velocity, Euler angles, rates), which keeps RK4 fast; nothing outside reads it by index.

Models:
    simplified  Eq. 3-3: Eq. 2-20/2-21 with all drag coefficients zero (what the thesis simulates)
    full        Eq. 2-20/2-21 with the drag coefficients kd1..kd6 of the vehicle parameters
                (Eq. 2-19 is the same translational motion written in body axes)
    rigid_body  Eq. 2-14/2-15 in body rates with the exact Euler kinematics of Eq. 2-17 and the
                navigation equations 2-21; no small-angle assumption
The first two take the Euler angle rates for the body rates, as the thesis does after Eq. 2-17;
their state carries Euler rates, the rigid body's carries body rates.

Forces and moments come from the vehicle's rotor geometry: u = B_u F (core/vehicle/geometry.py), thrust
u1 along body z, moments (s_x u2, s_y u3, s_z u4). For the thesis' '+' frame these are Eq. 3-2's
sums, in its order, so the thesis scenarios keep their results bit for bit.

Parameter uncertainty readings (how mass_scale / inertia_scale enter the plant):
    physical    the plant's mass and inertias are scaled everywhere (m' = s m, J' = s J)
    printed     Eq. 3-14 / 5-29 exactly as printed: only the gyroscopic terms use J', the
                altitude equation keeps the nominal m and the denominators keep the nominal J
"""

import math
from dataclasses import dataclass

from .frames import body_rates_from_euler_rates, euler_rates_from_body_rates
from .params import VehicleParams

MODELS = ("simplified", "full", "rigid_body")
UNCERTAINTY_READINGS = ("physical", "printed")
RATES_KIND = {"simplified": "euler", "full": "euler", "rigid_body": "body"}
# Where the integrator's vector keeps what (PlantState.to_vector): for the plant's hot loop only.
Z, VZ, ROLL, PITCH = 2, 5, 6, 7


@dataclass(frozen=True)
class PlantState:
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
        return [*self.position, *self.velocity, *self.euler, *self.rates]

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
    """Right-hand side of the chosen model for one vehicle and one fault state.

    Rotor forces are an input; mass and inertia scaling is fixed per instance (a new instance
    is built when the uncertainty changes, which is rare).
    """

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
        self.model = model
        jx, jy, jz = params.inertia
        gx, gy, gz = (j * inertia_scale for j in params.inertia)  # gyroscopic terms
        if uncertainty_reading == "physical":
            m = params.mass * mass_scale
            jx, jy, jz = gx, gy, gz
        else:
            m = params.mass
        self.m, self.g = m, params.gravity
        self.jx, self.jy, self.jz = jx, jy, jz
        self.cx, self.cy, self.cz = (gz - gy), (gx - gz), (gy - gx)
        geo = params.geometry
        self.virtual = geo._virtual  # the compiled sums themselves: this runs four times per RK4 step
        self.sx, self.sy, self.sz = geo.scales
        self.lateral = geo.lateral if geo.has_lateral_force else None
        self.kd = params.drag if model != "simplified" else (0.0,) * 6

    def __call__(self, s, f):
        thrust, ux, uy, uz = self.virtual(f)
        vx, vy, vz = s[3], s[4], s[5]
        roll, pitch, yaw = s[6], s[7], s[8]
        w1, w2, w3 = s[9], s[10], s[11]
        cf, sf = math.cos(roll), math.sin(roll)
        ct, st = math.cos(pitch), math.sin(pitch)
        cp, sp = math.cos(yaw), math.sin(yaw)
        m, kd = self.m, self.kd
        tm = thrust / m
        ax = tm * (cp * st * cf + sp * sf) - kd[0] * vx / m
        ay = tm * (sp * st * cf - cp * sf) - kd[1] * vy / m
        az = tm * ct * cf - kd[2] * vz / m - self.g
        if self.lateral is not None:  # tilted rotors: body x/y force, rotated to the world frame
            bx = sum(c * fi for c, fi in zip(self.lateral[0], f)) / m
            by = sum(c * fi for c, fi in zip(self.lateral[1], f)) / m
            ax += cp * ct * bx + (cp * st * sf - sp * cf) * by
            ay += sp * ct * bx + (sp * st * sf + cp * cf) * by
            az += -st * bx + ct * sf * by
        mx = ux * self.sx
        my = uy * self.sy
        mz = uz * self.sz
        if self.model == "rigid_body":
            # Eq. 2-14 in body rates; Euler angle rates from Eq. 2-17.
            p, q, r = w1, w2, w3
            dp = (mx - kd[3] * p - q * r * self.cx) / self.jx
            dq = (my - kd[4] * q - p * r * self.cy) / self.jy
            dr = (mz - kd[5] * r - p * q * self.cz) / self.jz
            tt = st / ct
            droll = p + sf * tt * q + cf * tt * r
            dpitch = cf * q - sf * r
            dyaw = (sf * q + cf * r) / ct
            return [vx, vy, vz, ax, ay, az, droll, dpitch, dyaw, dp, dq, dr]
        # Eq. 2-20 / 3-3: Euler rates stand in for body rates.
        dw1 = (mx - kd[3] * w1 - w2 * w3 * self.cx) / self.jx
        dw2 = (my - kd[4] * w2 - w1 * w3 * self.cy) / self.jy
        dw3 = (mz - kd[5] * w3 - w2 * w1 * self.cz) / self.jz
        return [vx, vy, vz, ax, ay, az, w1, w2, w3, dw1, dw2, dw3]


def rk4_step(deriv, s, f, h):
    """One classical Runge-Kutta step of length h with the input f held constant."""
    k1 = deriv(s, f)
    s2 = [a + 0.5 * h * b for a, b in zip(s, k1)]
    k2 = deriv(s2, f)
    s3 = [a + 0.5 * h * b for a, b in zip(s, k2)]
    k3 = deriv(s3, f)
    s4 = [a + h * b for a, b in zip(s, k3)]
    k4 = deriv(s4, f)
    h6 = h / 6.0
    return [a + h6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]
