"""The batch engine's SIMD lanes (batch/lanes.py) against the single-trial engine's step functions
(which the one-by-one loop compiles as they are): their sine and cosine, each pass that has a
scalar counterpart, and whole trials on every path a member can take in lanes."""

import math
import re
from pathlib import Path

import pytest

np = pytest.importorskip("numpy")
pytest.importorskip("numba", reason="the batch engine needs the package's 'batch' extra")
pytestmark = pytest.mark.compiled

from numba import njit  # noqa: E402
from test_batch import COMPARED, FLIGHT_ADAPTIVE, differences  # noqa: E402  (test/core is on the path)

from quadftc_ros.batch import lanes as L  # noqa: E402
from quadftc_ros.batch import layout  # noqa: E402
from quadftc_ros.batch.engine import MIN_BLOCK, _Group, member_result, run_batch  # noqa: E402
from quadftc_ros.core.control.allocation import Allocator, _shifted, allocate  # noqa: E402
from quadftc_ros.core.scenario import list_scenarios, load_scenario  # noqa: E402
from quadftc_ros.core.sim.engine import run_offline  # noqa: E402
from quadftc_ros.core.vehicle.frames import wrap_angle  # noqa: E402
from quadftc_ros.core.vehicle.geometry import preset  # noqa: E402
from quadftc_ros.core.vehicle.state import measure, measure_odometry  # noqa: E402

S = L.STRIDE


@njit
def _sincos_all(xs, out):
    for i in range(xs.shape[0]):
        out[0, i], out[1, i] = L.sincos(xs[i])


@njit
def _sincos_small_all(xs, out):
    for i in range(xs.shape[0]):
        out[0, i], out[1, i] = L.sincos_small(xs[i])


@njit(error_model="numpy")  # as in the lanes: 0/0 is NaN there, not an exception
def _inverse_all(ys, xs, out):
    for i in range(xs.shape[0]):
        out[0, i] = L.atan2(ys[i], xs[i])
        c = max(-1.0, min(1.0, xs[i]))
        out[1, i], out[2, i] = L.asin(c), L.acos(c)


@njit
def _wrap_all(xs, out):
    for i in range(xs.shape[0]):
        out[i] = L._wrap(xs[i])


def row(W, r):
    return W[r * S : r * S + L.LANES]


def test_sincos_is_libm_to_the_last_bit_or_two():
    rng = np.random.default_rng(7)
    xs = np.concatenate(
        [
            rng.uniform(-4.0, 4.0, 200_000),
            rng.uniform(-1e5, 1e5, 50_000),
            np.arange(-64, 65) * (math.pi / 4),  # quadrant edges
            [0.0, -0.0, 1e-300, -1e-300, 5e-324, math.pi, -math.pi, 1e5],
        ]
    )
    out = np.empty((2, xs.size))
    _sincos_all(xs, out)
    assert np.max(np.abs(out[0] - np.sin(xs))) <= 2.5e-16
    assert np.max(np.abs(out[1] - np.cos(xs))) <= 2.5e-16
    small = xs[np.abs(xs) < math.pi / 4]
    same = np.empty((2, small.size))
    _sincos_small_all(small, same)
    _sincos_all(small, out[:, : small.size])
    assert (same == out[:, : small.size]).all()  # within pi/4 the reduction does nothing: the same bits
    bad = np.array([math.inf, -math.inf, math.nan])
    out = np.empty((2, 3))
    _sincos_all(bad, out)
    assert np.isnan(out).all()  # as libm: no finite answer for a non-finite angle


