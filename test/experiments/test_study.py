"""Monte Carlo studies: seeded draws, the study folder (Parquet, CSV, figures, summary), bit-for-bit
repeats, resuming after Ctrl-C, a real Dask cluster, and specs refused with file, key and reason."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("numba", reason="studies run on the batch engine: the package's 'batch' extra")
pytest.importorskip("pyarrow")

from quadftc_ros.cli import main  # noqa: E402
from quadftc_ros.core.sim.engine import run_offline  # noqa: E402
from quadftc_ros.experiments.study import Spec, boundary, load_spec, parse_key, run_study  # noqa: E402

SPEC = {
    "name": "tiny",
    "base": "flight_quad_x_rotor1_loss50",
    "set": {
        "duration": 1.5,
        "events": [
            {"time": 0.0, "type": "uncertainty", "mass_scale": 1.0},
            {"time": 0.5, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5},
        ],
    },
    "members": 24,
    "seed": 7,
    "vary": {
        "events[1].rotors": {"choice": [[1], [2], [3], [4]]},
        "events[1].effectiveness": {"uniform": [0.0, 1.0]},
        "events[0].mass_scale": {"grid": [0.9, 1.1]},
    },
    "survival": {"max_final_position_error_m": 0.3},
    "chunk_size": 8,
}


def write_spec(tmp_path, spec=None, name="spec.yaml", **changes):
    data = json.loads(json.dumps(spec or SPEC))
    data.update(changes)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_keys_draws_and_grids():
    assert parse_key("events[1].rotors") == ["events", 1, "rotors"]
    assert parse_key("controller.ka[2]") == ["controller", "ka", 2]
    assert parse_key("a..b") is None and parse_key("[0]") is None and parse_key("a[x]") is None
    spec = Spec(json.loads(json.dumps(SPEC)), "<test>")
    draws = [spec.values(i) for i in range(spec.members)]
    assert draws == [spec.values(i) for i in range(spec.members)]  # member i: its own seeded stream
    assert all(v[0] in ([1], [2], [3], [4]) and 0.0 <= v[1] < 1.0 for v in draws)
    assert [v[2] for v in draws[:4]] == [0.9, 1.1, 0.9, 1.1]  # the grid cycles, one value per member
    other = Spec({**json.loads(json.dumps(SPEC)), "seed": 8}, "<test>")
    assert [other.values(i) for i in range(4)] != draws[:4]
    seeds = Spec({**json.loads(json.dumps(SPEC)), "vary": {"controller.ka[0]": {"integers": [2, 4]}}}, "<test>")
    assert {seeds.values(i)[0] for i in range(40)} == {2, 3, 4}  # both ends included, integers
    sc = spec.scenario(3)
    assert sc.name == "tiny_0000003" and sc.duration == 1.5
    f = sc.schedule.timeline[-1][1]
    assert f.mass_scale == draws[3][2]
    assert f.rotor_effectiveness[draws[3][0][0] - 1] == draws[3][1]


def test_boundary_interpolates_the_50pct_crossing():
    assert boundary([(0.1, 0.0, 5), (0.3, 0.25, 5), (0.5, 0.75, 5), (0.7, 1.0, 5)]) == pytest.approx(0.4)
    assert boundary([(0.1, 1.0, 5), (0.3, 1.0, 5)]) is None


@pytest.mark.parametrize(
    "changes, key, reason",
    [
        ({"members": 0}, "members", "expected an integer in 1..10000000"),
        ({"colour": 1}, "colour", "unknown key"),
        ({"vary": {"events[1].effectivenes": {"uniform": [0, 1]}}}, "vary.events[1].effectivenes", "no such key"),
        ({"vary": {"controller.kz": {"uniform": [0, 1]}}}, "vary.controller.kz", "no such key"),
        ({"vary": {"events[1].effectiveness": {"beta": [1, 2]}}}, "vary.events[1].effectiveness", "expected one of"),
        ({"vary": {"events[1].effectiveness": {"uniform": [0.5, 0.5]}}}, "uniform", "empty range"),
        ({"vary": {"events[1].time": {"normal": [1.0, 0.0]}}}, "normal", "std must be positive"),
        ({"vary": {"events[1].rotors": {"choice": []}}}, "choice", "non-empty list"),
        ({"vary": {"controller.ka[0]": {"integers": [5, 1]}}}, "integers", "two integers low <= high"),
        ({"vary": {"controller.ka[0]": {"integers": [0.5, 3]}}}, "integers", "two integers low <= high"),
        (
            {"vary": {"events[0].mass_scale": {"grid": {"from": 1, "to": 2, "count": 0}}}},
            "grid.count",
            "in 1..10000000",
        ),
        (
            {"vary": {"events[1].effectiveness": {"uniform": [0.5, 2.0]}}},
            "vary.events[1].effectiveness",
            "must be in (0, 1]",
        ),
        ({"vary": {}}, "vary", "expected a mapping"),
        ({"survival": {"max_fun": 1}}, "survival.max_fun", "unknown bound"),
        ({"figures": {"bins": 0}}, "figures.bins", "expected an integer in 1..1000"),
        ({"base": "no_such_scenario"}, "base", "unknown scenario"),
    ],
)
def test_bad_specs_exit_2_naming_the_file_the_key_and_the_reason(tmp_path, capsys, changes, key, reason):
    p = write_spec(tmp_path, **changes)
    assert main(["study", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and key in err and reason in err, err
    assert not (tmp_path / "out" / "members.parquet").exists()


def test_an_unreachable_scheduler_exits_2(tmp_path, capsys):
    p = write_spec(tmp_path)
    assert main(["study", str(p), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "tcp://127.0.0.1:9" in err and "cannot reach the Dask scheduler" in err


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    spec = write_spec(d)
    summary = run_study(spec, out=d / "a", stream=open(os.devnull, "w"))
    return spec, d / "a", summary


@pytest.mark.slow
@pytest.mark.compiled
def test_a_study_folder_has_one_row_per_member_and_matches_the_single_trial_engine(tiny_study):
    import pyarrow.parquet as pq

    spec_path, folder, summary = tiny_study
    for f in ("spec.yaml", "study.json", "members.parquet", "members.csv", "summary.json"):
        assert (folder / f).is_file(), f
    assert sorted(p.name for p in (folder / "figures").iterdir()) == [
        "errors.png",
        "survival.png",
        "survival_heatmap.png",
    ]
    rows = pq.read_table(folder / "members.parquet").to_pylist()
    assert [r["member"] for r in rows] == list(range(24))
    assert json.loads((folder / "study.json").read_text())["state"] == "finished"
    assert summary["members"] == 24 and summary["survived"] == sum(r["survived"] for r in rows)
    spec = load_spec(spec_path)
    for i in (0, 5, 23):  # a member is the single-trial engine's trial of its scenario
        res, _ = run_offline(spec.scenario(i))
        r = rows[i]
        assert r["events[1].effectiveness"] == spec.values(i)[1]
        assert abs(r["final_position_error_m"] - res["position"]["final_error_m"]) <= 1e-9
        assert abs(r["peak_tilt_deg"] - res["position"]["peak_tilt_deg"]) <= 1e-9
        assert r["survived"] == (not res["diverged"] and res["position"]["final_error_m"] <= 0.3)
    csv_lines = (folder / "members.csv").read_text().splitlines()
    assert len(csv_lines) == 25 and csv_lines[0].startswith("member,events[1].rotors,")


@pytest.mark.slow
@pytest.mark.compiled
def test_the_same_study_twice_gives_identical_parquet_and_a_folder_is_not_overwritten(tiny_study, tmp_path, capsys):
    spec_path, folder, _ = tiny_study
    run_study(spec_path, out=tmp_path / "b", stream=open(os.devnull, "w"))
    assert (tmp_path / "b" / "members.parquet").read_bytes() == (folder / "members.parquet").read_bytes()
    assert (tmp_path / "b" / "members.csv").read_bytes() == (folder / "members.csv").read_bytes()
    assert main(["study", str(spec_path), "--out", str(tmp_path / "b")]) == 2
    assert "--resume continues it" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.compiled
def test_ctrl_c_leaves_a_folder_that_resume_completes_bit_for_bit(tiny_study, tmp_path):
    """A real SIGINT to `quadftc study` once its first chunk is written; --resume runs only what is
    missing and gives the uninterrupted study's Parquet file."""
    spec_path, folder, _ = tiny_study
    slow = write_spec(tmp_path, name="slow.yaml", members=240, chunk_size=8)
    full = tmp_path / "full"
    run_study(slow, out=full, stream=open(os.devnull, "w"), figures=False)
    out = tmp_path / "cut"
    cmd = [sys.executable, "-m", "quadftc_ros.cli", "study", str(slow), "--out", str(out), "--no-figures"]
    # (a shell's background job inherits SIGINT ignored: the study must hear the one sent here)
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while not list((out / "chunks").glob("*.parquet")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert b"--resume continues" in err
    done = sorted((out / "chunks").glob("*.parquet"))
    assert 1 <= len(done) < 30 and not (out / "members.parquet").exists()
    assert json.loads((out / "study.json").read_text())["state"] == "interrupted"
    summary = run_study(slow, out=out, resume=True, stream=open(os.devnull, "w"), figures=False)
    assert summary["members_run_now"] == 240 - 8 * len(done)
    assert (out / "members.parquet").read_bytes() == (full / "members.parquet").read_bytes()


@pytest.mark.slow
@pytest.mark.compiled
def test_a_real_dask_cluster_gives_the_single_process_result(tiny_study, tmp_path):
    """distributed.LocalCluster with 2 worker processes: chunks go to the workers and come back as
    they finish; the files are those of the single-process study."""
    distributed = pytest.importorskip("distributed")
    spec_path, folder, _ = tiny_study
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
    ) as cluster:
        summary = run_study(spec_path, out=tmp_path / "dask", scheduler=cluster.scheduler_address,
                            stream=open(os.devnull, "w"))  # fmt: skip
    assert summary["members"] == 24
    assert (tmp_path / "dask" / "members.parquet").read_bytes() == (folder / "members.parquet").read_bytes()


