#!/usr/bin/env python3
"""Compares every JSON output under two output folders of `pivotal run`.

For refactors that must not change behaviour: run the same config before and
after into two folders, then

    python3 scripts/compare-outputs.py OLD_OUT NEW_OUT [--root OLD_ROOT=NEW_ROOT]

Every .json file must exist on both sides and hold the same values, key for
key and number for number, except the provenance fields that name the build
or the time (pivotal_version, git_revision and keys ending in _utc); --root
maps one side's absolute paths onto the other's. Every other file (clouds,
transforms, markups, PLUS XML, HTML) must be equal byte for byte once the same
paths are mapped and the same provenance is masked: ISO 8601 times, the PLUS
XML's Date attribute and "pivotal VERSION (REVISION)". Exits 1 on any
difference.
"""

import argparse
import json
import re
import sys
from pathlib import Path

MASKS = [
    (re.compile(rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z"), b"<time>"),
    (re.compile(rb'Date="\d{6}_\d{6}"'), b'Date="<time>"'),
    (re.compile(rb"pivotal \d+\.\d+\.\d+ \((?:[0-9a-f]+|unknown)\)"), b"pivotal <version>"),
]


def masked(data, roots):
    for old, new in roots:
        data = data.replace(old.encode(), new.encode())
    for pattern, repl in MASKS:
        data = pattern.sub(repl, data)
    return data

IGNORED = {"pivotal_version", "git_revision"}


def ignored(key):
    return key in IGNORED or key.endswith("_utc")


def walk(a, b, where, roots, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if ignored(k):
                continue
            if k not in a or k not in b:
                out.append(f"{where}/{k}: only in {'new' if k in b else 'old'}")
                continue
            walk(a[k], b[k], f"{where}/{k}", roots, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} elements, now {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            walk(x, y, f"{where}/{i}", roots, out)
    elif isinstance(a, str) and isinstance(b, str):
        for old, new in roots:
            a = a.replace(old, new)
        if a != b:
            out.append(f"{where}: {a!r} now {b!r}")
    elif a != b or type(a) is not type(b):
        out.append(f"{where}: {a!r} now {b!r}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--root", action="append", default=[], help="OLD=NEW path prefix")
    args = ap.parse_args()
    roots = [tuple(r.split("=", 1)) for r in args.root]
    old, new = Path(args.old), Path(args.new)
    files = sorted({p.relative_to(old) for p in old.rglob("*") if p.is_file()} |
                   {p.relative_to(new) for p in new.rglob("*") if p.is_file()})
    bad = 0
    same_json = 0
    other_differ = []
    for rel in files:
        a, b = old / rel, new / rel
        if not a.exists() or not b.exists():
            print(f"{rel}: only in {'new' if b.exists() else 'old'}")
            bad += 1
            continue
        if rel.suffix == ".json":
            diffs = []
            walk(json.loads(a.read_text()), json.loads(b.read_text()), "", roots, diffs)
            if diffs:
                bad += 1
                print(f"{rel}: {len(diffs)} difference(s)")
                for d in diffs[:20]:
                    print(f"  {d}")
            else:
                same_json += 1
        elif masked(a.read_bytes(), roots) != masked(b.read_bytes(), roots):
            other_differ.append(str(rel))
            bad += 1
    print(f"{same_json} JSON file(s) equal (ignoring {', '.join(sorted(IGNORED))} and *_utc), "
          f"{len(files) - same_json - bad} other file(s) equal once masked, {bad} file(s) differ; "
          f"{len(files)} files in all")
    if other_differ:
        print("other files that differ: " + ", ".join(other_differ))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