def test_atan2_asin_acos_are_libm_to_two_or_three_units_in_the_last_place():
    rng = np.random.default_rng(11)
    n = 200_000
    scale = rng.choice([1e-9, 1e-3, 1.0, 1e3], (2, n))
    ys, xs = rng.normal(size=n) * scale[0], rng.normal(size=n) * scale[1]
    edges = [(0.0, 0.0), (-0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
    ys = np.concatenate([ys, [y for y, _ in edges], np.zeros(7)])
    xs = np.concatenate([xs, [x for _, x in edges], [1.0, -1.0, 0.5, -0.5, 1 - 1e-16, 1e-300, 0.7071067811865476]])
    out = np.empty((3, xs.size))
    _inverse_all(ys, xs, out)

    def ulps(got, ref):
        return np.max(np.abs(got - ref) / np.spacing(np.maximum(np.abs(ref), 1e-300)))

    ref = np.arctan2(ys, xs)
    assert ulps(out[0], ref) <= 2.0
    assert (np.signbit(out[0]) == np.signbit(ref)).all()  # signed zeros and the reflections' signs too
    c = np.clip(xs, -1.0, 1.0)
    assert ulps(out[1], np.arcsin(c)) <= 3.0
    assert ulps(out[2], np.arccos(c)) <= 2.0


def test_wrap_is_wrap_angle():
    rng = np.random.default_rng(3)
    xs = np.concatenate([rng.uniform(-50.0, 50.0, 20_000), [math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 0.0]])
    out = np.empty(xs.size)
    _wrap_all(xs, out)
    ref = np.array([wrap_angle(x) for x in xs])
    inside = (-math.pi < xs) & (xs <= math.pi)
    assert (out[inside] == xs[inside]).all()  # untouched where it is already in range, as wrap_angle
    assert np.max(np.abs(out - ref)) <= 1e-13
    assert ((-math.pi < out) & (out <= math.pi)).all()


def test_the_block_rows_lie_apart():
    rows = sorted(L.LAYOUT.values())
    for (a, n), (b, _) in zip(rows, rows[1:]):
        assert a + n <= b, (a, n, b)
    assert rows[-1][0] + rows[-1][1] == L.NR
    # every row constant of the module is in the layout (the vehicle's 8 as one entry)
    src = Path(L.__file__).read_text()
    names = set(re.findall(r"\b([RPGAM]_[A-Z0-9_]+)\b", src)) - {"P_MASS", "P_G", "P_JX", "P_JY", "P_JZ"}
    names -= {"P_SX", "P_SY", "P_SZ", "P_VEHICLE"}
    assert names <= set(L.LAYOUT), names - set(L.LAYOUT)
    assert (S * 8) % 4096 and (2 * S * 8) % 4096  # no two neighbouring rows 4 KiB apart


def rr(row, i):
    """Rotor i's row in a group of one row per rotor (lanes.rotor_row)."""
    return row + (i if i < 4 else L.SHIFT + i - 4)


def _allocator_lanes(rng, geometry_names):
    """A block of random allocation problems: each lane an allocator (of a random geometry, with
    and without limits, some with a rotor believed weaker or lost) and a random virtual control."""
    W = np.zeros(L.NR * S)
    lanes = []
    share = 0.65 * 9.81 / 4
    for j in range(L.LANES):
        name = geometry_names[j % len(geometry_names)]
        if j % 5:  # limited (a fifth without limits: the plain allocator)
            geo = preset(name, thrust_min=0.0 if j % 3 else -0.2 * share, thrust_max=share * rng.uniform(1.2, 3.0))
        else:
            geo = preset(name)
        n = geo.count
        alloc = Allocator(geo)
        if j % 4 in (1, 3):  # a rotor believed weaker, or (j % 4 == 3) lost: yaw given up on a quadrotor
            known = [1.0] * n
            known[rng.integers(n)] = rng.uniform(0.2, 0.9) if j % 4 == 1 else 0.0
            alloc.set_effectiveness(known)
        spread = 0.3 if j % 6 else 3.0  # every sixth: roll/pitch moments no shift can fit
        u = (n * share * rng.uniform(0.2, 2.0), *rng.normal(0.0, spread, 3) * share)
        lo, hi_ = geo.thrust_limits()
        m = np.array(alloc.matrix[0])
        for i in range(4):
            W[(L.R_U + i) * S + j] = u[i]
        for i in range(n):
            W[rr(L.P_LO, i) * S + j], W[rr(L.P_HI, i) * S + j] = lo[i], hi_[i]
            W[rr(L.G_KNOWN, i) * S + j] = alloc.effectiveness[i]
            with np.errstate(divide="ignore"):  # (a lost rotor: inf, as in the lanes)
                W[rr(L.G_INV_D, i) * S + j] = 1.0 / m[i, 0]
                W[rr(L.G_INV_M3, i) * S + j] = 1.0 / m[i, 3]
            for c in range(4):  # (by columns)
                W[rr(L.G_M + 4 * c, i) * S + j] = m[i, c]
                W[rr(L.P_GA + 4 * c, i) * S + j] = geo.allocation[i][c]
        W[L.G_YAW * S + j] = alloc.matrix[1]
        W[L.G_PLAIN * S + j] = alloc._plain
        if n == 4:
            L.pair_rows(W, j)
        lanes.append((u, m, np.array(geo.allocation), alloc, np.array(lo), np.array(hi_)))
    return W, lanes


@pytest.mark.parametrize(
    "geometries", [["thesis_plus", "quad_x"], ["hexa_x", "hexa_ppnnpn"], ["octa_x"]], ids=["quad", "hexa", "octa"]
)
def test_the_allocation_in_lanes_is_the_allocators(geometries):
    """Saturated and not, shifted, with the yaw part cut to a fraction, with the zero yaw moment
    given up before thrust (yaw kept, roll and pitch needing a shift: _given_up_yaw's corners and
    intervals on a quadrotor): the lanes' answer is the scalar allocator's; where roll and pitch fit
    at no shift and no yaw moment (its bisection), or, on six and eight rotors, the zero yaw moment
    is given up, the lane is flagged and the scalar path gives the allocator's answer exactly."""
    rng = np.random.default_rng(11)
    W, lanes = _allocator_lanes(rng, geometries)
    n = preset(geometries[0]).count
    rotors = tuple(range(n))
    L._allocate(W, rotors, True)
    given_up = row(W, L.R_FLAG) == 2.0
    L._given_up_yaw(W, rotors)
    L._vertices(W, rotors)
    flagged = row(W, L.R_FLAG).copy()
    assert set(flagged) <= {0.0, 1.0}
    cut = shifted = 0
    for j, (u, m, _, alloc, lo, hi) in enumerate(lanes):
        a = alloc.allocate(u)  # the allocator's own answer
        cmd, sat = np.array(a.thrust), a.any_saturated
        got = np.array([W[rr(L.R_CMD, i) * S + j] for i in range(n)])
        base_rp = m[:, 0] * u[0] + (m[:, 1] * u[1] + m[:, 2] * u[2])
        if flagged[j]:
            tmp = np.empty(n)
            # flagged only where no shift fits roll and pitch as they are and, with yaw kept, no
            # yaw moment and shift do either
            assert not _shifted(base_rp, m[:, 0].copy(), lo, hi, tmp), j
            continue
        assert np.max(np.abs(got - cmd)) <= 1e-12 * max(1.0, np.max(np.abs(cmd))), (j, got, cmd)
        assert bool(W[L.A_SAT * S + j]) == sat, j
        shifted += not alloc._plain and not ((lo <= base_rp) & (base_rp <= hi)).all()
        cut += not alloc._plain and not np.allclose(got, np.clip(base_rp + 0 * m[:, 0] + m[:, 3] * u[3], lo, hi))
    # every path was taken
    assert flagged.sum() >= 3 and shifted >= 5 and cut >= 10 and given_up.sum() >= 5, (
        flagged.sum(),
        shifted,
        cut,
        given_up.sum(),
    )
    assert (given_up & (flagged == 0.0)).sum() >= 5  # the yaw moment given up in lanes, not the scalar path
    alive = np.ones(L.LANES, np.bool_)
    L._allocate_scalar(W, alive, np.empty(4), np.empty((n, 4)), np.empty(n), np.empty(n), np.empty(n),
                       np.empty(n), np.zeros(n, np.bool_), np.empty((6, n)))  # fmt: skip
    cmd, work, sat = [0.0] * n, [[0.0] * n for _ in range(6)], [False] * n
    for j, (u, m, _, alloc, lo, hi) in enumerate(lanes):
        if flagged[j]:  # the allocator's step function itself, as Python, against its compiled self
            allocate(u, m.tolist(), alloc.matrix[1], alloc.effectiveness, lo, hi, work, cmd, sat)
            assert [W[rr(L.R_CMD, i) * S + j] for i in range(n)] == cmd, j


@pytest.mark.parametrize("rigid", [False, True])
def test_a_step_whose_stage_leaves_pi_over_4_is_taken_again_with_the_same_bits_as_the_general_pass(rigid):
    """_rk4 tries the unreduced sine where every lane's attitude starts within pi/4; a lane whose
    RK4 stage leaves that range keeps its state and is stepped again with the reduced sine. Its
    new state must be bit for bit the one the general pass gives (a block with one lane tilted
    past pi/4 from the start, which takes the general pass for all of its lanes)."""
    rng = np.random.default_rng(3)
    h = 1e-3
    W = np.zeros(L.NR * S)
    for j in range(L.LANES):
        s = rng.normal(0.0, 0.2, 12)
        if j % 2 == 0:  # roll just inside pi/4 and rolling out of it within the step
            s[6], s[9] = math.pi / 4 - 2e-4, 2.0 + rng.uniform(0.0, 1.0)
        if j % 6 == 1:  # pitch just inside and pitching out of it
            s[7], s[10] = -(math.pi / 4 - 1e-4), -0.8
            s[9] = s[11] = 0.0
        for i in range(12):
            W[(L.R_S + i) * S + j] = s[i]
        for i, a in enumerate((s[6], s[6], s[7], s[7], s[8], s[8])):
            W[(L.R_TRIG + i) * S + j] = math.sin(a) if i % 2 == 0 else math.cos(a)
        for i, v in enumerate((1 / 1.4, 1 / 0.03, 1 / 0.031, 1 / 0.05)):
            W[(L.G_INV + i) * S + j] = v
        for i, v in enumerate((1.4, 0.03, 0.031, 0.05, 0.019, -0.02, 0.001)):
            W[(L.G_DYN + i) * S + j] = v
        for i, v in enumerate((14.0 + rng.normal(), *rng.normal(0.0, 0.01, 3))):
            W[(L.R_WRENCH + i) * S + j] = v
        W[L.P_G * S + j] = 9.81
    general, start = W.copy(), W.copy()
    general[(L.R_S + 8) * S + L.LANES - 1] = 1.2  # the last lane's yaw past pi/4: the general pass for all
    L._rk4(W, h, rigid, False, True)
    L._rk4(general, h, rigid, False, True)
    redone = W[L.R_REDO * S : L.R_REDO * S + L.LANES] != 0.0
    assert redone[0 : L.LANES - 1 : 2].all() and not redone[3::6].any()
    assert redone[1::6].all()
    for i in range(12):
        a = W[(L.R_S + i) * S : (L.R_S + i) * S + L.LANES - 1]
        b = general[(L.R_S + i) * S : (L.R_S + i) * S + L.LANES - 1]
        assert np.array_equal(a, b), i
    roll = slice((L.R_S + 6) * S, (L.R_S + 6) * S + L.LANES - 1)
    assert (W[roll] > start[roll])[0::2].all()  # the redone lanes did step (rolling on out of pi/4)


@pytest.mark.parametrize("odometry", [False, True])
@pytest.mark.parametrize("rigid", [False, True])
def test_the_measurement_in_lanes_is_the_plants(rigid, odometry):
    """Canonical roll and pitch in lanes, with the yaw wrapped where it is past 180 deg (a spinning
    vehicle's, 40 turns on), the others (roll past 180 deg) flagged and measured by the scalar path:
    each lane's measurement is the single-trial engine's, the exact one or the odometry's round trip
    (the identity where roll and pitch are canonical but for the yaw's turns, to rounding)."""
    rng = np.random.default_rng(5)
    W = np.zeros(L.NR * S)
    states = rng.normal(0.0, 1.0, (L.LANES, 12))
    states[:, 6:9] = rng.uniform(-1.2, 1.2, (L.LANES, 3))
    states[::7, 8] = 3.6  # yaw past pi
    states[1::7, 8] = -40 * 2 * math.pi - 1.0  # and 40 turns past -pi
    states[3::11, 6] = -3.3  # roll past -pi
    for j in range(L.LANES):
        for i in range(12):
            W[(L.R_S + i) * S + j] = states[j, i]
        W[L.P_ODOM * S + j] = odometry
    assert not L._small(W, L.R_S)
    L._measure(W, rigid, False)
    flagged = row(W, L.R_FLAG).copy()
    outside = (np.abs(states[:, 7]) > math.pi / 2) | (np.abs(states[:, 6]) > math.pi)
    assert (flagged != 0).tolist() == outside.tolist() and outside.sum() >= 10
    L._measure_scalar(W, np.ones(L.LANES, np.bool_), rigid, np.empty(12))
    for j in range(L.LANES):
        s = tuple(states[j].tolist())
        m = np.array(measure_odometry(s, rigid) if odometry else measure(s, rigid))
        got = np.array([W[(L.R_MEAS + i) * S + j] for i in range(12)])
        assert np.max(np.abs(got - m)) <= 1e-13 * max(1.0, np.max(np.abs(m))), j
        # the measured attitude's sines and cosines, for the controllers
        trig = [W[(L.R_CTRIG + i) * S + j] for i in range(2)] + [W[(L.R_STRIG + i) * S + j] for i in range(4)]
        want = [math.cos(m[6]), math.cos(m[7]), math.sin(m[6]), math.sin(m[7]), math.sin(m[8]), math.cos(m[8])]
        assert trig == pytest.approx(want, abs=1e-15)


# ch5's gains, with the estimates frozen while the allocation saturates (see the last test for why)
ADAPTIVE = {"type": "adaptive", "c1": [302.0, 416.0, 408.0, 390.0], "c2": [18.0, 14.0, 15.0, 12.8],
            "gamma": [0.01, 0.015, 0.0146, 0.013], "alpha_initial": [1.0, 1.0, 1.0, 1.0]}  # fmt: skip
ADAPTIVE_FROZEN = {**ADAPTIVE, "freeze_on_saturation": True}


def _variants():
    """Members that take every path of the lanes."""
    share = 0.65 * 9.81 / 4  # the thesis vehicle's hover share per rotor
    limited = {"actuators": {"thrust_min": 0.0, "thrust_max": 2.5 * share}}
    loss = [{"time": 0.4, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5}]
    return [
        load_scenario("ch4_rotor_1_loss50", {"duration": 1.0, "events": loss, **limited}),  # shift, yaw cut
        load_scenario(
            "ch4_rotor_1_loss50", {"duration": 1.0, "events": loss, "actuators": {"thrust_max": 1.2 * share}}
        ),
        load_scenario("ch4_rotor_1_loss50", {"duration": 0.8, "events": loss, "model": "rigid_body"}),
        load_scenario("ch4_rotor_1_loss50", {"duration": 0.8, "events": loss, "model": "full", "physics_substeps": 3}),
        load_scenario(
            "ch4_fault_free",
            {
                "duration": 0.6,
                "ground": True,
                "initial": {"position": [0, 0, 0.05]},
                "reference": {"altitude_initial": -0.5, "altitude_rate": 0.0},
            },
        ),  # fmt: skip
        load_scenario(
            "ch5_adaptive_loss80_uncertainty50",
            {
                "duration": 0.9,
                **limited,
                "controller": ADAPTIVE_FROZEN,
                "events": [
                    {"time": 0.2, "type": "channel_loss", "channels": [1, 2, 3, 4], "effectiveness": 0.3},
                    {"time": 0.5, "type": "uncertainty", "mass_scale": 0.6, "inertia_scale": 1.4},
                ],
            },
        ),  # fmt: skip
        load_scenario(
            "ch4_rotors_14_loss80",
            {
                "duration": 0.7,
                "events": [
                    {"time": 0.0, "type": "rotor_loss", "rotors": [1, 4], "effectiveness": 0.2, "annunciated": False},
                    {"time": 0.3, "type": "rotor_failure", "rotors": [2]},
                ],
            },
        ),  # fmt: skip
        load_scenario("frame_quad_x_fault_free", {"duration": 0.5, **limited}),
        # diverges at 0.674 s, tumbling through a non-canonical attitude (the scalar measurement)
        load_scenario(
            "ch4_fault_free", {"duration": 1.0, "events": [{"time": 0.1, "type": "rotor_failure", "rotors": [1]}]}
        ),
        # the flight vehicle: position loop, odometry, lag, 2 physics substeps; waypoints that move
        # and turn (the tilt limit acts), an annunciated loss under way
        load_scenario(
            "flight_quad_x_rotor1_loss50",
            {
                "duration": 1.0,
                "reference": {"mode": "position", "waypoints": WAYPOINTS},
                "events": [
                    {"time": 0.5, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5, "annunciated": True}
                ],
            },
        ),  # fmt: skip
        load_scenario(
            "flight_quad_x_adaptive_channel_loss50",
            {
                "duration": 0.8,
                "reference": {"mode": "position", "waypoints": WAYPOINTS},
                "events": [{"time": 0.3, "type": "channel_loss", "channels": [1, 2, 3, 4], "effectiveness": 0.5}],
            },
        ),  # fmt: skip
        # the exact measurement and no lag, one physics step, a mass change
        load_scenario(
            "flight_quad_x_rotor1_loss50",
            {
                "duration": 0.6,
                "measurement": "exact",
                "physics_substeps": 1,
                "actuators": {"thrust_min": 0.0, "thrust_max": 3.75},
                "events": [{"time": 0.2, "type": "uncertainty", "mass_scale": 1.2}],
            },
        ),  # fmt: skip
        # silent degradation ramps, the second starting while the first is under way
        load_scenario(
            "flight_quad_x_rotor1_degradation50",
            {
                "duration": 1.0,
                "events": [
                    {"time": 0.2, "type": "rotor_degradation", "rotors": [1], "effectiveness": 0.4, "duration": 0.5},
                    {"time": 0.4, "type": "rotor_degradation", "rotors": [1, 3], "effectiveness": 0.7, "duration": 0.3},
                ],
            },
        ),  # fmt: skip
        load_scenario(
            "ch4_rotor_1_loss50",
            {
                "duration": 0.8,
                **limited,
                "events": [
                    {"time": 0.1, "type": "rotor_degradation", "rotors": [2], "effectiveness": 0.3, "duration": 0.4}
                ],
            },
        ),  # fmt: skip
        # a rotor failure annunciated to the allocator: yaw given up (its allocation has a zero row)
        load_scenario(
            "flight_quad_x_rotor1_loss50",
            {"duration": 1.0, "events": [{"time": 0.4, "type": "rotor_failure", "rotors": [1], "annunciated": True}]},
        ),
        # leaves the box around its waypoint at once (60 m away)
        load_scenario(
            "flight_quad_x_rotor1_loss50",
            {"duration": 0.2, "reference": {"mode": "position", "waypoints": [{"time": 0.0, "position": [60, 0, 2]}]}},
        ),
        # turned to 178 deg, a failed rotor: the vehicle spins about its yaw axis, turn after turn
        # (the scalar odometry, its yaw past 180 deg), and holds its position
        load_scenario(
            "flight_quad_x_rotor1_loss50",
            {
                "duration": 3.0,
                "reference": {
                    "mode": "position",
                    "waypoints": [{"time": 0.0, "position": [0, 0, 2], "yaw_deg": 178.0}],
                },
                "events": [{"time": 0.8, "type": "rotor_failure", "rotors": [1]}],
            },
        ),  # fmt: skip
    ]


WAYPOINTS = [
    {"time": 0.0, "position": [0.0, 0.0, 2.0]},
    {"time": 0.25, "position": [1.0, -0.5, 2.5], "yaw_deg": 30.0},
    {"time": 0.6, "position": [0.0, 0.3, 1.5], "yaw_deg": -20.0},
]


@pytest.mark.slow
def test_lanes_agree_with_the_one_by_one_loop_on_every_path():
    """Limits (shifted, yaw cut, and bisected), three models, substeps, the ground, channel
    losses and mass changes mid-trial, silent and failed rotors, a quad_x frame, a member that
    diverges through a non-canonical attitude; a full block and part-filled ones."""
    variants = _variants()
    # a full block and a part-filled one of the first kind, part-filled ones of the others
    scenarios = [variants[0]] * (L.LANES + 20) + [v for v in variants[1:] for _ in range(MIN_BLOCK)]
    grp = _Group(scenarios, False)
    blocks = grp.lane_blocks()
    assert sum(len(b) for b in blocks) == len(scenarios) and max(len(b) for b in blocks) == L.LANES
    lanes = _Group(scenarios, False)
    lanes.run(lanes=True)
    grp.run(lanes=False)
    assert lanes.in_lanes == len(scenarios) and grp.in_lanes == 0
    problems = []
    for j, sc in enumerate(scenarios):
        a, b = member_result(sc, lanes.M.out[j]), member_result(sc, grp.M.out[j])
        problems += differences({k: b.get(k) for k in COMPARED}, {k: a.get(k) for k in COMPARED}, f"{sc.name}[{j}]")
        problems += differences(b["final_state"], a["final_state"], f"{sc.name}[{j}].final_state")
    assert problems == []
    # and against the single-trial engine itself, for each kind once
    for sc in variants:
        single, _ = run_offline(sc)
        res = member_result(sc, lanes.M.out[scenarios.index(sc)])
        assert differences({k: single.get(k) for k in COMPARED}, {k: res.get(k) for k in COMPARED}) == [], sc.name


def _lanes_against_one_by_one(scenarios):
    """The members run in lanes and one by one (run_batch): the lanes' results, and where the two
    differ (the compared metrics and the final state, beyond 1e-9)."""
    lanes, one = run_batch(scenarios, lanes=True), run_batch(scenarios, lanes=False)
    problems = []
    for j, sc in enumerate(scenarios):
        a, b = lanes[j], one[j]
        problems += differences({k: b.get(k) for k in COMPARED}, {k: a.get(k) for k in COMPARED}, f"{sc.name}[{j}]")
        problems += differences(b["final_state"], a["final_state"], f"{sc.name}[{j}].final_state")
        problems += differences(b["final_estimates"], a["final_estimates"], f"{sc.name}[{j}].final_estimates")
    return lanes, problems


def _more_rotors():
    """Six and eight rotors on every path the lanes have for them: rotor 1 failing (the zero yaw
    moment given up, _vertices), a silent failure, a ramp and a channel loss on rotors past the
    fourth (their rows past SHIFT), waypoints that turn, an octorotor."""
    return [
        load_scenario(
            "flight_hexa_x_rotor1_failure",
            {
                "duration": 1.2,
                "reference": {"mode": "position", "waypoints": WAYPOINTS},
                "events": [{"time": 0.4, "type": "rotor_failure", "rotors": [1], "annunciated": True}],
            },
        ),  # fmt: skip
        load_scenario(
            "flight_hexa_ppnnpn_rotor1_failure",
            {"duration": 1.0, "events": [{"time": 0.3, "type": "rotor_failure", "rotors": [5]}]},
        ),
        load_scenario(
            "flight_hexa_ppnnpn_rotor1_failure",
            {
                "duration": 1.0,
                "events": [
                    {"time": 0.1, "type": "rotor_degradation", "rotors": [6], "effectiveness": 0.4, "duration": 0.4},
                    {"time": 0.6, "type": "channel_loss", "channels": [1, 2, 3, 4], "effectiveness": 0.7},
                ],
            },
        ),  # fmt: skip
        load_scenario(
            "flight_hexa_x_rotor1_failure",
            {
                "duration": 1.0,
                "vehicle": {"geometry": "octa_x", "arm_length": 0.305, "torque_ratio": 0.02},
                "reference": {"mode": "position", "waypoints": WAYPOINTS},
                "events": [{"time": 0.3, "type": "rotor_failure", "rotors": [7], "annunciated": True}],
            },
        ),  # fmt: skip
    ]


@pytest.mark.slow
def test_six_and_eight_rotors_in_lanes_agree_with_the_one_by_one_loop_and_the_single_trial_engine():
    """The lanes compiled for six and for eight rotors (the rotor count is the length of the passes'
    ``rotors`` tuple): each member as the one-by-one loop and the single-trial engine fly it, to
    1e-9, and none of them diverges (the lanes' vertex search finds the yaw moment the allocator
    gives up the zero one for)."""
    variants = _more_rotors()
    scenarios = [v for v in variants for _ in range(MIN_BLOCK)]
    lanes, problems = _lanes_against_one_by_one(scenarios)
    assert problems == []
    for k, sc in enumerate(variants):
        grp = _Group([sc] * MIN_BLOCK, False)
        assert sum(len(b) for b in grp.lane_blocks()) == MIN_BLOCK, sc.name  # (in lanes, not one by one)
        single, _ = run_offline(sc)
        res = lanes[k * MIN_BLOCK]
        assert differences({k: single.get(k) for k in COMPARED}, {k: res.get(k) for k in COMPARED}) == [], sc.name
        assert not res["diverged"], sc.name


def _recoveries():
    """The spin recovery on each path it has in lanes: one rotor lost on the way to a waypoint (its
    partner braking, then idled), two opposing rotors lost (no partner), a rotor lost at the first
    step from an upset (engaged at t = 0, the partner braking the turn it can reach), and behind the
    adaptive law (which no longer runs once it has engaged: no final estimates, as in the trace)."""

    def failure(t, rotors):
        return [{"time": t, "type": "rotor_failure", "rotors": rotors, "annunciated": True}]

    waypoints = [{"time": 0.0, "position": [0.0, 0.0, 2.0]}, {"time": 0.3, "position": [1.0, 0.0, 2.0]}]
    upset = {"position": [0.0, 0.0, 10.0], "attitude_deg": [30.0, -20.0, 0.0], "rates_deg": [150.0, -90.0, 0.0]}
    adaptive = {**FLIGHT_ADAPTIVE, "recovery": {"mode": "spin"}}
    return [
        load_scenario(
            "flight_quad_x_rotor2_failure_waypoints",
            {"duration": 3.0, "reference": {"mode": "position", "waypoints": waypoints}, "events": failure(0.6, [2])},
        ),
        load_scenario("flight_quad_x_rotors12_failure", {"duration": 2.0, "events": failure(0.5, [1, 2])}),
        load_scenario("flight_quad_x_rotor1_failure", {"duration": 2.0, "initial": upset, "events": failure(0.0, [3])}),
        load_scenario(
            "flight_quad_x_rotor1_failure",
            {"duration": 2.0, "controller": adaptive, "events": failure(0.5, [4])},
        ),
    ]


@pytest.mark.slow
def test_the_spin_recovery_in_lanes_agrees_with_the_one_by_one_loop_and_the_single_trial_engine():
    """Members with the spin recovery run in lanes (its engagement and step are the one-by-one
    loop's, lane by lane; the rest of the step in lanes) and give what the one-by-one loop and the
    single-trial engine give, to 1e-9: the engagement, its time (the first step at or after the
    fault), the metrics and the final state of a vehicle spinning past spin_min."""
    variants = _recoveries()
    scenarios = [v for v in variants for _ in range(MIN_BLOCK)]
    grp = _Group(scenarios, False)
    assert sum(len(b) for b in grp.lane_blocks()) == len(scenarios)
    lanes, problems = _lanes_against_one_by_one(scenarios)
    assert problems == []
    for k, sc in enumerate(variants):
        res = lanes[k * MIN_BLOCK]
        single, _ = run_offline(sc)
        assert differences({k: single.get(k) for k in COMPARED}, {k: res.get(k) for k in COMPARED}) == [], sc.name
        assert res["recovery"]["engaged_at"] == sc.schedule.first_fault_ns * 1e-9, sc.name
        assert not res["diverged"] and abs(res["final_state"][11]) > sc.recovery.spin_min, sc.name
    assert "rotor 1 brakes" in lanes[0]["recovery"]["reason"]
    assert "brakes" not in lanes[MIN_BLOCK]["recovery"]["reason"]


def test_a_recovery_the_allocator_is_told_of_first_stays_one_by_one():
    """The lanes leave the allocator healthy until the recovery engages: a member whose allocator
    is told a loss that does not engage it (a partial loss first; two neighbouring rotors, no
    diagonal pair whole) runs one by one; one never told (a silent failure) runs in lanes."""
    base = {"duration": 0.05}
    partial_first = [
        {"time": 0.01, "type": "rotor_loss", "rotors": [3], "effectiveness": 0.5, "annunciated": True},
        {"time": 0.02, "type": "rotor_failure", "rotors": [1], "annunciated": True},
    ]
    neighbours = [{"time": 0.01, "type": "rotor_failure", "rotors": [1, 3], "annunciated": True}]
    silent = [{"time": 0.01, "type": "rotor_failure", "rotors": [1], "annunciated": False}]
    for events, in_lanes in ((partial_first, False), (neighbours, False), (silent, True)):
        sc = load_scenario("flight_quad_x_rotor1_failure", {**base, "events": events})
        blocks = _Group([sc] * MIN_BLOCK, False).lane_blocks()
        assert (sum(len(b) for b in blocks) == MIN_BLOCK) == in_lanes, events


@pytest.mark.slow
def test_every_four_rotor_thesis_and_frame_scenario_runs_in_lanes():
    names = [n for n in list_scenarios() if n.startswith(("ch3", "ch4", "ch5", "frame_quad", "frame_custom"))]
    grp = _Group([load_scenario(n) for n in names], False)
    assert sum(len(b) for b in grp.lane_blocks(min_block=1)) == len(names)
    assert sum(len(b) for b in grp.lane_blocks()) < len(names)  # most are alone in their block


def test_what_stays_one_by_one():
    """The lanes do not take stuck or floating rotors, measurement noise, the Qball-X4 powertrain or
    a recorded trace; those members run one by one, in the same batch. Blocks are alike in the
    position loop and the lag too. Six rotors run in lanes of their own (a batch's groups have one
    rotor count each)."""
    base = {"duration": 0.05}
    # (a run cut short leaves out the events after its end: the stuck rotor must stick within it)
    stuck = {**base, "events": [{"time": 0.01, "type": "rotor_stuck", "rotors": [1]}]}
    quad = [
        load_scenario("flight_quad_x_rotor1_stuck", stuck),
        load_scenario("flight_quad_x_rotor1_loss50", base),  # position loop, lag, odometry: lanes
        load_scenario("ch4_fault_free", {**base, "measurement": "odometry"}),  # lanes
        load_scenario("ch4_fault_free", base),  # lanes, the same block as the one before
    ]
    grp = _Group(quad, False)
    assert sorted(b.tolist() for b in grp.lane_blocks(min_block=1)) == [[1], [2, 3]]
    assert grp.lane_blocks() == []  # alone in their blocks: cheaper one by one
    many = _Group(quad[:2] + quad[3:] * MIN_BLOCK, False)
    assert [b.tolist() for b in many.lane_blocks()] == [list(range(2, 2 + MIN_BLOCK))]
    assert _Group(quad, True).lane_blocks(min_block=1) == []  # recording: the trace comes from the one-by-one loop
    hexa = _Group([load_scenario("frame_hexa_x_fault_free", base)], False)
    assert [b.tolist() for b in hexa.lane_blocks(min_block=1)] == [[0]]
    stuck_hexa = load_scenario("flight_hexa_ppnnpn_rotor1_stuck", {**base, "events": stuck["events"]})
    assert _Group([stuck_hexa] * MIN_BLOCK, False).lane_blocks(min_block=1) == []
    noisy = load_scenario("flight_quad_x_noisy_rotor1_loss50", base)  # the sensor's noise: one by one
    assert _Group([noisy] * MIN_BLOCK, False).lane_blocks(min_block=1) == []
    qball = load_scenario("ch6_battery_low", base)  # the Qball-X4 powertrain: one by one
    assert _Group([qball] * MIN_BLOCK, False).lane_blocks(min_block=1) == []
    results, records = run_batch(quad, record=True)
    assert [r["steps"] for r in results] == [50] * 4 and all(len(r) == 51 for r in records)


@pytest.mark.slow
def test_an_adaptive_law_adapting_through_saturation_is_too_ill_conditioned_to_compare():
    """Why the lanes are compared where the trial is well-conditioned: the adaptive law with rotor
    limits and no freeze winds its estimates up while saturated, and a change of 1e-15 in the
    initial roll moves the one-by-one loop's own final pitch error by more than 1e-6 relative in
    2 s (3e-4 measured). Rounding (lanes against one by one) does the same; frozen, both agree to
    1e-9."""
    share = 0.65 * 9.81 / 4
    over = {"duration": 2.0, "actuators": {"thrust_min": 0.0, "thrust_max": 2.5 * share}, "events": []}
    spread = {}
    for name, ctrl in (("adapting", ADAPTIVE), ("frozen", ADAPTIVE_FROZEN)):
        sc = load_scenario("ch5_adaptive_loss80_uncertainty50", {**over, "controller": ctrl})
        a, b, lanes = _Group([sc], False), _Group([sc], False), _Group([sc], False)
        b.M.floats[0, layout.F_INITIAL + 6] *= 1.0 + 1e-15
        a.run(lanes=False)
        b.run(lanes=False)
        lanes.run(lanes=True, min_block=1)
        pa, pb, pl = (member_result(sc, g.M.out[0])["final_error"]["pitch"] for g in (a, b, lanes))
        spread[name] = (abs(pb - pa) / abs(pa), abs(pl - pa) / abs(pa))
    assert spread["adapting"][0] > 1e-6 and spread["adapting"][1] > 1e-6
    assert spread["frozen"][0] < 1e-9 and spread["frozen"][1] < 1e-9


REPRO = """
import hashlib, sys
sys.path.insert(0, sys.argv[1])
from test_batch_lanes import _variants
from quadftc_ros.batch.engine import _Group
g = _Group(_variants(), False)
g.run(lanes=True, min_block=1)
assert g.in_lanes == len(g.scenarios)
print(hashlib.sha256(g.M.out.tobytes()).hexdigest())
"""


@pytest.mark.slow
def test_lanes_give_the_same_bits_compiled_now_and_loaded_from_the_cache(tmp_path):
    """A study run twice must give the same numbers: once compiling the lanes (an empty numba cache)
    and once loading what that run cached. (With fused multiply-adds allowed they did not: LLVM
    fused differently in the two.) On a fresh checkout (nothing cached next to the package yet)
    the two runs use this version's own cache folder, so that the suite compiles the lanes once,
    not twice: conftest runs this test first."""
    import os
    import subprocess
    import sys

    from quadftc_ros.batch import compile as C

    env = dict(os.environ)
    own = C.cached("lanes._run_block")  # cached already: compile afresh in a folder of the test's own
    if own:
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    here = str(Path(__file__).parent)
    digests = [
        subprocess.run([sys.executable, "-c", REPRO, here], env=env, capture_output=True, text=True, check=True)
        .stdout.strip()
        .splitlines()[-1]
        for _ in range(2)
    ]
    # the first run did cache what it compiled
    assert any((tmp_path / "cache").rglob("lanes._run_block-*.nbi")) if own else C.cached("lanes._run_block")
    assert digests[0] == digests[1]


def test_lanes_by_default_only_where_they_pay(monkeypatch, tmp_path):
    """``lanes=None``: a block goes to the lanes once they are compiled for its rotor count, or when
    its work (steps x substeps) outweighs compiling them; otherwise one by one, bit for bit. Running
    in lanes notes the rotor count as compiled."""
    from quadftc_ros.batch import compile as C
    from quadftc_ros.batch import engine

    scenarios = [load_scenario("ch4_fault_free", {"duration": 0.01})] * MIN_BLOCK
    work = MIN_BLOCK * 10
    monkeypatch.setattr(C, "cached", lambda name, variant=None: False)
    for pay_off, expected in ((work + 1, 0), (work, MIN_BLOCK)):
        monkeypatch.setattr(engine, "LANES_PAY_OFF", pay_off)
        group = _Group(scenarios, False)
        group.run(lanes=None)
        assert group.in_lanes == expected
    # compiled for four rotors, not for six: the hexarotor below the pay-off runs one by one
    monkeypatch.setattr(C, "cached", lambda name, variant=None: name == "lanes._run_block" and variant == "rotors4")
    monkeypatch.setattr(engine, "LANES_PAY_OFF", work + 1)
    group = _Group(scenarios, False)
    group.run(lanes=None)
    assert group.in_lanes == MIN_BLOCK
    hexa = [load_scenario("frame_hexa_x_fault_free", {"duration": 0.01})] * MIN_BLOCK
    group = _Group(hexa, False)
    group.run(lanes=None)
    assert group.in_lanes == 0
    # the note itself: made by a run in lanes, in the checkout's cache folder
    monkeypatch.undo()
    monkeypatch.setattr(C, "_here_in_cache", lambda: tmp_path)
    assert not C.cached("lanes._run_block", "rotors6")
    _Group(hexa, False).run(lanes=True)
    assert C.cached("lanes._run_block", "rotors6") and not C.cached("lanes._run_block", "rotors8")
