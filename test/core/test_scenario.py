import pytest
import yaml

from quadftc_ros.core.errors import ScenarioError
from quadftc_ros.core.scenario import list_scenarios, load_scenario

EXPECTED = (
    [f"ch3_gains_{g}_{c}" for g in ("1_3", "5_30") for c in ("nominal", "uncertainty50", "uncertainty80")]
    + ["ch4_fault_free"]
    + [f"ch4_rotor_{i}_loss{p}" for i in range(1, 5) for p in (50, 80)]
    + [f"ch4_rotors_{r}_loss{p}" for r in ("14", "23", "34", "234", "1234") for p in (50, 80)]
    + [
        "ch5_adaptive_nominal",
        "ch5_adaptive_uncertainty50",
        "ch5_adaptive_uncertainty80",
        "ch5_adaptive_loss50",
        "ch5_adaptive_loss80",
        "ch5_adaptive_loss80_uncertainty50",
        "ch5_adaptive_loss80_uncertainty80",
        "ch5_fixed_loss80",
    ]
)


def test_every_thesis_scenario_is_shipped_and_valid():
    names = list_scenarios()
    for name in EXPECTED:
        assert name in names
        sc = load_scenario(name)
        assert sc.name == name and sc.duration == 30.0
        assert sc.initial_attitude == pytest.approx([0.5235987755982988] * 3)


def test_ch4_scenarios_fault_at_10s_and_ch5_at_5s():
    sc = load_scenario("ch4_rotors_234_loss80")
    (ev,) = sc.schedule.events
    assert ev.time == 10.0 and ev.targets == (2, 3, 4) and ev.values == (0.2,) * 3
    sc = load_scenario("ch5_adaptive_loss80_uncertainty80")
    assert {e.kind for e in sc.schedule.events} == {"channel_loss", "uncertainty"}
    assert all(e.time == 5.0 for e in sc.schedule.events)
    assert sc.control_rate == 5000.0


def write(tmp_path, data):
    p = tmp_path / "mine.yaml"
    p.write_text(yaml.safe_dump({"controller": {"type": "lyapunov"}, **data}))
    return p


@pytest.mark.parametrize(
    "data, key, reason",
    [
        ({"durration": 3}, "durration", "unknown key"),
        ({"vehicle": {"mas": 1}}, "vehicle.mas", "unknown key"),
        ({"duration": -1}, "duration", "must be >= 0.001 s, got -1"),
        ({"duration": True}, "duration", "expected a number, got True"),
        ({"duration": "30"}, "duration", "expected a number, got '30'"),
        ({"control_rate": 0}, "control_rate", "must be >= 1.0 Hz"),
        ({"control_rate": 3000}, "control_rate", "whole number of nanoseconds"),
        ({"physics_substeps": 1.5}, "physics_substeps", "integer"),
        ({"model": "magic"}, "model", "must be one of simplified, full, rigid_body"),
        ({"vehicle": {"mass": -0.6}}, "vehicle.mass", "must be >= 1e-06 kg"),
        ({"vehicle": {"geometry": "tricopter"}}, "vehicle.geometry", "must be one of thesis_plus"),
        ({"vehicle": {"inertia": [0.01, 0.02]}}, "vehicle.inertia", "expected 3 values"),
        ({"vehicle": {"yaw_moment_arm": 0.3}}, "vehicle.yaw_moment_arm", "renamed: use vehicle.torque_ratio"),
        ({"vehicle": {"geometry": "custom"}}, "vehicle.rotors", "needs a mapping with 'positions'"),
        ({"controller": {"type": "lyapunov", "ka": 0}}, "controller.ka", "must be >= 1e-06"),
        ({"controller": {"type": "lyapunov", "ka": [1, 2]}}, "controller.ka", "one value or 4 (z, roll, pitch, yaw)"),
        ({"controller": {"type": "lyapunov", "ka": float("nan")}}, "controller.ka", "finite"),
        ({"controller": {"type": "adaptive", "ka": 1}}, "controller.ka", "unknown key"),
        ({"controller": {"type": "pid"}}, "controller.type", "expected one of"),
        ({"events": [{"time": 1, "type": "rotor_loss", "rotors": [7], "effectiveness": 0.5}]}, "events", "1..4"),
        ({"initial": {"attitude_deg": [95, 0, 0]}}, "initial.attitude_deg[0]", "must be <= 89.9 deg"),
        ({"actuators": {"thrust_min": 5, "thrust_max": 1}}, "actuators", "below"),
        ({"actuators": {"thrust_max": [1, 2, 3]}}, "actuators.thrust_max", "one value or 4 (one per rotor)"),
        ({"criterion": {"fraction": 2}}, "criterion.fraction", "must be <= 1.0"),
    ],
)
def test_bad_scenarios_name_file_key_and_reason(tmp_path, data, key, reason):
    path = write(tmp_path, data)
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(path))
    assert info.value.source == str(path)
    assert info.value.key == key
    assert reason in info.value.reason


def test_user_scenario_file(tmp_path):
    p = write(
        tmp_path,
        {
            "duration": 2.0,
            "controller": {"type": "lyapunov", "ka": [5, 4, 4, 3], "kb": 30},
            "events": [{"time": 1.0, "type": "rotor_loss", "rotors": [2], "effectiveness": 0.7}],
        },
    )
    sc = load_scenario(str(p))
    assert sc.name == "mine" and sc.gains.ka == (5.0, 4.0, 4.0, 3.0) and sc.steps == 2000


def test_unknown_name_lists_known():
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load_scenario("ch9_nothing")


def test_a_vehicle_too_weak_to_hover_is_refused_with_its_thrust_to_weight():
    """4 rotors x 1.2 N = 4.8 N against 0.612 kg x 9.81: thrust-to-weight 0.80."""
    import copy

    import pytest

    from quadftc_ros.core.errors import ScenarioError
    from quadftc_ros.core.scenario import load_scenario, parse_scenario

    raw = copy.deepcopy(load_scenario("flight_quad_x_rotor1_loss50").raw)
    raw["actuators"]["thrust_max"] = 1.2
    with pytest.raises(ScenarioError, match=r"actuators.thrust_max.*4.8 N.*6.00[0-9]* N.*thrust-to-weight 0.80"):
        parse_scenario(raw, "weak.yaml")
    raw["actuators"]["thrust_max"] = 1.6  # 6.4 N: it can
    parse_scenario(raw, "strong_enough.yaml")
