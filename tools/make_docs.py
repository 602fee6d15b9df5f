"""Regenerate the documentation sections that are derived from code: the topic table, the node
parameters, the scenario file keys and the batch engine's member layout. Each lives between
``<!-- NAME:begin -->`` and ``<!-- NAME:end -->`` in its page.

python tools/make_docs.py          rewrite the pages in place
python tools/make_docs.py --check  exit 1 if a page is out of date
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import quadftc_ros.qball  # noqa: E402,F401  (registers the scenarios' 'qball' section)
from quadftc_ros.core.control import CONTROLLERS  # noqa: E402
from quadftc_ros.core.control.failsafe import FailsafeSettings  # noqa: E402
from quadftc_ros.core.control.position import PositionGains, Waypoint  # noqa: E402
from quadftc_ros.core.control.recovery import RecoverySettings  # noqa: E402
from quadftc_ros.core.control.references import ThesisReference  # noqa: E402
from quadftc_ros.core.faults.detection import DetectorSettings  # noqa: E402
from quadftc_ros.core.faults.sensors import SensorSettings  # noqa: E402
from quadftc_ros.core.paramspec import params_of  # noqa: E402
from quadftc_ros.core.scenario import Criterion, InitialConditions, TrialSettings  # noqa: E402
from quadftc_ros.core.vehicle.disturbance import DisturbanceSettings  # noqa: E402
from quadftc_ros.core.vehicle.geometry import ActuatorSpec, GeometrySpec  # noqa: E402
from quadftc_ros.core.vehicle.params import VehicleParams  # noqa: E402
from quadftc_ros.nodes.specs import NODES  # noqa: E402
from quadftc_ros.qball.battery import BatteryParams  # noqa: E402
from quadftc_ros.qball.motor import MotorParams  # noqa: E402
from quadftc_ros.topics import TOPICS  # noqa: E402

# Scenario keys the parser reads by code rather than from a spec'd field: (key, default, meaning)
UNSPECD = {
    "": [
        (
            "name",
            "the file's stem",
            "the scenario's name (results, run folders): one folder name, printable, no '/' or '\\\\', not starting "
            "with '.', at most 100 characters",
        ),
        ("description", "''", "one line for listings and reports"),
        ("chapter", "null", "the thesis chapter a scenario reproduces (3-6), for the campaigns"),
        ("vehicle", "Table 3-1", "mass, inertia, drag, the rotor geometry: see *vehicle*"),
        ("actuators", "ideal rotors", "rotor limits and motor lag: see *actuators*"),
        ("initial", "z = 0, 30/30/30 deg", "the initial state: see *initial*"),
        ("reference", "1 + 0.1 t, 10/10/10 deg", "what is tracked: see *reference*"),
        ("controller", "(required)", "the control law and its gains: see *controller*"),
        ("criterion", "the final reference", "the band of the 5% criterion: see *criterion*"),
        ("events", "[]", "fault events, each with `time` (s), in time order: see [faults.md](faults.md)"),
        ("sensor", "null", "a sensor model (noise, sensor faults): see *sensor*"),
        ("detector", "null", "the fault detector: see *detector*"),
        ("disturbance", "null", "wind, Dryden gusts, a centre of mass offset (flight profile): see *disturbance*"),
        ("qball", "null", "the Qball-X4 powertrain (Ch. 6): see *qball*"),
        ("thesis", "null", "the thesis' own values, for the report: see *thesis*"),
    ],
    "vehicle.": [
        ("rotors", "null", "a custom geometry's rotors: `positions`, `directions` or `km`, `axes` (below)"),
        ("rotors.positions", "-", "custom: [[x, y, z], ...] per rotor in the body frame (FLU), m"),
        ("rotors.directions", "-", "custom: [cw or ccw, ...] seen from above, with `vehicle.torque_ratio`"),
        ("rotors.km", "-", "custom: signed k_m/k_f per rotor instead of `directions` (> 0: clockwise), m"),
        ("rotors.axes", "+z each", "custom: unit thrust axis per rotor (tilted rotors)"),
    ],
    "reference.": [
        ("mode", "thesis", "`thesis` (the altitude ramp and fixed angles above) or `position` (waypoints)"),
        (
            "waypoints",
            "[{time: 0, position: [0, 0, 0]}]",
            "mode position: setpoints, each held from its `time` on (keys below)",
        ),
    ],
    "controller.": [
        ("type", "(required)", "`lyapunov` (Ch. 3) or `adaptive` (Ch. 5); its gains below"),
        ("fault_source", "annunciated", "what the allocator is told: `none`, `annunciated` or `detector`"),
        ("position", "-", "mode position: the position loop's gains (*controller.position*)"),
        ("failsafe", "-", "the autopilot failsafe (*controller.failsafe*)"),
        ("recovery", "-", "mode position, quadrotors: the spin recovery after a lost rotor (*controller.recovery*)"),
    ],
    "qball.": [
        ("battery", "-", "a preset and/or the battery's fields (*qball.battery*)"),
        ("motor", "-", "the motors' fields (*qball.motor*)"),
        ("compensation", "false", "the mapper divides by the measured voltage (Eq. 6-3) or not"),
        ("battery.preset", "-", "`full`, `stable` or `low`: the thesis' three battery states"),
        ("battery.voltage_at_hover", "-", "V: the state of charge is chosen to give this at hover (not with `soc`)"),
    ],
    "thesis.": [
        ("source", "-", "where in the thesis (table, figure)"),
        ("final_error", "-", "the thesis' final errors: z m, roll, pitch, yaw deg"),
        ("figure", "-", "the thesis figure the report overlays"),
        ("note", "-", "what the report says beside it"),
    ],
}

# (title, key prefix, spec'd classes, what the section is)
SCENARIO_SECTIONS = [
    ("top level", "", (TrialSettings,), "the trial"),
    ("vehicle", "vehicle.", (VehicleParams, GeometrySpec), "mass, inertia, drag and the rotor geometry"),
    ("actuators", "actuators.", (ActuatorSpec,), "rotor limits and motor lag (unset: the thesis' ideal rotors)"),
    ("initial", "initial.", (InitialConditions,), "where the trial starts"),
    ("reference", "reference.", (ThesisReference,), "what is tracked"),
    ("reference.waypoints[i]", "reference.waypoints[i].", (Waypoint,), "one setpoint of mode position"),
    ("controller", "controller.", (), "the law (the gains of each type follow)"),
    *[
        (f"controller ({kind})", "controller.", (gains,), f"`type: {kind}`: one value or four (z, roll, pitch, yaw)")
        for kind, (_, gains) in CONTROLLERS.items()
    ],
    ("controller.position", "controller.position.", (PositionGains,), "the position loop (mode position)"),
    ("controller.failsafe", "controller.failsafe.", (FailsafeSettings,), "the autopilot failsafe"),
    (
        "controller.recovery",
        "controller.recovery.",
        (RecoverySettings,),
        "the spin recovery after a quadrotor's complete rotor loss (docs/flight.md)",
    ),
    ("criterion", "criterion.", (Criterion,), "the band of the 5% criterion (`meets_5pct`)"),
    ("sensor", "sensor.", (SensorSettings,), "the measurement: seeded noise and bias walks (needed by sensor faults)"),
    ("detector", "detector.", (DetectorSettings,), "the fault detector (core/faults/detection.py)"),
    (
        "disturbance",
        "disturbance.",
        (DisturbanceSettings,),
        "wind (through the airframe's linear drag: not with the simplified model), Dryden gusts and a centre of mass "
        "offset (core/vehicle/disturbance.py)",
    ),
    ("qball", "qball.", (), "the Qball-X4 (Ch. 6): `battery`, `motor`, `compensation`"),
    ("qball.battery", "qball.battery.", (BatteryParams,), "the LiPo battery (a preset and/or these)"),
    ("qball.motor", "qball.motor.", (MotorParams,), "the PWM-driven motors"),
    ("thesis", "thesis.", (), "not simulated: the thesis' values beside ours"),
]


def _cell(text):
    """Text for a Markdown table cell: a '|' in it (choices 'a | b') would end the cell."""
    return str(text).replace("|", "\\|")


def _default(value):
    if value is None:
        return "null"
    if value == "":
        return "''"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        value = list(value)
    return str(value)


def topics_md():
    rows = ["| topic | type | QoS | publisher | rate | content and units |", "|---|---|---|---|---|---|"]
    for name, typ, qos, pub, rate, units in TOPICS:
        rows.append(f"| `{name}` | `{typ}` | {qos} | {pub} | {rate} | {_cell(units)} |")
    return "\n".join(rows)


def params_md():
    out = []
    for node, specs in NODES.items():
        out.append(f"**{node}**\n")
        out.append("| parameter | type | default | units | valid range | description |")
        out.append("|---|---|---|---|---|---|")
        for p in specs:
            default = p.default if p.default != "" else "''"
            ro = " (read-only at run time)" if p.read_only else ""
            out.append(
                f"| `{p.name}` | {p.ros_type} | `{default}` | {p.units or '-'} | {_cell(p.range_text() or '-')} | "
                f"{_cell(p.description)}{ro} |"
            )
        out.append("")
    return "\n".join(out).rstrip()


def scenario_keys_md():
    out, shown = [], set()
    for title, prefix, classes, what in SCENARIO_SECTIONS:
        out += [f"**{title}**: {what}", "", "| key | default | units | valid | meaning |", "|---|---|---|---|---|"]
        for cls in classes:
            for p in params_of(cls, prefix):
                shape = " (one or per rotor)" if p.per_rotor else " (one or four)" if p.per_channel else ""
                unset = " (null: unset)" if p.optional else ""
                out.append(
                    f"| `{p.name}` | `{_default(p.default)}` | {p.units or '-'} | "
                    f"{_cell(p.range_text() or '-')}{shape}{unset} | {_cell(p.description)} |"
                )
        if prefix not in shown:  # the keys read by code, in the first section of their prefix
            shown.add(prefix)
            for key, default, meaning in UNSPECD.get(prefix, []):
                out.append(f"| `{prefix}{key}` | `{default}` | | | {_cell(meaning)} |")
        out.append("")
    return "\n".join(out).rstrip()


def layout_md():
    from quadftc_ros.batch.layout import table

    return table().rstrip()


PAGES = {
    "docs/topics.md": {"topics": topics_md},
    "docs/parameters.md": {"parameters": params_md},
    "docs/scenarios.md": {"scenario-keys": scenario_keys_md},
    "docs/batch.md": {"layout": layout_md},
}


def render(text, sections):
    for key, fn in sections.items():
        begin, end = f"<!-- {key}:begin -->", f"<!-- {key}:end -->"
        i, j = text.index(begin) + len(begin), text.index(end)
        text = text[:i] + "\n" + fn() + "\n" + text[j:]
    return text


def main():
    stale = []
    for page, sections in PAGES.items():
        path = ROOT / page
        text = path.read_text()
        new = render(text, sections)
        if new != text:
            stale.append(page)
            if "--check" not in sys.argv:
                path.write_text(new)
    if stale and "--check" in sys.argv:
        print(f"out of date: {', '.join(stale)}: run python tools/make_docs.py")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
