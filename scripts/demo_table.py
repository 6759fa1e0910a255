#!/usr/bin/python3
"""The demo's result table, from the run's own files.

  scripts/demo_table.py DEMO_DIR [--into README.md docs/commands/demo.md] [--block NAME]

DEMO_DIR is a folder `stun demo --out DEMO_DIR` finished in: it reads
`metrics.json` (every method's metrics on the test split) and `demo.json`
(the seed, preset, threads, machine, date and the time of every stage).
Writes the table (raw pixels, the teacher and its free top-1 distance, the
STUN student: recall@1, ECE_r@1, the cleaning gain at 90% removed and the
AUC-PR of top-1 correctness) and its caption, and with --into replaces the
generated block `<!-- demo-table:begin/end -->` (or --block NAME) of each
page named; without it, prints them. Nothing in the table is typed.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_block import write_or_print  # noqa: E402


def minutes(seconds):
    s = int(round(seconds))
    return f"{s // 60}:{s % 60:02d}"


def table(metrics, demo):
    methods = metrics["methods"]
    teacher, stun = methods["teacher"], methods["stun"]
    distance = methods.get("teacher:l2")
    n = metrics["dataset"]["num_evaluated"]
    r_t, r_s = teacher["recall"]["1"], stun["recall"]["1"]
    pixels = demo["pixel_recall@1"]
    base = stun["decision"]["num_correct"] / n
    lines = [
        "| | test recall@1 | ECE_r@1 | cleaning + (90% removed) | AUC-PR of top-1 correctness |",
        "|---|---|---|---|---|",
    ]
    if pixels is not None and pixels >= 0:
        lines.append(f"| raw pixels (grey 16x16, L2) | {pixels:.3f} | | | |")
    gain = f" ({r_t - pixels:+.3f} over pixels)" if pixels is not None and pixels >= 0 else ""
    clean_t = auc_t = ""
    if distance:
        clean_t = f"{distance['cleaning']['improvement']:+.3f} by its top-1 distance"
        auc_t = f"{distance['decision']['auc_pr']:.3f} by its top-1 distance"
    lines.append(f"| teacher | {r_t:.3f}{gain} | | {clean_t} | {auc_t} |")
    rerank = methods.get("teacher:rerank")
    if rerank:
        lines.append(f"| teacher, top-10 re-ranked by inliers | {rerank['recall']['1']:.3f} "
                     f"({rerank['recall']['1'] - r_t:+.3f}) | | | |")
    lines.append(
        f"| STUN student | {r_s:.3f} ({r_s - r_t:+.3f} against the teacher) | "
        f"{stun['ece']['recall@1']:.3f} | {stun['cleaning']['improvement']:+.3f} by sigma^2 | "
        f"{stun['decision']['auc_pr']:.3f} by sigma^2 (base rate {base:.3f}) |")
    kept = demo.get("student_kept_epoch")
    kept = f"; the student's kept epoch {kept}" if kept else ""
    stages = "; ".join(f"{k} {minutes(v)}" for k, v in demo["stage_seconds"].items())
    options = f"--preset {demo['preset']}" + "".join(f" --set {o}" for o in demo["overrides"])
    caption = (
        f"`stun demo {options} --seed {demo['seed']}` (city preset {demo['city_preset']}), "
        f"{metrics['dataset']['num_evaluated']} test queries{kept}; finished {demo['finished']} with "
        f"STUN Studio {demo['stun_version']} on {demo['machine']}, {demo['threads']} threads"
        f"{', BLAS ' + demo['blas'] if demo.get('blas') else ''}: "
        f"{minutes(demo['total_seconds'])} in all ({stages}). "
        f"Written by `scripts/demo_table.py` from the run's `metrics.json` and `demo.json`.")
    return lines + ["", caption]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("demo_dir")
    p.add_argument("--into", nargs="+", default=[], metavar="PAGE",
                   help="Markdown pages whose demo-table block to replace")
    p.add_argument("--block", default="demo-table", help="the generated block's name")
    a = p.parse_args()
    paths = {name: os.path.join(a.demo_dir, name) for name in ("metrics.json", "demo.json")}
    for name, path in paths.items():
        if not os.path.isfile(path):
            sys.exit(f"demo_table: {path}: missing; run `stun demo --out {a.demo_dir}` to the end")
    with open(paths["metrics.json"]) as f:
        metrics = json.load(f)
    with open(paths["demo.json"]) as f:
        demo = json.load(f)
    # The student's kept epoch (1-based), from its stage record.
    done = os.path.join(a.demo_dir, "student", "done.json")
    if os.path.isfile(done):
        with open(done) as f:
            best = json.load(f).get("best_epoch")
        if best is not None:
            demo["student_kept_epoch"] = int(best) + 1
    lines = table(metrics, demo)
    for page in a.into or [None]:
        write_or_print(page, a.block, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
