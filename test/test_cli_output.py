"""What a trial prints: a flight trial its position error and tilt (no angle flags: its angles
follow the position loop), a thesis trial its final errors beside the thesis' own values."""

from quadftc_ros.cli import main


def test_a_flight_trial_prints_its_position_error_and_tilt(capsys):
    assert main(["trial", "flight_quad_x_rotor1_loss50", "--duration", "6"]) == 0
    line = capsys.readouterr().out
    assert "position error" in line and "at most after the fault" in line and "peak tilt" in line
    assert "(!)" not in line


def test_a_thesis_trial_prints_the_thesis_values_beside_its_own(capsys):
    assert main(["trial", "ch4_rotor_3_loss50"]) == 0
    line = capsys.readouterr().out
    # ch4_rotor_3_loss50.yaml: thesis final_error z 0.0152, pitch 0.2457 (Table 4-5)
    assert "z=+0.01624 m (thesis +0.0152)" in line and "pitch=-12.39 deg (thesis +0.2457)(!)" in line
    assert "docs/reproduction.md" in line


def test_a_trial_cut_short_says_so_instead_of_comparing(capsys):
    """Cut before its fault: no "after the fault" peak; a thesis trial cut short gets no thesis
    values beside it (they are for the whole trial)."""
    assert main(["trial", "flight_quad_x_rotor1_loss50", "--duration", "4"]) == 0
    assert "at most (no fault in the time flown)" in capsys.readouterr().out
    assert main(["trial", "ch4_rotor_3_loss50", "--duration", "3"]) == 0
    line = capsys.readouterr().out
    assert "final error z=" in line and "thesis" not in line