DETECTOR_SPEC = {
    "name": "detector",
    "base": "flight_quad_x_noisy_rotor1_loss50_active",
    "set": {"duration": 1.6, "events": [{"time": 0.8, "type": "rotor_loss", "rotors": [1], "effectiveness": 0.5}]},
    "members": 6,
    "seed": 3,
    "vary": {"events[0].rotors": {"choice": [[1], [2], [3], [4]]}, "sensor.seed": {"choice": [1, 2, 3]}},
    "survival": {"max_final_position_error_m": 0.5},
    "chunk_size": 3,
}
RAMP_SPEC = {
    "name": "ramp",
    "base": "flight_quad_x_rotor1_degradation50",
    "set": {
        "duration": 1.5,
        "events": [
            {"time": 0.3, "type": "rotor_degradation", "rotors": [2], "effectiveness": 0.3, "duration": 0.6,
             "annunciated": True},
        ],
    },
    "members": 6,
    "seed": 5,
    "vary": {"events[0].effectiveness": {"uniform": [0.1, 0.9]}, "events[0].duration": {"uniform": [0.2, 1.0]}},
    "survival": {"max_final_position_error_m": 0.5},
    "chunk_size": 3,
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.compiled
@pytest.mark.parametrize("spec", [DETECTOR_SPEC, RAMP_SPEC], ids=["detector", "annunciated-ramp"])
def test_a_study_runs_the_fault_detector_and_annunciated_ramps_as_single_trials_do(tmp_path, spec):
    """Members whose controller's allocator follows the fault detector, and whose ramps are told to
    the allocator step by step, are the single-trial engine's trials of their scenarios."""
    import pyarrow.parquet as pq

    path = write_spec(tmp_path, spec)
    run_study(path, out=tmp_path / "out", stream=open(os.devnull, "w"), figures=False)
    rows = pq.read_table(tmp_path / "out" / "members.parquet").to_pylist()
    loaded = load_spec(path)
    assert len(rows) == 6
    for i, r in enumerate(rows):
        res, _ = run_offline(loaded.scenario(i))
        assert r["final_position_error_m"] == res["position"]["final_error_m"], i  # one by one: bit for bit
        assert r["peak_tilt_deg"] == res["position"]["peak_tilt_deg"], i
        dets = (res.get("detection") or {}).get("detections") or []
        assert r["detections"] == len(dets), i  # the detector's first verdict in the row
        if dets:
            assert (r["first_detection_rotor"], r["first_detection_time"]) == (dets[0]["rotor"], dets[0]["time"])
            last = (r["last_detection_rotor"], r["last_detection_time"], r["last_detection_kind"])
            assert last == (dets[-1]["rotor"], dets[-1]["time"], dets[-1]["kind"])  # and the one standing at the end
    if spec is DETECTOR_SPEC:
        assert any(r["detections"] for r in rows)  # the spec's faults are declared


@pytest.mark.parametrize("name", ["quad_x_detector_false_alarms", "quad_x_detector_false_alarms_air"])
def test_the_shipped_false_alarm_studies_fly_ten_hours_without_a_fault(name):
    root = Path(__file__).resolve().parents[2]
    spec = load_spec(root / "config" / "studies" / f"{name}.yaml")
    assert spec.members * spec.scenario(0).duration == 36000.0  # 10 flight-hours
    for i in (0, 1799):
        sc = spec.scenario(i)
        assert sc.detector is not None and sc.sensor.seed == i + 1
        assert not [e for e in sc.raw["events"] if e["type"] != "uncertainty"]  # no rotor fault
        if name.endswith("_air"):  # each flight in its own wind and gusts, the centre of mass off
            d = sc.disturbance
            assert d.gusty and d.windy and d.offset and abs(d.wind[0]) <= 5.0
    if name.endswith("_air"):  # the gusts' seeds drawn per member: all but a few differ
        assert len({spec.scenario(i).disturbance.seed for i in range(0, 1800, 60)}) == 30


def test_the_shipped_study_spec_is_valid():
    root = Path(__file__).resolve().parents[2]
    spec = load_spec(root / "config" / "studies" / "quad_x_single_rotor_loss.yaml")
    assert spec.members == 10000 and spec.base_name == "flight_quad_x_rotor1_loss50"
    assert [k for k, _, _ in spec.vary] == [
        "events[1].rotors",
        "events[1].effectiveness",
        "events[1].time",
        "events[0].mass_scale",
    ]
    assert not math.isnan(spec.values(9999)[1])


LANDING_SPEC = {
    "name": "landing",
    "base": "flight_quad_x_rotor1_loss70_land",
    "set": {"duration": 11.5},
    "members": 4,
    "seed": 2,
    "vary": {"events[0].time": {"uniform": [4.0, 4.5]}},
    "survival": {"max_final_position_error_m": 0.5},
    "chunk_size": 2,
}


@pytest.mark.slow
def test_a_study_of_what_the_loop_lacks_records_the_failsafe_landing_and_touchdown(tmp_path):
    """Landing members (the failsafe's mode land is not compiled yet) run on the single-trial
    engine; the members table says when the failsafe engaged (the fault's step), when the motors
    stopped and how fast it touched down, as each trial's JSON does."""
    import pyarrow.parquet as pq

    path = write_spec(tmp_path, LANDING_SPEC)
    run_study(path, out=tmp_path / "out", stream=open(os.devnull, "w"), figures=False)
    rows = pq.read_table(tmp_path / "out" / "members.parquet").to_pylist()
    loaded = load_spec(path)
    assert len(rows) == 4
    for i, r in enumerate(rows):
        res, _ = run_offline(loaded.scenario(i))
        fault = res["settings"]["events"][0]["time"]  # engaged on the first control step from the fault on
        assert r["failsafe_engaged_at"] == res["failsafe"]["engaged_at"]
        assert fault <= r["failsafe_engaged_at"] < fault + 1e-3
        assert r["landed_at"] == res["failsafe"]["landed_at"] and r["landed_at"] > r["failsafe_engaged_at"]
        assert r["touchdown_vertical_speed"] == res["touchdown"]["vertical_speed"] <= 0.5
        assert math.isnan(r["recovery_engaged_at"])


def test_the_shipped_upset_recovery_spec_is_valid():
    root = Path(__file__).resolve().parents[2]
    spec = load_spec(root / "config" / "studies" / "quad_x_upset_recovery.yaml")
    assert spec.members == 1000 and spec.base_name == "flight_quad_x_rotor1_failure"
    assert spec.scenario(0).recovery.enabled and spec.scenario(0).initial_position == (0.0, 0.0, 10.0)


# -- trust at the edges: bounded specs, safe names, failed members, checked resumes ---------------


@pytest.mark.parametrize(
    "text, reason",
    [
        ('a: &x ["lol", "lol"]\nb: [*x, *x]\nbase: ch4_fault_free\nmembers: 1\nvary: {}\n', "anchors are not accepted"),
        ("base: ch4_fault_free\nmembers: 1\nmembers: 2\nvary: {}\n", "duplicate key 'members'"),
        ("base: ch4_fault_free\nmembers: 1\nvary: " + "[" * 40 + "]" * 40 + "\n", "nested deeper"),
    ],
    ids=["alias-bomb", "duplicate-key", "deep"],
)
def test_specs_go_through_the_bounded_loader(tmp_path, capsys, text, reason):
    p = tmp_path / "spec.yaml"
    p.write_text(text)
    assert main(["study", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and "file" in err and reason in err, err


def test_a_spec_larger_than_the_bound_is_refused_before_it_is_read(tmp_path, capsys):
    p = write_spec(tmp_path, description="x" * 1_100_000)
    assert main(["study", str(p), "--out", str(tmp_path / "out")]) == 2
    assert "larger than 1,000,000 bytes" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "../../escaped", "a/b", "bell\x07"])
def test_study_and_scenario_names_are_one_safe_folder_name(tmp_path, capsys, name):
    """A name becomes a folder: one path component, printable, not starting with '.'."""
    from quadftc_ros.core.errors import ScenarioError
    from quadftc_ros.core.scenario import load_scenario, parse_scenario

    p = write_spec(tmp_path, {**SPEC, "name": name})
    assert main(["study", str(p), "--out", str(tmp_path / "out")]) == 2
    assert "name" in capsys.readouterr().err
    raw = dict(load_scenario("ch4_fault_free").raw, name=name)
    with pytest.raises(ScenarioError, match="name"):
        parse_scenario(raw, "named.yaml")
    assert not list(tmp_path.parent.glob("escaped*"))


def test_a_grid_too_large_is_refused_not_allocated(tmp_path, capsys):
    p = write_spec(tmp_path, vary={"events[0].mass_scale": {"grid": {"from": 0.9, "to": 1.1, "count": 10**9}}})
    assert main(["study", str(p), "--out", str(tmp_path / "out")]) == 2
    assert "grid.count" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.compiled
def test_a_member_whose_draw_makes_no_scenario_is_recorded_as_failed_and_the_study_goes_on(tmp_path):
    """A normal draw beyond a key's range (effectiveness above 1) is that member's failure, with
    its reason; the others run. The count is the number of draws outside (0, 1]."""
    import pyarrow.parquet as pq

    p = write_spec(tmp_path, vary={"events[1].effectiveness": {"normal": [0.7, 0.3]}}, members=24)
    spec = load_spec(p)
    bad = {i for i in range(24) if not 0.0 < spec.values(i)[0] <= 1.0}
    assert 0 < len(bad) < 24
    summary = run_study(p, out=tmp_path / "out", stream=open(os.devnull, "w"), figures=False)
    rows = pq.read_table(tmp_path / "out" / "members.parquet").to_pylist()
    assert summary["failed_to_run"] == len(bad)
    assert {r["member"] for r in rows if r["error"]} == bad
    for r in rows:
        if r["member"] in bad:
            assert not r["survived"] and "must be in (0, 1]" in r["error"] and math.isnan(r["final_position_error_m"])
        else:
            assert r["error"] == "" and r["steps"] > 0


@pytest.mark.slow
@pytest.mark.compiled
def test_resume_checks_every_chunk_and_reruns_damaged_or_foreign_ones(tiny_study, tmp_path, capsys):
    """A truncated chunk, an empty one and one of other members are named and run again: the
    result is the clean study's bit for bit. A changed spec is refused, naming what changed."""
    import shutil

    spec_path, clean, _ = tiny_study
    out = tmp_path / "copy"
    shutil.copytree(clean, out)
    chunks = sorted((out / "chunks").glob("*.parquet"))
    data = chunks[0].read_bytes()
    chunks[0].write_bytes(data[: len(data) // 2])  # truncated
    chunks[1].write_bytes(b"")  # empty
    chunks[2].write_bytes(data)  # a valid chunk, of other members
    (out / "members.parquet").unlink()
    stream = open(tmp_path / "log.txt", "w")
    summary = run_study(spec_path, out=out, resume=True, stream=stream, figures=False)
    stream.close()
    log = (tmp_path / "log.txt").read_text()
    assert summary["members_run_now"] == 24
    assert f"{chunks[0].name}: damaged" in log and f"{chunks[1].name}: damaged" in log
    assert f"{chunks[2].name}: holds other members" in log
    assert (out / "members.parquet").read_bytes() == (clean / "members.parquet").read_bytes()
    changed = write_spec(
        tmp_path, name="changed.yaml", vary={**SPEC["vary"], "events[1].effectiveness": {"uniform": [0.2, 1.0]}}
    )
    assert main(["study", str(changed), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "changed: vary.events[1].effectiveness" in err, err


def test_members_from_the_command_line_are_checked_as_the_specs_own(tmp_path, capsys):
    p = write_spec(tmp_path)
    assert main(["study", str(p), "--members", "0", "--out", str(tmp_path / "out")]) == 2
    assert "members" in capsys.readouterr().err and not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.compiled
def test_a_quick_look_with_fewer_members_runs_those_and_says_so_in_its_folder(tmp_path):
    import pyarrow.parquet as pq

    p = write_spec(tmp_path)
    assert main(["study", str(p), "--members", "3", "--out", str(tmp_path / "out"), "--no-figures"]) == 0
    assert pq.read_table(tmp_path / "out" / "members.parquet").num_rows == 3
    assert load_spec(tmp_path / "out" / "spec.yaml").members == 3


def test_figure_axes_name_the_varied_keys_in_words_with_units():
    from quadftc_ros.experiments.study import key_label

    assert key_label("events[1].effectiveness") == "event 2: effectiveness"
    assert key_label("events[0].time") == "event 1: time [s]"
    assert key_label("initial.attitude_deg[0]") == "initial attitude, roll [deg]"
    assert key_label("disturbance.wind[1]") == "wind, y [m/s]"
