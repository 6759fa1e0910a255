#!/usr/bin/python3
"""BTL's start and learning rate, measured on the validation split.

Each run folder is one `stun train-baseline --method btl --teacher
TEACHER/best.pt --out DIR [--set learning_rate=...]`, with DIR/val.json from
`stun eval` of the validation split embedded with DIR/best.pt as `btl`
(docs/results/btl.md gives the commands). Prints a Markdown table: per run
its label, the learning rate it started at, the validation recall@1 of every
epoch, the kept epoch, and the kept model's validation recall@1, AUC-PR of
top-1 correctness (base rate: its recall@1) and ECE_r@1, beside the
teacher's validation recall@1 from its sidecar.

  scripts/btl_start.py --teacher TEACHER/best.pt LABEL=DIR ... [--into FILE.md]

With --into it replaces the block `<!-- btl-start:begin/end -->` of FILE.md.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_block import write_or_print  # noqa: E402


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--teacher", required=True, help="the teacher's best.pt (its sidecar is read)")
    ap.add_argument("runs", nargs="+", help="LABEL=DIR")
    ap.add_argument("--into", help="Markdown file whose btl-start block gets the table")
    a = ap.parse_args()
    teacher = read_json(a.teacher + ".json")
    lines = [
        f"Teacher (triplet, kept epoch {teacher['best_epoch'] + 1}): validation recall@1 "
        f"{teacher['best_recall@1']:.3f}.",
        "",
        "| BTL | start lr | validation recall@1 per epoch | kept epoch | r@1 | AUC-PR | ECE r@1 |",
        "|---|---|---|---|---|---|---|",
    ]
    for spec in a.runs:
        label, d = spec.rsplit("=", 1)
        last = read_json(os.path.join(d, "last.pt.json"))
        best = read_json(os.path.join(d, "best.pt.json"))
        m = read_json(os.path.join(d, "val.json"))["methods"]["btl"]
        rec = last["curves"]["recall@1"]
        lr0 = last["curves"]["learning_rate"][0]
        lines.append(f"| {label} | {lr0:.3g} | {', '.join(f'{x:.3f}' for x in rec)} | "
                     f"{best['epoch'] + 1} | {m['recall']['1']:.3f} | "
                     f"{m['decision']['auc_pr']:.3f} | {m['ece']['recall@1']:.3f} |")
    write_or_print(a.into, "btl-start", lines)


if __name__ == "__main__":
    sys.exit(main())
