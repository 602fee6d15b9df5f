"""Campaigns on the offline engine: summary tables beside the thesis, figures, progress."""

import csv
import io

import pytest

from quadftc_ros.experiments.campaign import Progress, group_scenarios, run_campaign


def test_groups_select_by_chapter():
    assert len(group_scenarios("ch3")) == 6
    assert len(group_scenarios("ch4")) == 19
    assert len(group_scenarios("ch5")) == 8
    assert len(group_scenarios("ch6")) == 6
    assert len(group_scenarios("all")) == 39
    with pytest.raises(ValueError, match="group must be one of"):
        group_scenarios("ch9")


@pytest.mark.slow
def test_ch6_campaign_writes_summary_and_figures(tmp_path):
    results, figures, series = run_campaign("ch6", out=tmp_path, jobs=2, progress=False)
    assert set(results) == set(group_scenarios("ch6"))
    rows = list(csv.DictReader(io.StringIO((tmp_path / "summary.csv").read_text())))
    assert {r["scenario"] for r in rows} == set(results)
    md = (tmp_path / "summary.md").read_text()
    assert "| ch6_battery_low |" in md and "(!)" in md  # the uncompensated low battery misses 5%
    assert (tmp_path / "figures" / "ch6_batteries_altitude.png").stat().st_size > 20_000
    assert "ch6_batteries_compensated_altitude" in figures
    assert max(series["ch6_battery_full"]["z"]) > 0.4  # the full battery overshoots


def test_progress_bar_counts_to_the_end():
    out = io.StringIO()
    bar = Progress(3, stream=out)
    for name in ("a", "b", "c"):
        bar.step(name)
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and lines[-1].startswith("[" + "#" * 30 + "] 3/3 c")


@pytest.mark.slow
def test_a_flight_campaign_draws_a_figure_per_trial_and_links_it():
    """`campaign flight` used to write its table and no figure of the flights."""
    import tempfile
    from pathlib import Path

    names = ["flight_quad_x_rotor1_loss50", "flight_quad_x_cog2cm"]
    with tempfile.TemporaryDirectory() as d:
        _, figures, _ = run_campaign("flight", out=d, jobs=1, names=names, progress=False)
        md = (Path(d) / "flight.md").read_text()
        for n in names:
            assert (Path(d) / "figures" / f"{n}.png").stat().st_size > 20_000 and n + "_flight" in figures
            assert f"[`{n}`](figures/{n}.png)" in md
