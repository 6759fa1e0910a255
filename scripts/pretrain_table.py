#!/usr/bin/python3
"""The paper's start, emulated: random against pretrained starts, from the runs.

Each seed folder holds one seed's teacher and student and their evaluation:
  student/best.pt.json   the kept student's sidecar (validation spread of sigma^2)
  SPLIT.json             `stun eval SPLIT.h5 --derived l2,pa,sue --json` of a run
                         file with the methods `teacher` and `stun`
  SPLIT.free.txt         `scripts/free_score_comparison.py SPLIT.h5 --residual
                         stun=teacher` (the residual's own AUC-PR)
Prints a Markdown table, one row per start, mean ± sample sd over the seeds,
of the given split (docs/results/pretrained_start.md gives the commands).

  scripts/pretrain_table.py --split test LABEL=DIR1,DIR2,DIR3 ... [--pretrain PRETRAIN/best.pt]
      [--into FILE.md]

With --into it replaces the block `<!-- pretrained-start-SPLIT:begin/end -->` of FILE.md.
"""
import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_block import write_or_print  # noqa: E402

COLUMNS = [
    ("teacher r@1", lambda m, f, s: m["teacher"]["recall"]["1"]),
    ("student r@1", lambda m, f, s: m["stun"]["recall"]["1"]),
    ("sigma^2 spread (val)", lambda m, f, s: s["metrics"]["val_uncertainty_spread"]),
    ("STUN AUC-PR", lambda m, f, s: m["stun"]["decision"]["auc_pr"]),
    ("STUN AUROC", lambda m, f, s: m["stun"]["decision"]["auroc"]),
    ("L2 AUC-PR", lambda m, f, s: m["teacher:l2"]["decision"]["auc_pr"]),
    ("L2 AUROC", lambda m, f, s: m["teacher:l2"]["decision"]["auroc"]),
    ("SUE AUC-PR", lambda m, f, s: m["teacher:sue"]["decision"]["auc_pr"]),
    ("STUN ECE r@1", lambda m, f, s: m["stun"]["ece"]["recall@1"]),
    ("STUN cleaning +", lambda m, f, s: m["stun"]["cleaning"]["improvement"]),
    ("residual AUC-PR", lambda m, f, s: f),
]


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def residual_auc_pr(path):
    """The AUC-PR of u = ||mu_S - mu_T|| from free_score_comparison's table."""
    with open(path, encoding="utf-8") as f:
        for line in f:
            if "mu_teacher" in line:
                return float(line.split()[-5])
    raise SystemExit(f"{path}: no residual row (run it with --residual stun=teacher)")


def mean_sd(xs):
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return m, sd


def fmt(m, sd):
    digits = 5 if abs(m) < 0.01 else 3
    return f"{m:.{digits}f} ± {sd:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--split", default="test", help="val or test (default: %(default)s)")
    ap.add_argument("rows", nargs="+", help="LABEL=DIR1,DIR2,...")
    ap.add_argument("--into", help="Markdown file whose pretrained-start block gets the table")
    ap.add_argument("--pretrain", help="the pretrained net's best.pt: its own record is added")
    a = ap.parse_args()
    lines = ["| start | seeds | " + " | ".join(c for c, _ in COLUMNS) + " |",
             "|---|---|" + "---|" * len(COLUMNS)]
    for spec in a.rows:
        label, dirs = spec.rsplit("=", 1)
        values = {c: [] for c, _ in COLUMNS}
        dirs = dirs.split(",")
        for d in dirs:
            m = read_json(os.path.join(d, f"{a.split}.json"))["methods"]
            f = residual_auc_pr(os.path.join(d, f"{a.split}.free.txt"))
            s = read_json(os.path.join(d, "student", "best.pt.json"))
            for c, get in COLUMNS:
                values[c].append(get(m, f, s))
        lines.append(f"| {label} | {len(dirs)} | " +
                     " | ".join(fmt(*mean_sd(values[c])) for c, _ in COLUMNS) + " |")
    if a.pretrain:
        side = read_json(a.pretrain + ".json")
        lines += ["", f"The pretrained net: validation recall@1 {side['best_recall@1']:.3f} on its "
                  f"corpus's validation split, kept epoch {side['best_epoch'] + 1}."]
    write_or_print(a.into, f"pretrained-start-{a.split}", lines)


if __name__ == "__main__":
    sys.exit(main())
