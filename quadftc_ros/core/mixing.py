"""Actuator mixing: virtual controls U <-> rotor forces (Eq. 3-2, 4-3..4-6).

U = (u1, u2, u3, u4) = (F1+F2+F3+F4, F2-F4, F1-F3, F1+F3-F2-F4), all in newtons; the
moments are l*u2 (roll), l*u3 (pitch) and yaw_moment_arm*u4 (yaw).

With rotor effectiveness b = (b1..b4), U_A = P_A(b) w where w_i is the command each rotor
gets expressed as nominal thrust (b_i w_i^2 with the nominal b_i). The controller mixes with
the nominal inverse, so physically U_A = P_A(b_hat) P_A^-1 U. (Eq. 4-7 prints the product in
the other order; with one faulty rotor the two orders differ.)
"""


def pa_matrix(b=(1.0, 1.0, 1.0, 1.0)):
    """P_A of Eq. 4-4 for rotor effectiveness b, as a 4x4 nested tuple."""
    b1, b2, b3, b4 = b
    return (
        (b1, b2, b3, b4),
        (0.0, b2, 0.0, -b4),
        (b1, 0.0, -b3, 0.0),
        (b1, -b2, b3, -b4),
    )


def pa_inverse(b=(1.0, 1.0, 1.0, 1.0)):
    """P_A^-1 of Eq. 4-5/4-6 for nominal coefficients b."""
    b1, b2, b3, b4 = b
    return (
        (0.25 / b1, 0.0, 0.5 / b1, 0.25 / b1),
        (0.25 / b2, 0.5 / b2, 0.0, -0.25 / b2),
        (0.25 / b3, 0.0, -0.5 / b3, 0.25 / b3),
        (0.25 / b4, -0.5 / b4, 0.0, -0.25 / b4),
    )


def mix(u):
    """Rotor thrust commands F (N) that realise the virtual control U with healthy rotors."""
    u1, u2, u3, u4 = u
    return (
        0.25 * u1 + 0.5 * u3 + 0.25 * u4,
        0.25 * u1 + 0.5 * u2 - 0.25 * u4,
        0.25 * u1 - 0.5 * u3 + 0.25 * u4,
        0.25 * u1 - 0.5 * u2 - 0.25 * u4,
    )


def unmix(f):
    """Virtual control U produced by rotor forces F."""
    f1, f2, f3, f4 = f
    return (f1 + f2 + f3 + f4, f2 - f4, f1 - f3, f1 + f3 - f2 - f4)


def matmul(a, b):
    """Product of two 4x4 nested sequences (small helper for tests and reports)."""
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)) for i in range(4))
