"""Hostile and careless input to the fault-command and scenario parsers: each case of issue
"Hardening" that used to be accepted, crash, or answer at length is refused with a short reason
naming the key."""

import json
import random
import re

import pytest

from quadftc_ros.core.errors import FaultError, ScenarioError
from quadftc_ros.core.faults.events import COMMAND_MAX_BYTES, parse_fault_command
from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.textio import printable, quote

# 9 levels of 9 aliases: 9^9 (387 million) strings once expanded, from about 360 bytes.
ALIAS_BOMB = "a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
    f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi")
)
CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def refusal(text):
    with pytest.raises(FaultError) as info:
        parse_fault_command(text, now_ns=0)
    reason = str(info.value)
    assert not CONTROL.search(reason), reason
    return reason


def test_an_alias_bomb_is_refused_at_once_and_briefly():
    assert len(ALIAS_BOMB) < 420
    reason = refusal(ALIAS_BOMB)
    assert "aliases are not accepted" in reason or "anchors are not accepted" in reason
    assert len(reason) < 200


@pytest.mark.parametrize(
    "command, names",
    [
        ('{"type": "rotor_loss", "rotors": [1], "effectiveness": true}', "'effectiveness' must be a number"),
        ('{"type": "rotor_loss", "rotors": [1], "effectiveness": "0.25"}', "'effectiveness' must be a number"),
        ('{"type": "uncertainty", "mass_scale": true}', "'mass_scale' must be a number"),
        ('{"type": "rotor_loss", "rotors": 3, "effectiveness": 0.5}', "'rotors' must be a non-empty list"),
        ('{"type": "rotor_loss", "rotors": [1], "effectiveness": NaN}', "NaN is not a number"),
        ('{"type": "rotor_loss", "rotors": [1], "effectiveness": 1e999}', "is not a number"),
        ("{type: rotor_loss, rotors: [1], effectiveness: .nan}", "'effectiveness' must be in (0, 1]"),
        ('{"type": "clear", "type": "rotor_loss"}', "duplicate key 'type'"),
        ("type: clear\ntype: rotor_loss\n", "duplicate key 'type'"),
        ('{"type": "rotor_loss", "rotors": [1e300], "effectiveness": 0.5}', "'rotors' entries must be integers"),
        ('{"type": "rotor_loss", "rotors": [NaN], "effectiveness": 0.5}', "NaN is not a number"),
        ("{type: rotor_loss, rotors: [.nan], effectiveness: 0.5}", "'rotors' entries must be integers"),
        ('{"type": "clear", "time": 1e300}', "'time' must be a number of seconds in [0, 1e+06]"),
        ("[" * 100_000 + "]" * 100_000, "longer than"),
        ("[" * 2_000 + "]" * 2_000, "nested deeper than"),
        ("- " * 1_000 + "x", "nested deeper than"),
        ("x" * (COMMAND_MAX_BYTES + 1), f"longer than {COMMAND_MAX_BYTES} bytes"),
    ],
)
def test_wrong_types_and_values_are_refused_naming_the_key(command, names):
    assert names in refusal(command)


def test_refusals_quote_at_most_about_100_characters_of_a_value():
    reason = refusal(json.dumps({"type": "rotor_loss", "rotors": [1], "effectiveness": "y" * 3000}))
    assert "'effectiveness'" in reason and len(reason) < 250


def test_keys_with_control_characters_are_escaped_not_written_raw():
    forged = "x\n[ERROR] [plant]: \x1b[31m"
    reason = refusal(json.dumps({"type": "clear", forged: 1}))
    assert "\\n[ERROR]" in reason and "\\x1b" in reason
    assert printable("a\nb\x1b") == "a\\nb\\x1b" and quote("\x00" * 1000).startswith("'\\x00")


@pytest.mark.slow
def test_ten_thousand_seeded_hostile_commands_are_each_answered_briefly():
    rng = random.Random(7)
    values = [True, None, "0.5", "", [], {}, [[1]], 1e308, -0.0, 0, 5, 0.5, "\x1b[2J", "∞", 2**70]
    keys = ["type", "time", "rotors", "channels", "effectiveness", "mass_scale", "annunciated", "\n", "type "]
    keys += ["thrust", "low", "high", "seed", "duration", "fault", "period", "duty", "until"]
    kinds = ["rotor_loss", "rotor_failure", "channel_loss", "uncertainty", "clear", "Rotor_Loss", 3]
    kinds += ["rotor_stuck", "rotor_float", "rotor_degradation", "intermittent"]
    values += [{"type": "rotor_stuck", "rotors": [1]}, {"type": "intermittent"}, {"type": "rotor_loss", "time": 1}]
    answered = accepted = 0
    for _ in range(10_000):
        form = rng.randrange(4)
        if form == 0:
            d = {"type": rng.choice(kinds)}
            for k in rng.sample(keys, rng.randrange(4)):
                d[k] = rng.choice(values + [[rng.choice(values)]])
            text = json.dumps(d)
        elif form == 1:
            text = ALIAS_BOMB[: rng.randrange(len(ALIAS_BOMB))]
        elif form == 2:
            text = "".join(chr(rng.randrange(1, 0x3000)) for _ in range(rng.randrange(1, 200)))
        else:
            text = rng.choice(["{", "[", "{a: ", "- "]) * rng.randrange(1, 3000)
        try:
            parse_fault_command(text, now_ns=0)
            accepted += 1
        except FaultError as exc:
            assert len(str(exc)) < 400 and not CONTROL.search(str(exc)), str(exc)[:500]
        answered += 1
    assert answered == 10_000 and accepted < 2_000


@pytest.mark.parametrize(
    "text, key, reason",
    [
        ("", "file", "is empty"),
        ("- a\n- b\n", "file", "must be a mapping"),
        ("duration: 30\n", "controller", "is required"),
        (ALIAS_BOMB, "file", "not accepted"),
        ("controller: {type: lyapunov}\nduration: 1\nduration: 2\n", "file", "duplicate key 'duration'"),
        (
            "controller: {type: lyapunov}\nduration: 10\nevents:\n- {time: 20, type: clear}\n",
            "events[0].time",
            "after the end of the trial",
        ),
        ("controller: {type: lyapunov}\n\x1b[31mred: 1\n", "file", "not valid YAML"),
        ('controller: {type: lyapunov}\n"a\\eb\\n": 1\n', "a\\x1bb\\n", "unknown key"),
    ],
)
def test_scenario_files_that_used_to_run_a_default_trial_are_refused(tmp_path, text, key, reason):
    path = tmp_path / "mine.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == key and reason in info.value.reason, str(info.value)
    assert not CONTROL.search(str(info.value))
