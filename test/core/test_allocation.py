"""Allocation under rotor limits: the unlimited path is the exact pseudo-inverse; with limits the
rotors stay inside them, thrust and roll/pitch come first and yaw is given up first; known
effectiveness redistributes over the healthy rotors."""

import pytest

from quadftc_ros.core.control.allocation import Allocator
from quadftc_ros.core.errors import ParameterError
from quadftc_ros.core.vehicle.geometry import THESIS_GEOMETRY, preset

HOVER = 0.612 * 9.81


def test_unlimited_healthy_allocation_is_the_geometry_s_own_bit_for_bit():
    a = Allocator(THESIS_GEOMETRY)
    u = (6.3, 0.21, -0.17, 0.05)
    r = a.allocate(u)
    assert r.thrust == THESIS_GEOMETRY.allocate(u) and r.achieved == u and not r.any_saturated


@pytest.mark.parametrize("name", ["quad_x", "hexa_x", "octa_x"])
def test_feasible_demand_is_met_exactly_within_limits(name):
    g = preset(name, thrust_min=0.0, thrust_max=2.5 * HOVER / len(preset(name).rotors))
    r = Allocator(g).allocate((HOVER, 0.1, -0.1, 0.5))
    assert r.achieved == pytest.approx((HOVER, 0.1, -0.1, 0.5), abs=1e-9)
    assert r.yaw_scale == 1.0 and not r.any_saturated


def test_yaw_is_given_up_first_and_limits_hold():
    g = preset("quad_x", thrust_min=0.0, thrust_max=3.0)
    r = Allocator(g).allocate((6.0, 1.0, 0.0, 50.0))  # 50 N of yaw "difference" cannot fit
    assert all(0.0 <= f <= 3.0 for f in r.thrust)
    assert r.achieved[:3] == pytest.approx((6.0, 1.0, 0.0), abs=1e-9)  # thrust and roll kept
    assert 0.0 < r.yaw_scale < 1.0 and r.achieved[3] == pytest.approx(50.0 * r.yaw_scale, abs=1e-6)
    assert r.shortfall[3] == pytest.approx(50.0 - r.achieved[3], abs=1e-9)
    assert r.any_saturated


def test_thrust_is_shifted_before_roll_and_pitch_are_cut():
    g = preset("quad_x", thrust_min=0.0, thrust_max=3.0)
    # 11.5 N with a roll demand: roll fits only with less total thrust, so thrust gives way.
    r = Allocator(g).allocate((11.5, 1.0, 0.5, 0.0))
    assert r.achieved[1:3] == pytest.approx((1.0, 0.5), abs=1e-9)
    assert r.achieved[0] < 11.5 and all(0.0 <= f <= 3.0 + 1e-12 for f in r.thrust)


def test_known_rotor_loss_is_redistributed_to_keep_the_wrench():
    g = preset("hexa_x", thrust_min=0.0, thrust_max=3.0)
    a = Allocator(g)
    a.set_effectiveness((1.0, 1.0, 0.5, 1.0, 1.0, 1.0))
    r = a.allocate((HOVER, 0.0, 0.0, 0.0))
    delivered = [f * b for f, b in zip(r.thrust, a.effectiveness)]
    assert g.virtual(delivered) == pytest.approx((HOVER, 0.0, 0.0, 0.0), abs=1e-9)


def test_a_quadrotor_that_lost_a_rotor_gives_up_yaw():
    g = preset("quad_x", thrust_min=0.0, thrust_max=5.0)
    a = Allocator(g)
    a.set_effectiveness((0.0, 1.0, 1.0, 1.0))
    r = a.allocate((HOVER, 0.0, 0.0, 0.0))
    assert r.thrust[0] == 0.0
    assert r.achieved[:3] == pytest.approx((HOVER, 0.0, 0.0), abs=1e-9)  # hover kept, the yaw moment is not
    assert abs(r.achieved[3]) > 1.0
    with pytest.raises(ParameterError, match="expected 4 values in \\[0, 1\\]"):
        a.set_effectiveness((0.5, 1.0, 1.0))


