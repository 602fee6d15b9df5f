"""The quadrotor plant (Ch. 2 and Eq. 3-3) and its fixed-step RK4 integrator.

State vector, 12 floats (SI units, radians):
    0-2   x, y, z           position in the world frame, m
    3-5   vx, vy, vz        velocity in the world frame, m/s
    6-8   roll, pitch, yaw  ZYX Euler angles, rad
    9-11  w1, w2, w3        angular rates, rad/s: the Euler angle rates for the 'simplified'
                            and 'full' models (they assume Euler rates = body rates, as the
                            thesis does after Eq. 2-17), body rates (P, Q, R) for 'rigid_body'

Models:
    simplified  Eq. 3-3: Eq. 2-20/2-21 with all drag coefficients zero (what the thesis simulates)
    full        Eq. 2-20/2-21 with the drag coefficients kd1..kd6 of the vehicle parameters
                (Eq. 2-19 is the same translational motion written in body axes)
    rigid_body  Eq. 2-14/2-15 in body rates with the exact Euler kinematics of Eq. 2-17 and the
                navigation equations 2-21; no small-angle assumption

Parameter uncertainty readings (how mass_scale / inertia_scale enter the plant):
    physical    the plant's mass and inertias are scaled everywhere (m' = s m, J' = s J)
    printed     Eq. 3-14 / 5-29 exactly as printed: only the gyroscopic terms use J', the
                altitude equation keeps the nominal m and the denominators keep the nominal J
"""

import math

from .frames import body_rates_from_euler_rates, euler_rates_from_body_rates
from .params import VehicleParams

MODELS = ("simplified", "full", "rigid_body")
UNCERTAINTY_READINGS = ("physical", "printed")
STATE_SIZE = 12


def initial_state(position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0),
                  attitude=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), model="simplified"):
    """A state vector from initial conditions; ``rates`` are Euler angle rates (rad/s), stored
    as body rates when the model keeps those ('rigid_body')."""
    s = [*map(float, position), *map(float, velocity), *map(float, attitude), *map(float, rates)]
    if model == "rigid_body":
        s[9:12] = body_rates_from_euler_rates(s[6], s[7], s[9], s[10], s[11])
    return s


class Dynamics:
    """Right-hand side of the chosen model for one vehicle and one fault state.

    Rotor forces are an input; mass and inertia scaling is fixed per instance (a new instance
    is built when the uncertainty changes, which is rare).
    """

    def __init__(self, params: VehicleParams, model="simplified", mass_scale=1.0,
                 inertia_scale=1.0, uncertainty_reading="physical"):
        if model not in MODELS:
            raise ValueError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
        if uncertainty_reading not in UNCERTAINTY_READINGS:
            raise ValueError(f"uncertainty_reading must be one of {', '.join(UNCERTAINTY_READINGS)}, "
                             f"got {uncertainty_reading!r}")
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
        self.l, self.ly = params.arm_length, params.yaw_moment_arm
        kd = params.drag if model != "simplified" else (0.0,) * 6
        self.kd = kd

    def __call__(self, s, f):
        f1, f2, f3, f4 = f
        thrust = f1 + f2 + f3 + f4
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
        mx = (f2 - f4) * self.l
        my = (f1 - f3) * self.l
        mz = (f1 - f2 + f3 - f4) * self.ly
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


def euler_rates(state, model):
    """(roll_dot, pitch_dot, yaw_dot) of a state vector, whatever the model stores."""
    if model == "rigid_body":
        return euler_rates_from_body_rates(state[6], state[7], state[9], state[10], state[11])
    return state[9], state[10], state[11]


def body_rates(state, model):
    """Body rates (P, Q, R) of a state vector (for the Euler-rate models, via Eq. 2-17)."""
    if model == "rigid_body":
        return state[9], state[10], state[11]
    return body_rates_from_euler_rates(state[6], state[7], state[9], state[10], state[11])
