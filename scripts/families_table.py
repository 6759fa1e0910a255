#!/usr/bin/python3
"""Every family of match confidence side by side, from the runs' own output.

  scripts/families_table.py --out docs/results/families [--into docs/results/README.md] SEED_DIR ...

Each SEED_DIR holds `metrics.json` (`stun eval run.h5 --json`) and
`decisions.json` (`stun decide run.h5 --json`, alpha 0.1) of one seed's run
of `stun experiment table1` after `stun verify run.h5 --method triplet`.
Writes OUT.md and OUT.csv: per method (learned, training-free, geometric,
re-ranked) the mean and sample standard deviation over the seeds of the
top-1 AUC-PR and AUROC, the cleaning gain, ECE r@1, R@100%P, recall@1, and
the two accept rules' power and realized FDR, then SUE's published St Lucia
row (labelled as published: Zaffar et al., CVPR 2024, the SUE repository's
README, AUC-PR with STUN's descriptors). With --into (old name --readme) it
also replaces the generated block `<!-- families:begin/end -->` of that
Markdown page: the results page, docs/results/README.md. Nothing in the
tables is typed.
"""

import argparse
import csv
import json
import math
import os
import sys

# The rows, in order: (family, method key in the run, label).
ROWS = [
    ("learned", "stun", "STUN sigma^2"),
    ("learned", "mc_dropout", "MC Dropout"),
    ("learned", "pfe", "PFE w/o MLS"),
    ("learned", "pfe_mls", "PFE w/ MLS"),
    ("learned", "btl", "BTL"),
    ("training-free", "triplet:l2", "L2 (top-1 distance)"),
    ("training-free", "triplet:pa", "PA (d1/d2)"),
    ("training-free", "triplet:sue", "SUE"),
    ("geometric", "triplet:inliers", "inliers of the top-1"),
    ("re-ranked", "triplet:rerank", "top-10 re-ranked by inliers"),
]

# SUE's table on St Lucia with STUN's descriptors: AUC-PR only.
PUBLISHED = [
    ("STUN sigma^2", 0.663),
    ("BTL", 0.342),
    ("PA (d1/d2)", 0.774),
    ("L2 (top-1 distance)", 0.797),
    ("SUE", 0.885),
    ("SIFT-RANSAC inliers", 0.931),
    ("SuperPoint-RANSAC inliers", 0.974),
]

COLUMNS = [
    ("AUC-PR", lambda m, d: m["decision"]["auc_pr"]),
    ("AUROC", lambda m, d: m["decision"]["auroc"]),
    ("cleaning +", lambda m, d: m["cleaning"]["improvement"] if "cleaning" in m else None),
    ("ECE r@1", lambda m, d: m["ece"]["recall@1"] if "ece" in m else None),
    ("R@100%P", lambda m, d: m["decision"]["recall_at_100p"]),
    ("r@1", lambda m, d: m["recall"]["1"]),
    ("conformal power", lambda m, d: d["conformal"]["power"]),
    ("conformal FDR", lambda m, d: d["conformal"]["realized_fdr"]),
    ("fixed power", lambda m, d: d["fixed_threshold"]["power"]),
    ("fixed FDR", lambda m, d: d["fixed_threshold"]["realized_fdr"]),
]


def number(v):
    return v if isinstance(v, (int, float)) and v is not None and math.isfinite(v) else None


def mean_sd(values):
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return m, sd


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="output path without extension")
    ap.add_argument("--into", "--readme", dest="into",
                    help="also replace the block 'families' of this Markdown page "
                         "(the results page: docs/results/README.md)")
    ap.add_argument("seeds", nargs="+", help="one folder per seed")
    a = ap.parse_args()
    per_seed = []
    for d in a.seeds:
        with open(os.path.join(d, "metrics.json")) as f:
            metrics = json.load(f)["methods"]
        with open(os.path.join(d, "decisions.json")) as f:
            decisions = json.load(f)
        per_seed.append((metrics, decisions))
    # The verification's settings, from the first seed's run file.
    setting = ""
    try:
        import h5py
        with h5py.File(os.path.join(a.seeds[0], "run.h5"), "r") as f:
            g = f["verification/triplet"]
            model = "homography" if "homography" in g.attrs["matching"] else "fundamental matrix"
            setting = f" ({g.attrs['features']}; {model}, USAC MAGSAC++)"
    except (ImportError, OSError, KeyError):
        pass
    alpha = per_seed[0][1]["alpha"]
    split = per_seed[0][1].get("calibration", "")
    table = []
    for family, key, label in ROWS:
        if key == "triplet:inliers":
            label += setting
        cells = []
        for name, get in COLUMNS:
            vals = []
            for metrics, decisions in per_seed:
                if key not in metrics:
                    sys.exit(f"{key}: not in a run's metrics (verify the triplet teacher first)")
                vals.append(number(get(metrics[key], decisions["methods"][key])))
            cells.append(mean_sd(vals))
        table.append((family, label, key, cells))

    with open(a.out + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["family", "method", "key", "seeds"] +
                   [c for name, _ in COLUMNS for c in (name, name + " sd")])
        for family, label, key, cells in table:
            row = [family, label, key, len(per_seed)]
            for m, sd in cells:
                row += ["" if m is None else f"{m:.9g}", "" if sd is None else f"{sd:.9g}"]
            w.writerow(row)

    def cell(m, sd):
        if m is None:
            return "-"
        return f"{m:.3f}" if len(per_seed) == 1 else f"{m:.3f} ± {sd:.3f}"

    lines = [
        "| family | method | " + " | ".join(n for n, _ in COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS),
    ]
    for family, label, key, cells in table:
        lines.append(f"| {family} | {label} | " + " | ".join(cell(*c) for c in cells) + " |")
    lines.append("| **published** (SUE's README, St Lucia, STUN's descriptors) | | "
                 "AUC-PR only | | | | | | | | | |")
    for label, auc in PUBLISHED:
        lines.append(f"| published | {label} | {auc:.3f} |" + " - |" * (len(COLUMNS) - 1))
    with open(a.out + ".md", "w") as f:
        f.write(f"<!-- written by scripts/families_table.py from {len(per_seed)} seed(s); "
                f"accept rules at alpha {alpha:g}, calibration: {split} -->\n")
        f.write("\n".join(lines) + "\n")
    if a.into:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        from readme_block import replace_block
        replace_block(a.into, "families", "\n".join(lines))
    print(f"{a.out}.md, {a.out}.csv: {len(table)} methods, {len(per_seed)} seeds")


if __name__ == "__main__":
    main()
