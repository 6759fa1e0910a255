#!/usr/bin/python3
"""How far the rounding of a run moves the demo's teacher, from the runs' own files.

  scripts/teacher_rounding.py [--into PAGE --block NAME] LABEL=TEACHER_DIR=METRICS_JSON ...

Each TEACHER_DIR is a finished `stun train-teacher` folder (the sidecar of
its best.pt and its curves.json); METRICS_JSON is `stun eval --json` of its test-split run
file, or the demo's metrics.json, read for the method named `teacher`.
Writes one row per run (validation recall@1 per epoch, the kept epoch, test
recall@1) and the range of the test recall@1 over the runs, into the
generated block NAME of PAGE (`<!-- NAME:begin/end -->`), or prints them.
Nothing in the table is typed.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_block import write_or_print  # noqa: E402


def row(label, teacher_dir, metrics_path):
    with open(os.path.join(teacher_dir, "best.pt.json")) as f:
        best = json.load(f)
    with open(os.path.join(teacher_dir, "curves.json")) as f:
        curves = json.load(f)
    with open(metrics_path) as f:
        metrics = json.load(f)
    test = metrics["methods"]["teacher"]["recall"]["1"]
    val = ", ".join(f"{r:.3f}" for r in curves["recall@1"])
    return test, f"| {label} | {val} | {best['best_epoch'] + 1} | {test:.3f} |"


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="LABEL=TEACHER_DIR=METRICS_JSON")
    ap.add_argument("--into")
    ap.add_argument("--block", default="teacher-rounding")
    a = ap.parse_args()
    lines = ["| run | validation recall@1 per epoch | kept epoch | test recall@1 |",
             "|---|---|---|---|"]
    tests = []
    for spec in a.runs:
        parts = spec.split("=")
        if len(parts) != 3:
            sys.exit(f"teacher_rounding: expected LABEL=TEACHER_DIR=METRICS_JSON, got {spec!r}")
        test, line = row(*parts)
        tests.append(test)
        lines.append(line)
    lines += ["", f"Test recall@1 over these runs: {min(tests):.3f} - {max(tests):.3f} "
              f"(mean {sum(tests) / len(tests):.3f})."]
    write_or_print(a.into, a.block, lines)


if __name__ == "__main__":
    main()
