#!/usr/bin/env python3
"""Refresh the measured values quoted in the check reasons of pipeline.toml.

After a profile's study is recomputed (other numerics, a physics change), the reasons that
quote its numbers as ``name = value`` (the way `rbcflow check` prints a measured quantity)
still show the old values. This script reads the new ones from that run's ``checks.json``
and rewrites, in every reason of those checks whose text starts with ``--marker`` (default
"Measured at level 2", the quick profile's reasons), each ``name = value`` whose ``name``
the check measured. It prints every change, and lists the reasons that also hold numbers
in prose, which a person must read again against the new values (the script does not
touch them, nor any verdict or expectation: a verdict that moved shows in `rbcflow check`).

    python3 scripts/refresh_reasons.py figures/quick/checks.json [--study extension] [--dry-run]
"""
import argparse
import json
import re
import sys

NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|NaN|inf"


def check_blocks(text):
    """(id, start, end) of every `[[studies.S.checks]]` block with its `.at.PROFILE`
    sub-tables; `end` is the next table heading of anything else."""
    heads = [(m.start(), m.group(0)) for m in re.finditer(r"^\[.*$", text, re.M)]
    out = []
    for i, (s, head) in enumerate(heads):
        m = re.match(r"\[\[studies\.([^\]]+)\.checks\]\]", head)
        if not m:
            continue
        sub = f"[studies.{m.group(1)}.checks.at."
        end = next((h for h, t in heads[i + 1:] if not t.startswith(sub)), len(text))
        found = re.search(r'^id = "([^"]+)"', text[s:end], re.M)
        if found:
            out.append((found.group(1), s, end))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checks", help="checks.json of the recomputed run")
    ap.add_argument("--pipeline", default="pipeline.toml")
    ap.add_argument("--study", action="append", help="only these studies (repeatable)")
    ap.add_argument("--marker", default="Measured at level 2")
    ap.add_argument("--dry-run", action="store_true")
    a = ap.parse_args()
    checks = json.load(open(a.checks))
    measured = {
        (c["study"], c["id"]): c.get("measured") or {}
        for c in checks
        if not a.study or c["study"] in a.study
    }
    text = open(a.pipeline).read()
    changes, prose = [], []
    pieces, last = [], 0
    for cid, s, e in check_blocks(text):
        block = text[s:e]
        study = re.search(r"^\[\[studies\.([^\]]+)\.checks\]\]", block).group(1)
        values = measured.get((study, cid))
        if values is None:
            continue

        def fix_reason(m):
            body = m.group(2)
            if not body.startswith(a.marker):
                return m.group(0)

            def fix(q):
                name, old = q.group(1), q.group(2)
                new = values.get(name)
                if new is None or new == old:
                    return q.group(0)
                changes.append(f"{study}/{cid}: {name} {old} -> {new}")
                return f"{name} = {new}"

            new_body = re.sub(r"([A-Za-z_][\w]*\.[\w]+) = (" + NUMBER + ")", fix, body)
            rest = re.sub(r"([A-Za-z_][\w]*\.[\w]+) = (" + NUMBER + ")", "", new_body)
            if re.search(r"\d\.\d", rest):
                prose.append(f"{study}/{cid}")
            return m.group(1) + new_body + m.group(3)

        block = re.sub(r'(reason = """)(.*?)(""")', fix_reason, block, flags=re.S)
        pieces.append(text[last:s])
        pieces.append(block)
        last = e
    pieces.append(text[last:])
    new_text = "".join(pieces)
    for c in changes:
        print(c)
    print(f"{len(changes)} quoted value(s) changed", file=sys.stderr)
    if prose:
        print("reasons with numbers in prose, to read again:", file=sys.stderr)
        for p in sorted(set(prose)):
            print(f"  {p}", file=sys.stderr)
    if not a.dry_run and new_text != text:
        open(a.pipeline, "w").write(new_text)


if __name__ == "__main__":
    main()
