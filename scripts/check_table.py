#!/usr/bin/env python3
"""Regenerates the README's table of checks (study, id, paper line, and the expectation at
each profile where it is evaluated: the check's own, or its `at.PROFILE` one) from
pipeline.toml, in the pipeline's study order.
tests/system/pipeline.rs (`readme_lists_every_check`) fails when the table is out of date."""
import sys
import tomllib
from pathlib import Path

root = Path(__file__).resolve().parent.parent
p = tomllib.loads((root / "pipeline.toml").read_text())
rows = ["| study | check | paper line | ci | quick | paper |",
        "|---|---|---|---|---|---|"]
for study in p["pipeline"]["studies"]:
    for c in p["studies"].get(study, {}).get("checks", []):  # the tradeoff has none
        at = c.get("at", {})
        marks = " | ".join(at.get(pr, c)["expectation"] if pr in c["profiles"] else ""
                           for pr in ("ci", "quick", "paper"))
        rows.append(f"| {study} | `{c['id']}` | L{c['line']} | {marks} |")
readme = root / "README.md"
lines = readme.read_text().split("\n")
start = lines.index(rows[0])
end = start
while end < len(lines) and lines[end].startswith("|"):
    end += 1
lines[start:end] = rows
readme.write_text("\n".join(lines))
print(f"{len(rows) - 2} checks", file=sys.stderr)