def _margins(name):
    from quadftc_ros.core.control.allocation import hover_margin

    g = preset(name, thrust_min=0.0, thrust_max=2.5 * HOVER / 6)
    out = []
    for r in range(6):
        b = [1.0] * 6
        b[r] = 0.0
        out.append((hover_margin(g, b, HOVER)[0], hover_margin(g, b, HOVER, with_yaw=False)[0]))
    return out


@pytest.mark.slow
def test_attainable_hover_after_losing_one_rotor_of_a_hexarotor():
    # The alternating PNPNPN hexarotor keeps a zero-moment hover only on the edge of its attainable
    # set (margin 0: the opposite rotor at 0 N); PPNNPN keeps it with margin for the four rotors
    # that have a same-spin neighbour and loses it for the other two (Michieletto et al. 2018).
    # Giving up yaw, every single loss leaves 0.8 N of margin on both.
    for zero_moment, yaw_free in _margins("hexa_x"):
        assert zero_moment == pytest.approx(0.0, abs=1e-6) and yaw_free == pytest.approx(0.8, abs=1e-3)
    ppnnpn = _margins("hexa_ppnnpn")
    assert [m > 0.1 for m, _ in ppnnpn] == [True, True, True, True, False, False]
    assert all(m < -0.4 for m, _ in ppnnpn[4:])
    assert all(y == pytest.approx(0.8, abs=1e-3) for _, y in ppnnpn)


@pytest.mark.parametrize(("name", "lost"), [("hexa_x", r) for r in range(6)] + [("hexa_ppnnpn", 4), ("hexa_ppnnpn", 5)])
def test_a_hexarotor_that_lost_a_rotor_gives_up_its_zero_yaw_before_thrust_roll_and_pitch(name, lost):
    # Zero-yaw hover is on the edge (hexa_x: the opposite rotor at 0 N) or outside (PPNNPN 5, 6: a
    # rotor above its limit) of the attainable set; with a yaw moment it is inside with 0.8 N of
    # margin (test_attainable_hover_after_losing_one_rotor_of_a_hexarotor). Every small roll and
    # pitch demand about hover is met exactly, at full thrust, with a yaw moment as near the
    # requested 0 as the limits allow.
    top = 2.5 * HOVER / 6
    g = preset(name, thrust_min=0.0, thrust_max=top)
    a = Allocator(g)
    b = [1.0] * 6
    b[lost] = 0.0
    a.set_effectiveness(b)
    m, yaw_kept = a.matrix
    y = [row[3] for row in m]  # a unit of yaw moment and nothing else
    gave_up = 0
    for roll, pitch in ((0.0, 0.0), (0.2, 0.0), (-0.2, 0.0), (0.0, 0.2), (0.0, -0.2), (0.15, -0.15)):
        r = a.allocate((HOVER, roll, pitch, 0.0))
        assert r.achieved[:3] == pytest.approx((HOVER, roll, pitch), abs=1e-9)
        assert all(-1e-12 <= f <= top + 1e-12 for f in r.thrust) and r.thrust[lost] == 0.0
        if r.yaw_scale == 1.0:
            assert r.achieved[3] == pytest.approx(0.0, abs=1e-9)
            continue
        gave_up += 1
        assert yaw_kept and r.yaw_scale == 0.0 and abs(r.achieved[3]) > 1e-3
        # the yaw moment kept is the smallest that fits: 1e-6 nearer 0 and a rotor leaves its limits
        toward = -1.0 if r.achieved[3] > 0 else 1.0
        nudged = [f + 1e-6 * toward * yi for f, yi in zip(r.thrust, y)]
        assert any(f < -1e-9 or f > top + 1e-9 for f in nudged)
    # hexa_x: a roll or pitch one way needs the yaw given up; PPNNPN 5, 6: hover itself does
    assert gave_up >= (6 if name == "hexa_ppnnpn" else 1)


