"""Gaps in a recording (analysis/gaps.py): a jump of more than one control period between two
stamps of a topic is a gap of the steps in between; a re-sent stamp is not."""

from quadftc_ros.analysis.gaps import StepGaps

MS = 1_000_000


def test_a_gap_is_the_steps_between_two_stamps_and_a_resent_step_is_none():
    g = StepGaps(MS)
    for k in [*range(0, 10), 9, *range(10, 20), *range(598, 700)]:  # step 9 re-sent; 20..597 lost
        g.see("/quadftc/rotor_cmd", k * MS)
    for k in range(3, 700):  # a topic that began late: no gap, its first stamp says it
        g.see("/quadftc/control", k * MS)
    assert g.gaps() == [{"topic": "/quadftc/rotor_cmd", "first_step": 20, "steps": 578}]
    assert g.first == {"/quadftc/rotor_cmd": 0, "/quadftc/control": 3 * MS}


def test_gaps_come_sorted_by_topic_and_step():
    g = StepGaps(2 * MS)  # 500 Hz
    for t in (0, 2, 10, 12, 20):
        g.see("/b", t * MS)
    for t in (0, 6):
        g.see("/a", t * MS)
    assert g.gaps() == [
        {"topic": "/a", "first_step": 1, "steps": 2},
        {"topic": "/b", "first_step": 2, "steps": 3},
        {"topic": "/b", "first_step": 7, "steps": 3},
    ]
