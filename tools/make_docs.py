"""Regenerate the README sections that are derived from code (topics, parameters).

python tools/make_docs.py          rewrite README.md in place
python tools/make_docs.py --check  exit 1 if README.md is out of date
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from quadftc_ros.nodes.specs import NODES  # noqa: E402
from quadftc_ros.topics import TOPICS  # noqa: E402


def _cell(text):
    """Text for a Markdown table cell: a '|' in it (choices 'a | b') would end the cell."""
    return str(text).replace("|", "\\|")


def topics_md():
    rows = ["| topic | type | QoS | publisher | rate | content and units |", "|---|---|---|---|---|---|"]
    for name, typ, qos, pub, rate, units in TOPICS:
        rows.append(f"| `{name}` | `{typ}` | {qos} | {pub} | {rate} | {_cell(units)} |")
    return "\n".join(rows)


def params_md():
    out = []
    for node, specs in NODES.items():
        out.append(f"**{node}**\n")
        out.append("| parameter | type | default | units | valid range | description |")
        out.append("|---|---|---|---|---|---|")
        for p in specs:
            default = p.default if p.default != "" else "''"
            ro = " (read-only at run time)" if p.read_only else ""
            out.append(
                f"| `{p.name}` | {p.kind} | `{default}` | {p.units or '-'} | {_cell(p.range_text() or '-')} | "
                f"{_cell(p.description)}{ro} |"
            )
        out.append("")
    return "\n".join(out).rstrip()


SECTIONS = {"topics": topics_md, "parameters": params_md}


def render(text):
    for key, fn in SECTIONS.items():
        begin, end = f"<!-- {key}:begin -->", f"<!-- {key}:end -->"
        i, j = text.index(begin) + len(begin), text.index(end)
        text = text[:i] + "\n" + fn() + "\n" + text[j:]
    return text


def main():
    readme = ROOT / "README.md"
    text = readme.read_text()
    new = render(text)
    if "--check" in sys.argv:
        if new != text:
            print("README.md is out of date: run python tools/make_docs.py")
            return 1
        return 0
    readme.write_text(new)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
