import random

import pytest

from quadftc_ros.core.faults import FaultState
from quadftc_ros.core.mixing import matmul, mix, pa_inverse, pa_matrix, unmix


def identity(m, tol=1e-12):
    return all(abs(m[i][j] - (1.0 if i == j else 0.0)) < tol for i in range(4) for j in range(4))


@pytest.mark.parametrize("seed", range(5))
def test_pa_times_inverse_is_identity(seed):
    rng = random.Random(seed)
    b = [rng.uniform(0.1, 3.0) for _ in range(4)]
    assert identity(matmul(pa_matrix(b), pa_inverse(b)))
    assert identity(matmul(pa_inverse(b), pa_matrix(b)))


def test_mix_and_unmix_are_inverse():
    u = (6.0, 0.3, -0.2, 0.1)
    assert unmix(mix(u)) == pytest.approx(u, abs=1e-15)


def test_rotor_fault_uses_physical_order():
    # U_A = P_A(b) P_A^-1 U: a thrust-only command on rotor 1 at half effectiveness loses
    # half of rotor 1's share and creates negative pitch and yaw moments (Table 4-1, row b1).
    fs = FaultState(rotor_effectiveness=(0.5, 1.0, 1.0, 1.0))
    u = (4.0, 0.0, 0.0, 0.0)
    ua = unmix(fs.applied_thrust(mix(u)))
    assert ua == pytest.approx((3.5, 0.0, -0.5, -0.5))
    # The printed order P_A^-1 P_A(b) U gives a different result.
    pa, inv = pa_matrix((0.5, 1, 1, 1)), pa_inverse()
    printed = tuple(sum(matmul(inv, pa)[i][k] * u[k] for k in range(4)) for i in range(4))
    assert printed != pytest.approx(ua)


def test_channel_effectiveness_scales_virtual_controls():
    fs = FaultState(channel_effectiveness=(0.2, 0.5, 1.0, 0.8))
    u = (6.0, 0.3, -0.2, 0.1)
    assert unmix(fs.applied_thrust(mix(u))) == pytest.approx((1.2, 0.15, -0.2, 0.08))


# Table 4-1 at hover (equal rotor commands): effect of each fault on (u_A2, u_A3, u_A4).
# Derived from U_A = P_A(b) P_A^-1 U. The thesis prints "decrease" for u_A2 under b3 & b4;
# with F4 reduced, u_A2 = F2 - F4 increases, so that one cell is taken as a misprint.
TABLE_4_1 = {
    (1,): ("none", "decrease", "decrease"),
    (2,): ("decrease", "none", "increase"),
    (3,): ("none", "increase", "decrease"),
    (4,): ("increase", "none", "increase"),
    (1, 4): ("increase", "decrease", "none"),
    (2, 3): ("decrease", "increase", "none"),
    (3, 4): ("increase", "increase", "none"),
    (2, 3, 4): ("none", "increase", "increase"),
    (1, 2, 3, 4): ("none", "none", "none"),
}


@pytest.mark.parametrize("rotors", list(TABLE_4_1))
def test_table_4_1_fault_effects(rotors):
    u = (6.0, 0.0, 0.0, 0.0)
    b = [1.0] * 4
    for r in rotors:
        b[r - 1] = 0.5
    ua = unmix(FaultState(rotor_effectiveness=tuple(b)).applied_thrust(mix(u)))
    assert ua[0] < u[0]
    for value, expected in zip(ua[1:], TABLE_4_1[rotors]):
        got = "none" if abs(value) < 1e-12 else ("increase" if value > 0 else "decrease")
        assert got == expected
