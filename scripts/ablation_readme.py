#!/usr/bin/python3
"""The student ablation's published tables, written from one `stun experiment
ablation` run.

  scripts/ablation_readme.py ABL_DIR [--into docs/results/README.md] [--docs docs/results]

ABL_DIR is the experiment's output folder: its ablation.{md,csv,tex} over the
seeds, and per seed seed<S>/ablation.h5, the run file holding the triplet
teacher and every student variant (`stun experiment ablation --data city
--out ABL_DIR --seeds 1,2,3`). Copies ablation.{md,csv,tex} into the docs
folder and replaces these generated blocks of the results page,
docs/results/README.md (--into):

  ablation              the experiment's own table over the seeds
                        (ablation.md as the engine wrote it: the mean ±
                        sample sd, the best of each column in bold, its
                        footnote);
  ablation-free-scores  the same runs ranked by certainty: the triplet
                        teacher by its top-1 distance, every student by its
                        sigma^2 (AUC-PR of top-1 correctness and the
                        cleaning gain, scripts/free_score_comparison.py on
                        each seed's ablation.h5; mean ± sample sd), and how
                        far that cleaning gain lies from the engine's.

Nothing in these tables is typed. Needs python3-numpy and python3-h5py.
"""
import argparse
import csv
import glob
import math
import os
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_block import replace_block  # noqa: E402

# The experiment's methods in its order (core/jobs/experiment.cpp,
# experiment_methods("ablation")).
METHODS = ["triplet", "stun", "stun_last", "stun_trained_init", "stun_trained_init_last",
           "stun_nll", "stun_nll_last"]


def seed_number(path):
    """S of ABL_DIR/seed<S>/ablation.h5."""
    name = os.path.basename(os.path.dirname(path))
    return int(name[4:]) if name[4:].isdigit() else 0


def mean_sd(xs):
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return m, sd


def engine_table(path):
    """ablation.md without trailing blank lines."""
    with open(path, encoding="utf-8") as f:
        return f.read().strip("\n")


def free_scores(runs, csv_path):
    """Per method of the ablation: the score a method without a variance ranks
    by (its top-1 distance) or its sigma^2, over the seeds' run files."""
    from free_score_comparison import score_run  # numpy and h5py only when needed

    per = {}  # (method, uncertainty) -> [(auc, gain)] over the seeds
    for run in runs:
        for name, u, _base, auc, gain, _lo, _hi in score_run(run):
            per.setdefault((name, u), []).append((auc, gain))
    names = [m for m in METHODS if any(k[0] == m for k in per)]
    names += sorted({k[0] for k in per} - set(names))
    lines = ["| method | uncertainty | AUC-PR | cleaning + |", "|---|---|---|---|"]
    gains = {}
    for m in names:
        key = (m, "sigma^2") if (m, "sigma^2") in per else (m, "top-1 distance d1")
        if key not in per:
            continue
        auc = mean_sd([a for a, _ in per[key]])
        gain = mean_sd([g for _, g in per[key]])
        if key[1] == "sigma^2":
            gains[m] = gain[0]
        label = "sigma^2" if key[1] == "sigma^2" else "top-1 distance"
        lines.append(f"| {m} | {label} | {auc[0]:.3f} ± {auc[1]:.3f} | "
                     f"{gain[0]:+.3f} ± {gain[1]:.3f} |")
    # The engine's cleaning gain (ablation.csv) against this one's.
    with open(csv_path, newline="", encoding="utf-8") as f:
        engine = {r["method"]: r for r in csv.DictReader(f)}
    diffs = [abs(g - float(engine[m]["cleaning_gain"])) for m, g in gains.items()
             if m in engine and engine[m].get("cleaning_gain") not in ("", None)]
    lines.append("")
    lines.append(f"{len(runs)} seed{'s' if len(runs) != 1 else ''} (mean ± sample standard "
                 "deviation); the cleaning gain by sigma^2 computed here differs from the "
                 f"engine's (the table above) by at most {max(diffs, default=0.0):.4f}.")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("abl", help="the output folder of stun experiment ablation")
    ap.add_argument("--into", default="docs/results/README.md",
                    help="the Markdown page whose generated blocks are replaced "
                         "(default: %(default)s)")
    ap.add_argument("--docs", default="docs/results",
                    help="where ablation.{md,csv,tex} are copied (default: %(default)s)")
    a = ap.parse_args()
    runs = sorted(glob.glob(os.path.join(a.abl, "seed*", "ablation.h5")), key=seed_number)
    if not runs:
        sys.exit(f"{a.abl}: no seed*/ablation.h5 (the output folder of stun experiment ablation)")
    for f in ["ablation.md", "ablation.csv", "ablation.tex"]:
        if not os.path.exists(os.path.join(a.abl, f)):
            sys.exit(f"{a.abl}: no {f} (the experiment did not finish)")
    for f in ["ablation.md", "ablation.csv", "ablation.tex"]:
        shutil.copyfile(os.path.join(a.abl, f), os.path.join(a.docs, f))
    replace_block(a.into, "ablation", engine_table(os.path.join(a.abl, "ablation.md")))
    replace_block(a.into, "ablation-free-scores",
                  free_scores(runs, os.path.join(a.abl, "ablation.csv")))
    print(f"ablation_readme: {len(runs)} seeds from {a.abl} -> {a.into}, {a.docs}")


if __name__ == "__main__":
    main()
