"""The documentation against the code: the generated tables are current, every parameter, scenario
key and fault key the code accepts is documented, every page is reachable from the README, every
relative link resolves, and the examples the pages give are accepted as written."""

import re
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _text(page):
    return (ROOT / page).read_text()


def test_the_generated_tables_match_the_code():
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "make_docs.py"), "--check"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_node_parameter_is_documented():
    from quadftc_ros.nodes.specs import NODES

    text = _text("docs/parameters.md")
    missing = [p.name for specs in NODES.values() for p in specs if f"`{p.name}`" not in text]
    assert missing == []


def _scenario_keys():
    """Every key path the scenario parser accepts."""
    import quadftc_ros.qball  # noqa: F401  (registers the 'qball' section)
    from quadftc_ros.core import scenario as S
    from quadftc_ros.core.control.failsafe import FailsafeSettings
    from quadftc_ros.core.control.position import PositionGains
    from quadftc_ros.core.faults.detection import DetectorSettings
    from quadftc_ros.core.faults.sensors import SensorSettings
    from quadftc_ros.core.paramspec import defaults_of
    from quadftc_ros.qball.config import QBALL_KEYS
    from quadftc_ros.qball.motor import MotorParams
    from quadftc_ros.qball.params import BATTERY_KEYS

    keys = set(S.DEFAULTS)
    for section in ("vehicle", "actuators", "initial", "reference", "criterion"):
        keys |= {f"{section}.{k}" for k in S.DEFAULTS[section]}
    keys |= {f"vehicle.rotors.{k}" for k in S.ROTOR_KEYS}
    keys |= {f"reference.waypoints[i].{k}" for k in S.WAYPOINT_KEYS}
    keys |= {f"controller.{k}" for allowed in S.CONTROLLER_KEYS.values() for k in allowed}
    keys |= {f"controller.position.{k}" for k in defaults_of(PositionGains)}
    keys |= {f"controller.failsafe.{k}" for k in defaults_of(FailsafeSettings)}
    keys |= {f"sensor.{k}" for k in defaults_of(SensorSettings)}
    keys |= {f"detector.{k}" for k in defaults_of(DetectorSettings)}
    keys |= {f"qball.{k}" for k in QBALL_KEYS}
    keys |= {f"qball.battery.{k}" for k in BATTERY_KEYS}
    keys |= {f"qball.motor.{f.name}" for f in fields(MotorParams)}
    keys |= {f"thesis.{k}" for k in S.THESIS_KEYS}
    return keys


def test_every_scenario_key_is_documented():
    keys = _scenario_keys()
    assert len(keys) > 100  # the enumeration found the sections
    text = _text("docs/scenarios.md")
    assert sorted(k for k in keys if f"`{k}`" not in text) == []


def test_every_fault_kind_and_its_keys_are_in_the_fault_table():
    from quadftc_ros.core.faults.events import _ALLOWED

    rows = {m.group(1): m.group(0) for m in re.finditer(r"^\| `(\w+)` \|.*$", _text("docs/faults.md"), re.M)}
    for kind, allowed in _ALLOWED.items():
        assert kind in rows, kind
        missing = [k for k in allowed - {"type", "time"} if f"`{k}`" not in rows[kind]]
        assert missing == [], (kind, missing)


def test_the_fault_command_lines_of_the_pages_are_accepted():
    """Every `ros2 topic pub ... /quadftc/fault_command` and `quadftc fault '...'` line of the
    README and docs/faults.md carries a command the injector accepts (the ROS tests send the
    README's through the graph)."""
    from quadftc_ros.core.faults.events import FaultEvent

    commands, ours = [], []
    for page in ("README.md", "docs/faults.md"):
        text = _text(page).replace("\\\n", " ")
        commands += re.findall(r'/quadftc/fault_command std_msgs/msg/String\s+"\{data: \'(.*?)\'\}"', text)
        ours += re.findall(r"quadftc fault '(.*?)'", text)
    assert len(commands) >= 14 and len(ours) >= 3
    commands += ours
    for c in commands:
        FaultEvent.from_dict(yaml.safe_load(c), default_time=0)


def test_the_scenario_example_runs_as_written():
    from quadftc_ros.core.scenario import parse_scenario
    from quadftc_ros.core.sim.engine import run_offline

    (block,) = re.findall(r"## A complete example.*?```yaml\n(.*?)```", _text("docs/scenarios.md"), re.S)
    sc = parse_scenario(yaml.safe_load(block), "docs/scenarios.md", {"duration": 6.0})
    result, _ = run_offline(sc)
    assert not result["diverged"] and result["position"]["final_error_m"] < 0.1


def _links(page):
    return re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", _text(page))


def test_every_docs_page_is_linked_from_the_readme_and_every_link_resolves():
    linked = {(ROOT / link).resolve() for link in _links("README.md") if not link.startswith("http")}
    pages = set(DOCS.glob("*.md")) | {DOCS / "flight" / "flight.md", DOCS / "campaign" / "summary.md"}
    assert sorted(p.name for p in pages if p.resolve() not in linked) == []
    for page in ["README.md", *(str(p.relative_to(ROOT)) for p in DOCS.glob("*.md"))]:
        base = (ROOT / page).parent
        broken = [link for link in _links(page) if not link.startswith("http") and not (base / link).exists()]
        assert broken == [], page


def test_the_readme_stays_short():
    assert len(_text("README.md").splitlines()) <= 300
