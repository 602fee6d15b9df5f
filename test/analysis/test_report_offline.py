"""quadftc report on an offline run folder (no bag: its scenario.yaml is run again, deterministic):
the same metrics the trial printed."""

import json

from quadftc_ros.cli import main


def test_report_reads_an_offline_run_folder_as_the_trial_ended(tmp_path, capsys):
    assert main(["trial", "flight_quad_x_rotor1_loss50", "--duration", "6", "--out", str(tmp_path / "runs")]) == 0
    (run,) = (tmp_path / "runs").iterdir()
    capsys.readouterr()
    assert main(["report", str(run), "--out", str(tmp_path / "rep"), "--json"]) == 0
    (m,) = json.loads(capsys.readouterr().out)
    trial = json.loads((run / "metrics.json").read_text())
    assert m["final_error"] == trial["final_error"] and m["steps"] == trial["steps"] == 6000
    assert m["fault_time"] == 5.0 and (tmp_path / "rep" / "altitude.png").is_file()
