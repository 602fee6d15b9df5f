"""Every thesis scenario keeps the results it had before the core was generalised, bit for bit
(test/golden/thesis_scenarios.json, written by tools/make_golden.py from the landed core)."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = json.loads((ROOT / "test" / "golden" / "thesis_scenarios.json").read_text())


@pytest.fixture(scope="module")
def current(request):
    # conftest starts the catalogue in a background process as soon as this test is selected, so
    # it runs beside the ROS tests (which spend much of their time waiting on discovery).
    pending = getattr(request.config, "_golden_pending", None)
    if pending is not None:
        return {name: f.result()[1] for name, f in pending.items()}
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from make_golden import compute
    finally:
        sys.path.pop(0)
    return compute(jobs=2)


@pytest.mark.slow
def test_golden_covers_every_shipped_thesis_scenario(current):
    assert sorted(current) == sorted(GOLDEN)
    assert len(GOLDEN) == 39


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_thesis_scenario_is_bit_identical(current, name):
    assert current[name] == GOLDEN[name]  # exact: floats compared bit for bit
