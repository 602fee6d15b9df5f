"""The FTC comparison from a study (experiments/comparison.py): intervals against their closed
forms, cells from member rows, and the shipped spec: 100 seeds in every one of its 28 cells."""

import json
import math
from pathlib import Path

import pytest

from quadftc_ros.experiments.comparison import cells, fault_of, mean_interval, scheme_of, table, wilson

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "config" / "studies" / "quad_x_ftc_comparison.yaml"


def test_the_wilson_interval_and_the_mean_interval_have_their_closed_forms():
    z2 = 1.959963984540054**2
    assert wilson(0, 100) == pytest.approx((0.0, z2 / (100 + z2)), abs=1e-15)  # no success: [0, z^2/(n+z^2)]
    lo, hi = wilson(100, 100)
    assert hi == 1.0 and lo == pytest.approx(100 / (100 + z2), rel=1e-12)
    lo, hi = wilson(50, 100)
    assert lo + hi == pytest.approx(1.0, abs=1e-12) and 0.40 < lo < 0.41  # symmetric about 1/2
    m, h, n = mean_interval([1.0, 2.0, 3.0, 4.0, math.nan, None])
    assert (m, n) == (2.5, 4) and h == pytest.approx(1.959963984540054 * math.sqrt(5.0 / 3.0) / 2.0, rel=1e-12)


def test_schemes_and_faults_are_named_from_the_members_own_settings():
    passive = {"type": "lyapunov", "ka": [5.0, 15.0, 15.0, 15.0], "fault_source": "none"}
    assert scheme_of(json.dumps(passive)) == "passive"
    assert scheme_of({**passive, "fault_source": "detector"}) == "active"
    same = {"type": "adaptive", "c1": [5.0, 15.0, 15.0, 15.0], "c2": [30.0, 15.0, 15.0, 15.0]}
    assert (
        scheme_of(same) == "adaptive (same gains)" and scheme_of({**same, "c1": [2.0] * 4}) == "adaptive (own tuning)"
    )
    assert fault_of([{"type": "rotor_loss", "effectiveness": 0.2}]) == "80% loss"
    inner = {"type": "intermittent", "fault": {"type": "rotor_failure"}}
    assert fault_of(json.dumps([inner])) == "intermittent failure"
    assert fault_of([{"type": "rotor_float", "low": 0.0, "high": 1.0}]) == "float 0..1 N"


def test_cells_count_survivors_and_average_only_the_flights_that_did_not_diverge():
    ev = json.dumps([{"type": "rotor_failure"}])
    ctl = json.dumps({"type": "lyapunov", "fault_source": "none"})

    def row(survived, diverged, peak):
        return {"events": ev, "controller": ctl, "survived": survived, "diverged": diverged,
                "peak_position_error_m": peak, "final_position_error_m": peak / 2, "peak_tilt_deg": 10.0}  # fmt: skip

    rows = [row(True, False, 0.2), row(False, False, 0.4), row(False, True, math.nan)]
    (c,) = cells(rows)
    assert (c["fault"], c["scheme"], c["n"], c["survived"], c["diverged"]) == ("failure", "passive", 3, 1, 1)
    assert c["peak_position_error_m"][0] == pytest.approx(0.3) and c["peak_position_error_m"][2] == 2
    assert "| failure | passive | 3 | 33% (" in table(rows)


def test_the_shipped_spec_has_100_seeds_in_each_of_its_28_cells():
    from quadftc_ros.experiments.study import load_spec

    spec = load_spec(SPEC)
    assert spec.members == spec.grid_size == 2800
    keys = [k for k, _, _ in spec.vary]
    seen = {}
    for i in range(spec.members):
        v = dict(zip(keys, spec.values(i)))
        cell = (scheme_of(v["controller"]), fault_of(v["events"]))
        seen.setdefault(cell, set()).add(v["sensor.seed"])
    assert len(seen) == 28 and all(len(s) == 100 for s in seen.values())
    assert {s for s, _ in seen} == {"passive", "adaptive (same gains)", "adaptive (own tuning)", "active"}


@pytest.mark.compiled
@pytest.mark.slow
def test_a_comparison_study_s_table_comes_from_its_members(tmp_path, capsys):
    """The spec's first 8 members (passive, 30% loss, seeds 1..8) as a study, then its table."""
    from quadftc_ros.cli import main

    out = tmp_path / "cmp"
    assert main(["study", str(SPEC), "--members", "8", "--out", str(out), "--no-figures"]) == 0
    capsys.readouterr()
    assert main(["compare", "--study", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| 30% loss | passive | 8 | 100% (" in text and (out / "comparison.md").read_text().strip() in text
    assert main(["compare", "--study", str(tmp_path)]) == 2  # not a study folder
