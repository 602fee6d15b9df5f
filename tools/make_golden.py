"""Write test/golden/thesis_scenarios.json: the offline metrics of every shipped thesis scenario
(ch3_* .. ch6_*), as the reproduction report gives them. The golden test holds every later
change of the core to these numbers bit for bit. Regenerate only on purpose:
    python tools/make_golden.py
"""

import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "test" / "golden" / "thesis_scenarios.json"
KEYS = (
    "final_error",
    "rms_error",
    "peak_error_after_fault",
    "diverged",
    "divergence_reason",
    "steps",
    "final_time",
    "final_estimates",
)


def thesis_names():
    from quadftc_ros.core.scenario import list_scenarios

    return [n for n in list_scenarios() if n[:4] in ("ch3_", "ch4_", "ch5_", "ch6_")]


def golden_entry(name):
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    result, _ = run_offline(load_scenario(name))
    return name, {k: result[k] for k in KEYS}


def compute(jobs=2):
    with ProcessPoolExecutor(jobs) as pool:
        return dict(pool.map(golden_entry, thesis_names()))


def main():
    sys.path.insert(0, str(ROOT))
    data = compute()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    # json writes floats with repr(), which round-trips every bit.
    OUT.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {OUT} ({len(data)} scenarios)")


if __name__ == "__main__":
    main()