def test_yaw_moment_is_held_where_it_fits_and_only_its_excess_is_given_up():
    # a hexa_x that lost rotor 1: a yaw request inside the interval that fits is met exactly
    g = preset("hexa_x", thrust_min=0.0, thrust_max=2.5 * HOVER / 6)
    a = Allocator(g)
    a.set_effectiveness((0.0, 1.0, 1.0, 1.0, 1.0, 1.0))
    edge = a.allocate((HOVER, 0.0, 0.0, 0.0)).achieved[3]
    inside = 2.0 * edge
    r = a.allocate((HOVER, 0.0, 0.0, inside))
    assert r.achieved == pytest.approx((HOVER, 0.0, 0.0, inside), abs=1e-9) and r.yaw_scale == 1.0


@pytest.mark.parametrize("name,stuck", [("hexa_ppnnpn", 2.0), ("hexa_ppnnpn", 0.3), ("octa_x", 1.9)])
def test_a_rotor_known_stuck_has_its_thrust_taken_off_what_the_others_give(name, stuck):
    """Rotor 1 delivers ``stuck`` N whatever it is told: told so, the allocator meets a feasible
    wrench exactly with the others, and counts the stuck thrust in what is achieved."""
    n = len(preset(name).rotors)
    g = preset(name, thrust_min=0.0, thrust_max=2.5 * HOVER / n)
    a = Allocator(g)
    a.set_effectiveness((0.0,) + (1.0,) * (n - 1))
    a.set_stuck({0: stuck})
    u = (HOVER, 0.02, -0.01, 0.0)
    r = a.allocate(u)
    assert r.thrust[0] == stuck and sum(r.thrust) == pytest.approx(HOVER, abs=1e-9)
    assert r.achieved == pytest.approx(u, abs=1e-9) and r.shortfall == pytest.approx((0.0,) * 4, abs=1e-9)
    # the wrench the rotors really give, the stuck one included, is what was asked for
    from quadftc_ros.core.vehicle.geometry import virtual

    assert virtual(g.unit, r.thrust) == pytest.approx(u, abs=1e-9)
    # not told of it, the allocation assumes the rotor gives nothing and overshoots by its wrench
    b = Allocator(g)
    b.set_effectiveness((0.0,) + (1.0,) * (n - 1))
    f = list(b.allocate(u).thrust)
    f[0] = stuck
    assert virtual(g.unit, f)[0] == pytest.approx(HOVER + stuck, abs=1e-9)
    with pytest.raises(ParameterError, match="stuck must have effectiveness 0"):
        Allocator(g).set_stuck({0: stuck})


def test_a_rotor_stuck_as_it_was_holds_what_it_was_last_commanded():
    """The controller side of an annunciated rotor_stuck without a thrust (HELD): the allocator
    takes the command it gave that rotor the step before."""
    from quadftc_ros.core.control.step import Belief, ControlStep
    from quadftc_ros.core.faults.state import HELD

    g = preset("hexa_ppnnpn", thrust_min=0.0, thrust_max=2.5 * HOVER / 6)

    class Hover:
        def update(self, t, state, reference):
            from quadftc_ros.core.control.base import new_output

            return new_output((HOVER, 0.0, 0.0, 0.0), 0.0, None, None)

    step = ControlStep(Hover(), g)
    _, before = step(0.0, None, None, None)
    _, after = step(0.001, None, None, Belief((0.0,) + (1.0,) * 5, {0: HELD}))
    assert after.thrust[0] == before.thrust[0] == pytest.approx(HOVER / 6, rel=1e-12)
    assert sum(after.thrust) == pytest.approx(HOVER, abs=1e-9)
    _, healed = step(0.002, None, None, (1.0,) * 6)  # a clear: the rotor is the allocator's again
    assert healed.thrust == pytest.approx((HOVER / 6,) * 6, abs=1e-9) and step.allocator.stuck is None
