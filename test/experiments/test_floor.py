"""The benchmark's yardstick (experiments/floor.py) does the single-trial engine's arithmetic, in
its order: the ratio the benchmark prints compares equal work."""

import math

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.core.sim.engine import run_offline
from quadftc_ros.experiments.floor import thesis_trial

# the floor's row: t, the 12 states, the tracked references, the wrench, V, delivered thrust, b
COLUMNS = (
    ["t", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "droll", "dpitch", "dyaw"]
    + ["x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref", "thrust", "mx", "my", "mz", "lyapunov"]
    + ["f1", "f2", "f3", "f4", "b1", "b2", "b3", "b4"]
)


def _same(a, b):
    return a == b or (math.isnan(a) and math.isnan(b))


def test_the_floor_loop_reproduces_the_engines_trace_bit_for_bit():
    _, trace = run_offline(load_scenario("ch4_rotor_1_loss50"))
    rows = thesis_trial()
    width = len(COLUMNS)
    assert len(rows) == width * 30001
    for j, name in enumerate(COLUMNS):
        engine = trace.columns[name]
        floor = rows[j::width]
        bad = [k for k in range(30001) if not _same(float(engine[k]), floor[k])]
        assert not bad, f"{name} differs from step {bad[0]}: {engine[bad[0]]!r} vs {floor[bad[0]]!r}"
