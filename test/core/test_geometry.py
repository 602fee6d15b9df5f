"""Rotor geometry: each preset's effectiveness matrix against values worked out by hand, the
allocation as its exact inverse, and the thesis' P_A (Eq. 4-4) and Table 4-1."""

import math
import random

import pytest

from quadftc_ros.core.errors import ParameterError
from quadftc_ros.core.faults.state import FaultState
from quadftc_ros.core.vehicle.geometry import PRESETS, THESIS_GEOMETRY, Rotor, custom, preset

L, K = 0.305, 0.02
A = L / math.sqrt(2.0)


def pa_matrix(b=(1.0, 1.0, 1.0, 1.0)):
    """P_A of Eq. 4-4, typed from the thesis."""
    b1, b2, b3, b4 = b
    return ((b1, b2, b3, b4), (0.0, b2, 0.0, -b4), (b1, 0.0, -b3, 0.0), (b1, -b2, b3, -b4))


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))] for i in range(len(a))]


def test_thesis_plus_is_p_a_and_its_allocation_is_p_a_inverse_exactly():
    g = THESIS_GEOMETRY
    assert g.scales == (L, L, L)
    assert g.unit == pa_matrix()
    assert g.allocation == (
        (0.25, 0.0, 0.5, 0.25),
        (0.25, 0.5, 0.0, -0.25),
        (0.25, 0.0, -0.5, 0.25),
        (0.25, -0.5, 0.0, -0.25),
    )  # Eq. 4-5 with b = 1, bit for bit
    assert g.B == ((1.0,) * 4, (0.0, L, 0.0, -L), (L, 0.0, -L, 0.0), (L, -L, L, -L))


# Hand-derived B (rows thrust, Mx = y F, My = -x F, Mz = k F) for each preset's rotor numbering.
HAND_B = {
    # PX4 quad x: 1 front right (CCW), 2 rear left (CCW), 3 front left (CW), 4 rear right (CW)
    "quad_x": ((1, 1, 1, 1), (-A, A, A, -A), (-A, A, -A, A), (-K, -K, K, K)),
    # PX4 hexa x: 1 right CW, 2 left CCW, 3 front left CW, 4 rear right CCW, 5 front right CCW, 6 rear left CW
    "hexa_x": (
        (1,) * 6,
        (-L, L, L / 2, -L / 2, -L / 2, L / 2),
        (0.0, 0.0, -L * math.sqrt(3) / 2, L * math.sqrt(3) / 2, -L * math.sqrt(3) / 2, L * math.sqrt(3) / 2),
        (K, -K, K, -K, -K, K),
    ),
}


@pytest.mark.parametrize("name", sorted(HAND_B))
def test_preset_effectiveness_matches_hand_derivation(name):
    g = preset(name)
    for row, hand in zip(g.B, HAND_B[name]):
        assert row == pytest.approx(hand, abs=1e-15)


def test_octa_x_rotors_alternate_spin_around_the_frame_and_balance():
    g = preset("octa_x")
    by_angle = sorted(g.rotors, key=lambda r: math.atan2(r.position[1], r.position[0]))
    assert all(a.km == -b.km for a, b in zip(by_angle, by_angle[1:]))
    assert all(math.hypot(*r.position[:2]) == pytest.approx(L) for r in g.rotors)
    assert sum(g.B[3]) == pytest.approx(0.0, abs=1e-15)  # equal thrusts: no yaw moment


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_allocation_is_a_right_inverse_and_hover_is_equal_thrust(name):
    g = preset(name)
    prod = matmul(g.unit, g.allocation)
    for i in range(4):
        for j in range(4):
            assert prod[i][j] == pytest.approx(1.0 if i == j else 0.0, abs=1e-14)
    hover = g.allocate((6.0, 0.0, 0.0, 0.0))
    assert hover == pytest.approx((6.0 / g.count,) * g.count, abs=1e-14)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_virtual_of_allocate_is_identity(name):
    g = preset(name)
    rng = random.Random(1)
    u = tuple(rng.uniform(-2, 2) for _ in range(4))
    assert g.virtual(g.allocate(u)) == pytest.approx(u, abs=1e-13)
    assert g.wrench(u) == pytest.approx((u[0], u[1] * g.scales[0], u[2] * g.scales[1], u[3] * g.scales[2]))


def test_custom_geometry_equals_the_preset_it_spells_out():
    q = preset("quad_x", 0.17, 0.0244)
    c = custom([list(r.position) for r in q.rotors], [r.direction for r in q.rotors], 0.0244)
    assert c.B == q.B and c.allocation == q.allocation
    signed = custom([list(r.position) for r in q.rotors], km=[r.km for r in q.rotors])
    assert signed.B == q.B


def test_bad_geometries_are_refused_with_the_reason():
    with pytest.raises(ParameterError, match=">= 4 \\[x, y, z\\] positions"):
        custom([[1, 0, 0], [0, 1, 0], [-1, 0, 0]], ["cw", "ccw", "cw"], 0.02)
    with pytest.raises(ParameterError, match="rank < 4"):  # all rotors spin the same way: no yaw control
        custom([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], ["cw"] * 4, 0.02)
    with pytest.raises(ParameterError, match="'cw' or 'ccw'"):
        custom([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], ["cw", "left", "cw", "ccw"], 0.02)
    with pytest.raises(ParameterError, match="unit vector"):
        Rotor((0, 0, 0), 0.02, axis=(0, 0, 2))
    with pytest.raises(ParameterError, match="must be below"):
        preset("quad_x", thrust_min=3.0, thrust_max=1.0)
    with pytest.raises(ParameterError, match="unknown preset"):
        preset("tricopter")


def test_rotor_fault_uses_physical_order():
    # U_A = P_A(b) P_A^-1 U: a thrust-only command on rotor 1 at half effectiveness loses
    # half of rotor 1's share and creates negative pitch and yaw moments (Table 4-1, row b1).
    g = THESIS_GEOMETRY
    fs = FaultState(rotor_effectiveness=(0.5, 1.0, 1.0, 1.0))
    u = (4.0, 0.0, 0.0, 0.0)
    ua = g.virtual(fs.applied_thrust(g.allocate(u), g))
    assert ua == pytest.approx((3.5, 0.0, -0.5, -0.5))
    # The printed order P_A^-1 P_A(b) U gives a different result.
    printed = [sum(r[k] * x for k, x in enumerate(u)) for r in matmul(g.allocation, pa_matrix((0.5, 1, 1, 1)))]
    assert printed != pytest.approx(ua)


@pytest.mark.parametrize("name", ["thesis_plus", "hexa_x", "octa_x"])
def test_channel_effectiveness_scales_virtual_controls(name):
    g = preset(name)
    fs = FaultState(rotor_effectiveness=(1.0,) * g.count, channel_effectiveness=(0.2, 0.5, 1.0, 0.8))
    u = (6.0, 0.3, -0.2, 0.1)
    assert g.virtual(fs.applied_thrust(g.allocate(u), g)) == pytest.approx((1.2, 0.15, -0.2, 0.08))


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
    g = THESIS_GEOMETRY
    u = (6.0, 0.0, 0.0, 0.0)
    b = [1.0] * 4
    for r in rotors:
        b[r - 1] = 0.5
    ua = g.virtual(FaultState(rotor_effectiveness=tuple(b)).applied_thrust(g.allocate(u), g))
    assert ua[0] < u[0]
    for value, expected in zip(ua[1:], TABLE_4_1[rotors]):
        got = "none" if abs(value) < 1e-12 else ("increase" if value > 0 else "decrease")
        assert got == expected
