#!/usr/bin/env python3
"""Two navigation benchmarks compared run by run.

Every (start, run) of ``brain benchmark navigation`` meets the same seeded world
whatever ran before it (measured: the same 12 runs alike with one worker and two),
so two tables of the same seed and model differ only where the code or the options
did: this prints each run whose outcome or length changed, and how many runs a
change fixed and broke, for one method (``--method``, default the pose map).

    python scripts/compare_runs.py BEFORE/results.json AFTER/results.json [--method pose-map]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _runs(path: Path, method: str) -> dict[tuple, dict]:
    try:
        runs = json.loads(path.read_text())["runs"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        sys.exit(f"error: {path}: not a benchmark's results.json ({exc}); "
                 "give the one `brain benchmark navigation --out` wrote")
    return {(r["scenario"], r["start"], r["run"]): r for r in runs if r["method"] == method}


def _outcome(run: dict) -> str:
    return "arrived" if run["success"] else ("false stop" if run["reached"] else "gave up")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--method", default="pose-map")
    args = parser.parse_args()
    before, after = _runs(args.before, args.method), _runs(args.after, args.method)
    shared = sorted(set(before) & set(after))
    if not shared:
        sys.exit(f"error: no {args.method} run is in both {args.before} and {args.after}")
    fixed = broken = 0
    for key in shared:
        a, b = before[key], after[key]
        if a["actions"] == b["actions"] and a["success"] == b["success"] and a["reached"] == b["reached"]:
            continue
        fixed += b["success"] and not a["success"]
        broken += a["success"] and not b["success"]
        print(f"{key[0]} {key[1]} run {key[2]}: {_outcome(a)} after {a['actions']} actions, "
              f"{a['final_error_mm']:.0f} mm -> {_outcome(b)} after {b['actions']}, {b['final_error_mm']:.0f} mm")
    arrived = [sum(runs[k]["success"] for k in shared) for runs in (before, after)]
    false = [sum(runs[k]["reached"] and not runs[k]["success"] for k in shared) for runs in (before, after)]
    print(f"{len(shared)} runs: arrived {arrived[0]} -> {arrived[1]} ({fixed} fixed, {broken} broken), "
          f"false stops {false[0]} -> {false[1]}")


if __name__ == "__main__":
    main()
