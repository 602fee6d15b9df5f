"""The batch engine against the single-trial engine: one by one the same numbers bit for bit, on
every shipped scenario and step by step on short trials with faults of every kind; in lanes the
same to 1e-9."""

import json
import math
from pathlib import Path

import pytest

pytest.importorskip("numba", reason="the batch engine needs the package's 'batch' extra")
pytestmark = pytest.mark.compiled

from quadftc_ros.batch.engine import run_batch, unsupported  # noqa: E402
from quadftc_ros.core.scenario import list_scenarios, load_scenario  # noqa: E402
from quadftc_ros.core.sim.engine import run_offline  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = json.loads((ROOT / "test" / "golden" / "thesis_scenarios.json").read_text())
TOL = 1e-9
COMPARED = (
    "final_error",
    "rms_error",
    "peak_error_after_fault",
    "overshoot",
    "settling_time",
    "meets_5pct",
    "position",
    "diverged",
    "divergence_reason",
    "steps",
    "final_time",
    "final_estimates",
    "detection",
    "recovery",
)
TRACE = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "droll", "dpitch", "dyaw")
TRACE += ("x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref")


def differences(a, b, path="", tol=TOL):
    """Where two result values differ: floats by more than tol (relative above 1), the rest at all."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b)) for d in differences(a.get(k), b.get(k), f"{path}.{k}", tol)]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{path}[{i}]", tol)]
    if isinstance(a, float) and isinstance(b, float) and not isinstance(a, bool):
        same = a == b or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol * max(1.0, abs(a))
        return [] if same else [f"{path}: {a!r} != {b!r}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


FLIGHT_LYAPUNOV = {"type": "lyapunov", "ka": [5.0, 15.0, 15.0, 15.0], "kb": [30.0, 15.0, 15.0, 15.0],
                   "position": {"kp": 6.0, "kd": 4.5, "ki": 2.0}}  # fmt: skip


FLIGHT_ADAPTIVE = {"type": "adaptive", "c1": [2.0, 15.0, 15.0, 15.0], "c2": [4.0, 15.0, 15.0, 15.0],
                   "gamma": [0.5, 0.0005, 0.0005, 0.0005], "alpha_initial": [1.0, 1.0, 1.0, 1.0],
                   "alpha_min": 0.5, "alpha_max": 5.0, "freeze_on_saturation": True,
                   "position": {"kp": 6.0, "kd": 4.5, "ki": 2.0}}  # fmt: skip


def short(name, duration, events=None, **over):
    return load_scenario(name, {"duration": duration, "events": events, **over})


SHORT = [
    # (scenario, duration s, events moved into the short trial, other overrides)
    ("ch3_gains_1_3_uncertainty50", 0.6, [{"time": 0.2, "type": "uncertainty", "mass_scale": 0.5}], {}),
    ("ch4_rotors_14_loss80", 0.8, [{"time": 0.3, "type": "rotor_loss", "rotors": [1, 4], "effectiveness": 0.2}], {}),
    (
        "ch4_rotor_1_loss50",
        0.5,
        [{"time": 0.1, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5}],
        {"model": "full"},
    ),
    (
        "ch5_adaptive_loss80_uncertainty50",
        0.3,
        [
            {"time": 0.1, "type": "channel_loss", "channels": [1, 2, 3, 4], "effectiveness": 0.2},
            {"time": 0.1, "type": "uncertainty", "mass_scale": 0.5, "inertia_scale": 0.5},
        ],
        {},
    ),
    ("frame_hexa_x_fault_free", 0.4, None, {"model": "rigid_body"}),
    ("flight_hexa_ppnnpn_rotor1_failure", 1.5, [{"time": 0.6, "type": "rotor_failure", "rotors": [1]}], {}),
    (
        "flight_quad_x_rotor1_loss50",
        1.5,
        [{"time": 0.5, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5, "annunciated": False}],
        {},
    ),
    (
        "flight_quad_x_rotor1_intermittent_failure",
        1.5,
        [
            {
                "time": 0.4,
                "type": "intermittent",
                "period": 0.2,
                "duty": 0.3,
                "until": 1.2,
                "fault": {"type": "rotor_failure", "rotors": [1]},
            }
        ],
        {},
    ),
    ("flight_quad_x_rotor1_stuck", 1.2, [{"time": 0.5, "type": "rotor_stuck", "rotors": [1]}], {}),
    (
        "flight_hexa_ppnnpn_rotor1_float",
        1.2,
        [{"time": 0.4, "type": "rotor_float", "rotors": [2], "low": 0.5, "high": 2.0, "seed": 11}],
        {},
    ),
    (
        "flight_hexa_ppnnpn_rotor1_stuck",
        1.5,
        [
            {
                "time": 0.3,
                "type": "intermittent",
                "period": 0.3,
                "duty": 0.5,
                "until": 1.2,
                "fault": {"type": "rotor_stuck", "rotors": [3], "thrust": 1.0},
            },
            {"time": 0.5, "type": "rotor_stuck", "rotors": [1]},
        ],
        {},
    ),
    (
        "flight_quad_x_adaptive_channel_loss50",
        1.0,
        [{"time": 0.3, "type": "channel_loss", "channels": [1], "effectiveness": 0.5}],
        {},
    ),
    (  # the Qball-X4: PWM through the battery (its measured voltage noisy, compensated), a rotor loss
        "ch6_battery_low_compensated",
        1.0,
        [{"time": 0.3, "type": "rotor_loss", "rotors": [2], "effectiveness": 0.7}],
        {},
    ),
    ("ch6_battery_full", 0.8, None, {}),  # its ripple, uncompensated
    (  # the failsafe engaging on an annunciated failure: the descent's reference, rate and acceleration
        "flight_hexa_ppnnpn_rotor1_failure_descend",
        2.5,
        [{"time": 0.8, "type": "rotor_failure", "rotors": [1], "annunciated": True}],
        {},
    ),
    (  # the failsafe engaging on the tilt, the adaptive law as its attitude law
        "flight_quad_x_adaptive_channel_loss50",
        1.5,
        [{"time": 0.4, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.3, "annunciated": False}],
        {"controller": {**FLIGHT_ADAPTIVE, "failsafe": {"mode": "descend", "max_tilt_deg": 6.0, "land_altitude": 0.2}}},
    ),
    (  # measurement noise (white and walk, seeded) and the four sensor faults, some overlapping
        "flight_quad_x_noisy_rotor1_loss50",
        1.2,
        [
            {"time": 0.1, "type": "sensor_bias", "channels": ["x", "roll"], "value": [0.05, 0.02]},
            {"time": 0.3, "type": "sensor_drift", "channels": ["vz", "yaw"], "rate": [0.5, 0.1]},
            {"time": 0.5, "type": "sensor_freeze", "channels": ["p"]},
            {"time": 0.6, "type": "sensor_dropout", "channels": ["y", "q"], "duration": 0.2},
            {"time": 0.7, "type": "rotor_loss", "rotors": [2], "effectiveness": 0.6},
        ],
        {},
    ),
    (  # a second ramp starting while the first is under way, on the rotor it ramps too
        "flight_quad_x_rotor1_degradation50",
        1.2,
        [
            {"time": 0.2, "type": "rotor_degradation", "rotors": [1], "effectiveness": 0.4, "duration": 0.6},
            {"time": 0.5, "type": "rotor_degradation", "rotors": [1, 3], "effectiveness": 0.7, "duration": 0.4},
        ],
        {},
    ),
    (  # an annunciated ramp: the allocator rebuilt on the effectiveness it is told, step by step
        "flight_quad_x_rotor1_degradation50",
        1.0,
        [
            {
                "time": 0.2,
                "type": "rotor_degradation",
                "rotors": [2],
                "effectiveness": 0.3,
                "duration": 0.5,
                "annunciated": True,
            },
        ],
        {},
    ),  # fmt: skip
    (  # wind with seeded gusts (through the airframe's drag) and a centre of mass offset, a silent loss
        "flight_quad_x_wind5_gusts_rotor1_loss50",
        1.2,
        [{"time": 0.5, "type": "rotor_loss", "rotors": [3], "effectiveness": 0.6}],
        {
            "disturbance": {
                "wind": [5.0, -2.0, 0.5],
                "gust_intensity": [0.95, 0.95, 0.5],
                "seed": 7,
                "cog_offset": [0.02, -0.01, 0.005],
            }
        },
    ),
    (  # the spin recovery: one rotor lost (its partner braking, then idled), annunciated mid-climb
        "flight_quad_x_rotor1_failure",
        2.0,
        [{"time": 0.6, "type": "rotor_failure", "rotors": [2], "annunciated": True}],
        {},
    ),
    (  # two opposing rotors lost (no partner to brake)
        "flight_quad_x_rotors12_failure",
        1.5,
        [{"time": 0.5, "type": "rotor_failure", "rotors": [1, 2], "annunciated": True}],
        {},
    ),
    (  # the recovery engaged by the detector's verdict, noise on
        "flight_quad_x_rotor1_failure_detected",
        1.5,
        [{"time": 0.7, "type": "rotor_failure", "rotors": [4]}],
        {},
    ),
    (  # rotors annunciated stuck, as they were and at a given thrust: the allocation around them
        "flight_quad_x_rotor1_stuck_annunciated",
        1.2,
        [
            {"time": 0.3, "type": "rotor_stuck", "rotors": [2], "annunciated": True},
            {"time": 0.8, "type": "rotor_stuck", "rotors": [2], "thrust": 2.0, "annunciated": True},
        ],
        {},
    ),
    (  # a rotor the detector reports stuck: the allocation around the thrust it estimates
        "flight_quad_x_noisy_rotor1_loss50_active",
        3.0,
        [{"time": 0.6, "type": "rotor_stuck", "rotors": [1]}],
        {},
    ),
    (  # the IMU and its filter: a gyro bias, the accelerometer's noise and walk, its bias, drift and
        # freeze, the gyro saturating at 60 deg/s on the start's swing (which reaches 100), the
        # detector reading the estimate
        "flight_quad_x_imu_gyro_bias",
        1.5,
        [
            {"time": 0.3, "type": "sensor_bias", "channels": ["ax"], "value": 0.5},
            {"time": 0.4, "type": "sensor_drift", "channels": ["az"], "rate": 0.3},
            {"time": 0.5, "type": "sensor_bias", "channels": ["p", "q"], "value": 0.05, "until": 1.2},
            {"time": 0.6, "type": "sensor_freeze", "channels": ["ay"], "until": 1.0},
        ],
        {
            "sensor": {
                "seed": 3,
                "position_noise": 0.002,
                "velocity_noise": 0.01,
                "attitude_noise_deg": 0.05,
                "rates_noise_dps": 0.3,
                "rates_walk_dps": 0.01,
                "estimator": "complementary",
                "accel_noise": 0.05,
                "accel_walk": 0.01,
                "gyro_range_dps": 60.0,
            },
            "initial": {"attitude_deg": [10.0, -5.0, 0.0]},
            "detector": {},
        },
    ),
    (  # the fault detector telling the allocator what it believes (a loss it detects in about 0.1 s)
        "flight_quad_x_noisy_rotor1_loss50_active",
        1.5,
        [{"time": 0.8, "type": "rotor_loss", "rotors": [3], "effectiveness": 0.4}],
        {},
    ),
]


@pytest.mark.slow
def test_batch_follows_the_single_trial_trace_step_by_step_bit_for_bit():
    """A mixed batch (4 and 6 rotors; Lyapunov, adaptive, position loop; three models; losses,
    failures, silent faults, intermittent failures, stuck rotors (held and given thrust, also
    intermittent), a floating rotor, uncertainty, overlapping degradation ramps, an annunciated
    ramp, measurement noise and sensor faults, wind, gusts and a centre of mass offset, the Qball-X4
    powertrain, the controller's failsafe, the spin recovery (annunciated, two rotors, from the
    detector), rotors known stuck (annunciated, and reported stuck by the detector), the IMU and its
    filter, the fault detector) recorded at every step: the one-by-one loop gives the single-trial engine's every
    number, bit for bit."""
    scenarios = [short(n, d, ev, **o) for n, d, ev, o in SHORT]
    results, records = run_batch(scenarios, record=True)
    for sc, res, rec in zip(scenarios, results, records):
        single, trace = run_offline(sc)
        assert rec.shape == (len(trace), len(TRACE)), sc.name
        for c, name in enumerate(TRACE):
            same = [a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(trace[name], rec[:, c])]
            assert all(same), (sc.name, name, same.index(False))
        assert differences({k: single.get(k) for k in COMPARED}, {k: res.get(k) for k in COMPARED}, tol=0.0) == []
    spun = [r["recovery"] for r in results if "recovery" in r]
    assert [r["engaged_at"] is not None for r in spun] == [True, True, True]
    assert "rotor 1 brakes" in spun[0]["reason"] and "brakes" not in spun[1]["reason"]
    stuck = results[-3]["detection"]["detections"]  # (the detector's stuck verdict, allocated around)
    assert stuck[-1]["rotor"] == 1 and stuck[-1]["kind"] == "stuck" and stuck[-1]["time"] < 2.9
    detected = results[-1]["detection"]["detections"]
    assert [d["rotor"] for d in detected] == [3] and 0.8 < detected[0]["time"] < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("lanes", [True, False], ids=["lanes", "one-by-one"])
def test_batch_agrees_with_the_single_trial_engine_on_every_shipped_scenario(request, lanes):
    """All of them in one mixed batch, at full length: the thesis' against the golden file (the
    single-trial engine's results, bit for bit, as the golden test holds), the rest against the
    single-trial engine run beside the suite (conftest); with every member one by one (bit for
    bit), and with the quadrotors that can in SIMD lanes (batch/lanes.py, to 1e-9)."""
    names = list(list_scenarios())
    # the failsafe's landing is not compiled yet: those members run on the single-trial engine
    # (test_what_the_loop_lacks_runs_on_the_single_trial_engine), not here
    refused = [n for n in names if unsupported(load_scenario(n))]
    assert "flight_quad_x_rotor1_failure" not in refused and "flight_quad_x_rotor1_loss70_land" in refused
    assert "flight_quad_x_imu_gyro_bias" not in refused  # (the IMU and its filter, compiled)
    names = [n for n in names if n not in refused]
    tol = TOL if lanes else 0.0
    # min_block=1: every quadrotor the lanes take runs there, though alone in its block
    results = dict(zip(names, run_batch([load_scenario(n) for n in names], lanes=lanes, min_block=1)))
    pending = getattr(request.config, "_single_trial_pending", None) or {}
    problems = []
    for name, res in results.items():
        if name in GOLDEN:
            ref = GOLDEN[name]
            problems += differences(ref, {k: res[k] for k in ref}, name, tol)
        else:
            ref = pending[name].result()[1] if name in pending else run_offline(load_scenario(name))[0]
            problems += differences({k: ref.get(k) for k in COMPARED}, {k: res.get(k) for k in COMPARED}, name, tol)
    assert problems == []
    diverged = [n for n, r in results.items() if r["diverged"]]
    assert "ch4_rotor_1_loss80" in diverged and "flight_quad_x_rotor1_loss50" not in diverged


def test_a_diverging_member_stops_alone():
    """ch4_rotor_1_loss80 leaves 90 deg of attitude on the step the golden file has (11.068 s);
    its neighbours run to the end."""
    scenarios = [
        load_scenario(n, {"duration": 12.0}) for n in ("ch4_fault_free", "ch4_rotor_1_loss80", "ch4_rotor_1_loss50")
    ]
    a, b, c = run_batch(scenarios)
    assert (
        b["diverged"]
        and b["divergence_reason"] == "attitude beyond 90 deg"
        and b["steps"] == GOLDEN["ch4_rotor_1_loss80"]["steps"]
    )
    assert not a["diverged"] and not c["diverged"] and a["steps"] == c["steps"] == 12000
    assert b["rms_error"]["z"] is None and b["final_error"]["z"] is not None


@pytest.mark.parametrize("mass_scale", [0.85, 1.0, 1.15])
def test_a_single_rotor_loss_on_quad_x_keeps_its_heading_exactly_above_the_attainable_limit(mass_scale):
    """quad_x: a zero-roll/pitch moment needs the diagonal pairs equal and zero yaw needs the two
    spin pairs equal, so every rotor must give W m_s / 4; rotor 1 at effectiveness b needs W m_s /
    (4 b) within its limit of 2.5 x W / 4: b >= 0.4 m_s. Below, that hover is out of reach and the
    allocator gives up yaw first (a hover with yaw given up needs only the diagonal pairs equal):
    the vehicle turns away from its heading and still holds its position (falling, it would be
    more than 2 m off by 8 s). Above, it holds its heading too."""
    limit = 0.4 * mass_scale
    scenarios = [
        load_scenario(
            "flight_quad_x_rotor1_loss50",
            {
                "duration": 8.0,
                "events": [
                    {"time": 0.0, "type": "uncertainty", "mass_scale": mass_scale},
                    {"time": 2.0, "type": "rotor_loss", "rotors": [1], "effectiveness": b},
                ],
            },
        )
        for b in (limit - 0.03, limit + 0.05)
    ]
    below, above = run_batch(scenarios)
    assert not below["diverged"] and below["position"]["final_error_m"] < 1.5
    assert abs(below["final_error"]["yaw"]) > 30.0 and abs(above["final_error"]["yaw"]) < 1.0
    assert above["position"]["final_error_m"] < 1.0 and above["position"]["peak_tilt_deg"] < 15.0


def test_a_floor_with_friction_runs_one_by_one_bit_for_bit():
    """The floor's Coulomb friction is the plant's own step function, compiled: a quad_x that
    descends into the floor (failsafe descend, aimed 0.5 m below it) and slides there runs bit for
    bit as in the single-trial engine, and not in the lanes (their floor has no friction)."""
    sc0 = load_scenario("flight_quad_x_rotor1_loss70_land")
    ctrl = {**sc0.raw["controller"], "failsafe": {**sc0.raw["controller"]["failsafe"], "mode": "descend"}}
    ctrl["failsafe"]["land_altitude"] = -0.5
    # it starts on the floor sliding at 1 m/s: the friction acts until it lifts off, and again at the end
    over = {"controller": ctrl, "duration": 12.0, "initial": {"velocity": [1.0, 0.0, 0.0]}}
    sc = load_scenario("flight_quad_x_rotor1_loss70_land", over)
    ref, tr = run_offline(sc)
    assert tr["z"][-1] == 0.0 and ref["touchdown"] is not None  # it is down there
    (got,) = run_batch([sc], lanes=True, min_block=1)
    assert differences({k: ref.get(k) for k in COMPARED}, {k: got.get(k) for k in COMPARED}, sc.name, 0.0) == []
    (slick,) = run_batch([load_scenario("flight_quad_x_rotor1_loss70_land", {**over, "ground_friction": 0.0})])
    assert differences({k: slick.get(k) for k in COMPARED}, {k: got.get(k) for k in COMPARED}, "", 0.0)  # it acted


def test_what_the_loop_lacks_runs_on_the_single_trial_engine(capsys):
    """A batch mixing compiled members (one with the spin recovery) with a spin recovery flying
    the failsafe's landing and a landing hexarotor: those two run on the single-trial engine (said
    on stderr, with why), their results are its own, recorded too."""
    names = ["flight_quad_x_rotor1_loss50", "flight_quad_x_rotor1_failure", "flight_hexa_ppnnpn_rotor1_failure_land"]
    names.append("flight_quad_x_rotor1_failure_land")
    scenarios = [load_scenario(n, {"duration": 6.0}) for n in names]
    results, records = run_batch(scenarios, record=True, lanes=False)
    err = capsys.readouterr().err
    assert "2 member(s) on the single-trial engine" in err and "spin recovery flying" in err and "mode land" in err
    for sc, res, rec in zip(scenarios, results, records):
        ref, trace = run_offline(sc)
        assert differences({k: ref.get(k) for k in COMPARED}, {k: res.get(k) for k in COMPARED}, sc.name, 0.0) == []
        assert rec.shape == (len(trace), len(TRACE)) and list(rec[:, 2]) == list(trace["z"])
    assert results[1]["recovery"]["engaged_at"] == 5.0 and results[2]["failsafe_engaged_at"] == 5.0
    assert results[3]["recovery"]["engaged_at"] == 5.0
