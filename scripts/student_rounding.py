#!/usr/bin/python3
"""The demo's student under rounding perturbations: one table from the runs.

The same teacher, the same seed, the student trained with another thread
count (LibTorch and OpenBLAS sum in another order, so every step rounds
differently), and kept by each selection rule. Each run folder is one
`stun --threads T train-student ... --select RULE --out DIR`, with
DIR/val.json and DIR/test.json from `stun eval` of a run file embedding
best.pt as `stun` and last.pt as `last` (docs/results/student_uncertainty.md
gives the commands). Prints a Markdown table, and per run the Pearson
correlation between the validation ECE_r@1 and recall@1 over the epochs.

  scripts/student_rounding.py --teacher-metrics DEMO/metrics.json DIR... [--into FILE.md]

With --into it replaces the block `<!-- student-rounding:begin/end -->` of
FILE.md with the table instead of printing it.
"""
import argparse
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_block import write_or_print  # noqa: E402


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def r1(metrics, method):
    return metrics["methods"][method]["recall"]["1"]


def pearson(xs, ys):
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    sxx = sum((x - mx) ** 2 for x in xs)
    syy = sum((y - my) ** 2 for y in ys)
    return sxy / (sxx * syy) ** 0.5 if sxx > 0 and syy > 0 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--teacher-metrics", required=True,
                    help="metrics.json with the teacher's test recall@1 (the demo's)")
    ap.add_argument("runs", nargs="+", help="run folders (threads and rule read from the sidecar)")
    ap.add_argument("--into", help="Markdown file whose student-rounding block gets the table")
    a = ap.parse_args()
    lines = []
    teacher = r1(read_json(a.teacher_metrics), "teacher")
    lines.append("| threads | kept by | kept epoch | validation recall@1 per epoch | "
                 "validation ECE_r@1 per epoch | test r@1, kept | against the teacher | "
                 "test r@1, last epoch |")
    lines.append("|---|---|---|---|---|---|---|---|")
    correlations = []
    ece_by_epoch = {}  # epoch -> validation ECE_r@1 of every ECE-rule run
    margins = []       # (threads, ECE of the best-recall epoch - ECE of the kept one)
    for d in a.runs:
        best = read_json(os.path.join(d, "best.pt.json"))
        last = read_json(os.path.join(d, "last.pt.json"))
        m = re.search(r"t(\d+)_", os.path.basename(os.path.normpath(d)))
        threads = m.group(1) if m else "?"
        curves = last["curves"]
        rec, ece = curves["recall@1"], curves["ece_recall@1"]
        test = read_json(os.path.join(d, "test.json"))
        kept, final = r1(test, "stun"), r1(test, "last")
        lines.append(f"| {threads} | {best['select_by']} | {best['epoch'] + 1} | "
                     f"{', '.join(f'{x:.3f}' for x in rec)} | "
                     f"{', '.join(f'{x:.3f}' for x in ece)} | "
                     f"{kept:.3f} | {kept - teacher:+.3f} | {final:.3f} |")
        if best["select_by"] == "ece":
            correlations.append((threads, pearson(rec, ece)))
            for e, x in enumerate(ece):
                ece_by_epoch.setdefault(e + 1, []).append(x)
            top = max(range(len(rec)), key=lambda e: rec[e])
            if top != best["epoch"]:
                margins.append((threads, top + 1, best["epoch"] + 1,
                                ece[top] - ece[best["epoch"]]))
    lines.append("")
    lines.append(f"Teacher test recall@1: {teacher:.3f}. Pearson correlation of validation "
                 "ECE_r@1 with recall@1 over the epochs: " +
                 ", ".join(f"{c:.2f} ({t} thread{'s' if t != '1' else ''})"
                           for t, c in correlations) + ".")
    for t, top, kept, m in margins:
        lines.append(f"With {t} thread{'s' if t != '1' else ''} the default rule kept epoch {kept} "
                     f"over the best-recall epoch {top}, whose validation ECE_r@1 is higher by "
                     f"{m:.3f}.")
    lines.append("Range of one epoch's validation ECE_r@1 over the thread counts: " +
                 ", ".join(f"epoch {e} {min(v):.3f}-{max(v):.3f}"
                           for e, v in sorted(ece_by_epoch.items())) + ".")
    write_or_print(a.into, "student-rounding", lines)


if __name__ == "__main__":
    sys.exit(main())
