"""A yardstick, not part of any engine: the arithmetic of one thesis trial (ch4_rotor_1_loss50:
the simplified model, the thesis' '+' frame, the Lyapunov law with ka = 5, kb = 30, rotor 1 at 50%
from 10 s, 30 s at 1 kHz) written out as one plain-Python loop: no objects, no checks but the
divergence test, a trace row per step, no metrics. The benchmark runs it beside the single-trial
engine, as a whole process each, to say what the engine's structure costs over the arithmetic it
has to do. It is the same arithmetic in the same order: its rows equal the engine's trace
columns bit for bit (test/test_floor.py holds it to that), so the two do the same work.

    python -m quadftc_ros.experiments.floor    prints the loop's CPU time
"""

import math
import time
from array import array


def thesis_trial(steps=30000, dt_ns=1_000_000):
    m, g = 0.612, 9.81
    jx, jy, jz = 0.0154, 0.0154, 0.0309
    sx = sy = sz = 0.305
    kd = (0.0,) * 6
    ka, kb = (5.0,) * 4, (30.0,) * 4
    unit = ((1.0, 1.0, 1.0, 1.0), (0.0, 1.0, 0.0, -1.0), (1.0, 0.0, -1.0, 0.0), (1.0, -1.0, 1.0, -1.0))
    alloc = ((0.25, 0.0, 0.5, 0.25), (0.25, 0.5, 0.0, -0.25), (0.25, 0.0, -0.5, 0.25), (0.25, -0.5, 0.0, -0.25))
    cx, cy, cz = jz - jy, jx - jz, jy - jx
    d30 = math.radians(30.0)
    s = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d30, d30, d30, 0.0, 0.0, 0.0)
    att = (math.radians(10.0),) * 3
    b = (1.0, 1.0, 1.0, 1.0)
    rows = array("d")
    fa = (0.0, 0.0, 0.0, 0.0)  # the thrust delivered over the step before (the trace's f columns)
    pi = math.pi
    limit = math.radians(90.0)

    def wrap(a):
        if -pi < a <= pi:
            return a
        w = math.fmod(a + pi, 2.0 * pi)
        if w <= 0.0:
            w += 2.0 * pi
        return w - pi

    def deriv(s, thrust, mx, my, mz):
        vx, vy, vz = s[3], s[4], s[5]
        w1, w2, w3 = s[9], s[10], s[11]
        cf, sf = math.cos(s[6]), math.sin(s[6])
        ct, st = math.cos(s[7]), math.sin(s[7])
        cp, sp = math.cos(s[8]), math.sin(s[8])
        tm = thrust / m
        return (
            vx, vy, vz,
            tm * (cp * st * cf + sp * sf) - kd[0] * vx / m,
            tm * (sp * st * cf - cp * sf) - kd[1] * vy / m,
            tm * ct * cf - kd[2] * vz / m - g,
            w1, w2, w3,
            (mx - kd[3] * w1 - w2 * w3 * cx) / jx,
            (my - kd[4] * w2 - w1 * w3 * cy) / jy,
            (mz - kd[5] * w3 - w2 * w1 * cz) / jz,
        )  # fmt: skip

    for k in range(steps + 1):
        t_ns = k * dt_ns
        t = t_ns * 1e-9
        if t_ns >= 10_000_000_000:
            b = (0.5, 1.0, 1.0, 1.0)
        roll, pitch, yaw = s[6], s[7], s[8]
        rv = (1.0 + 0.1 * t, *att)
        rr = (0.1, 0.0, 0.0, 0.0)
        x = (s[2], roll, pitch, yaw)
        dx = (s[5], s[9], s[10], s[11])
        v = [0.0] * 4
        lyap = 0.0
        for i in range(4):
            z1 = rv[i] - x[i]
            if i:
                z1 = wrap(z1)
            z2 = rr[i] + ka[i] * z1 - dx[i]
            v[i] = 0.0 + (1.0 - ka[i] * ka[i]) * z1 + (ka[i] + kb[i]) * z2
            lyap += 0.5 * (z1 * z1 + z2 * z2)
        droll, dpitch, dyaw = s[9], s[10], s[11]
        u = (
            m / (math.cos(pitch) * math.cos(roll)) * (v[0] + g),
            ((jz - jy) * dpitch * dyaw + jx * v[1]) / sx,
            ((jx - jz) * droll * dyaw + jy * v[2]) / sy,
            ((jy - jx) * dpitch * droll + jz * v[3]) / sz,
        )
        f = [0.0 + r[0] * u[0] + r[1] * u[1] + r[2] * u[2] + r[3] * u[3] for r in alloc]
        rows.extend((t, *s, math.nan, math.nan, *rv, u[0], u[1] * sx, u[2] * sy, u[3] * sz, lyap, *fa, *b))
        if not math.isfinite(sum(s)) or abs(s[6]) > limit or abs(s[7]) > limit or not math.isfinite(sum(u)):
            break
        if k == steps:
            break
        fa = [bi * fi for bi, fi in zip(b, f)]
        u0 = u1 = u2 = u3 = 0.0
        for i in range(4):
            u0 += unit[0][i] * fa[i]
            u1 += unit[1][i] * fa[i]
            u2 += unit[2][i] * fa[i]
            u3 += unit[3][i] * fa[i]
        h = dt_ns * 1e-9
        th, mx, my, mz = u0, u1 * sx, u2 * sy, u3 * sz
        k1 = deriv(s, th, mx, my, mz)
        c = 0.5 * h
        k2 = deriv(tuple(a + c * bb for a, bb in zip(s, k1)), th, mx, my, mz)
        k3 = deriv(tuple(a + c * bb for a, bb in zip(s, k2)), th, mx, my, mz)
        k4 = deriv(tuple(a + h * bb for a, bb in zip(s, k3)), th, mx, my, mz)
        h6 = h / 6.0
        s = tuple(a + h6 * (b1 + 2.0 * c2 + 2.0 * d + e) for a, b1, c2, d, e in zip(s, k1, k2, k3, k4))
    return rows


if __name__ == "__main__":
    t0 = time.process_time()
    thesis_trial()
    print(time.process_time() - t0)
