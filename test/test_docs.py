"""The README's topic and parameter tables are generated from the code; they must be current."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_tables_match_the_code():
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "make_docs.py"), "--check"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_node_parameter_is_in_the_readme():
    from quadftc_ros.nodes.specs import NODES

    text = (ROOT / "README.md").read_text()
    for specs in NODES.values():
        for p in specs:
            assert f"`{p.name}`" in text, p.name
