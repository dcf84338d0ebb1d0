#!/usr/bin/env python3
"""Runs the same seeded solves with a build of grouprad, or says where two such runs' result JSON differ.

    tools/same-results.py run BINARY DIR [--quick]
    tools/same-results.py compare OLD_DIR NEW_DIR [--ignore KEY ...]

Each solve is capped by iterations, not time, so both builds do the same work: desk, cornell and
plant, both modes, groups none, auto, objects and bbox, each refining its mesh afresh
(`--remesh`: a kept mesh of another build is not its own). `wall_seconds` and `preparation`
are always ignored;
`--ignore` names further keys (dotted, from the top of the file: `settings`,
`settings.grouping`). `compare` prints one line a run and, last, `differ N`: the runs whose
results differ (or that only one folder has).
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

SCENES = ["desk", "cornell", "plant"]
MODES = {"undirected": 30, "directed": 12}
GROUPS = ["none", "auto", "objects", "bbox"]


def run(binary, scene, mode, groups, iterations, out):
    cmd = [binary, "solve", scene, "--mode", mode, "--groups", groups, "--max-iterations", str(iterations),
           "--threads", "2", "--json", str(out), "--remesh"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads(out.read_text())


def drop(value, keys, path=""):
    if isinstance(value, dict):
        return {k: drop(v, keys, f"{path}.{k}" if path else k) for k, v in value.items()
                if (f"{path}.{k}" if path else k) not in keys}
    if isinstance(value, list):
        return [drop(v, keys, path) for v in value]
    return value


def first_difference(a, b, path="$"):
    if type(a) is not type(b):
        return f"{path}: {a!r} against {b!r}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}.{k}: only in {'the second' if k not in a else 'the first'}"
            d = first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} items against {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} against {b!r}"


def runs(quick):
    for scene in SCENES[:2] if quick else SCENES:
        for mode, iterations in MODES.items():
            for groups in GROUPS:
                yield scene, mode, groups, iterations


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("verb", choices=["run", "compare"])
    parser.add_argument("first")
    parser.add_argument("second")
    parser.add_argument("--ignore", nargs="*", default=[])
    parser.add_argument("--quick", action="store_true", help="run: desk and cornell only")
    args = parser.parse_args()
    if args.verb == "run":
        out = Path(args.second)
        out.mkdir(parents=True, exist_ok=True)
        for scene, mode, groups, iterations in runs(args.quick):
            run(args.first, scene, mode, groups, iterations, out / f"{scene}-{mode}-{groups}.json")
            print(f"{scene}-{mode}-{groups}", flush=True)
        return
    ignore = set(args.ignore) | {"wall_seconds", "preparation"}
    old, new = Path(args.first), Path(args.second)
    differ = 0
    for path in sorted(set(p.name for p in old.glob("*.json")) | set(p.name for p in new.glob("*.json"))):
        if not (old / path).exists() or not (new / path).exists():
            d = "only in one folder"
        else:
            a, b = (json.loads((f / path).read_text()) for f in (old, new))
            d = first_difference(drop(a, ignore), drop(b, ignore))
        differ += d is not None
        print(f"{path:36} {'same' if d is None else 'DIFFERS ' + d}", flush=True)
    print(f"differ {differ}")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
