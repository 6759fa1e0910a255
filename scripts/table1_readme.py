#!/usr/bin/python3
"""Table I's published tables, written from one `stun experiment table1` run.

  scripts/table1_readme.py T1_DIR [--into docs/results/README.md] [--docs docs/results]

T1_DIR is the experiment's output folder (its table1.* and nuisance.* over
the seeds, and per seed seed<S>/run.h5 and seed<S>/metrics.json, `stun eval
seed<S>/run.h5 --json seed<S>/metrics.json`). Copies
table1.{md,csv,tex} and nuisance.{md,csv} into the docs folder, seed 1's
report figures of reliability and query cleaning into the images folder,
and replaces these generated blocks of the results page,
docs/results/README.md (--into; --readme is the same option's old name):

  table1-seed1      seed 1's row per method beside the paper's Pittsburgh30k
                    numbers (r@1 / AP / ECE mAP@1 of its Table I);
  table1-seeds      the mean ± sample sd over the seeds of the same columns;
  table1-claims     the orderings the paper's calibration and cleaning claims
                    are read from (ECE r@1 with zoomed and equal-mass bins,
                    the cleaning gain, AUSE), over the five learned
                    uncertainties, with the rank of STUN in each seed;
  table1-teachers   each student's recall@1 minus its own teacher's, per
                    seed (the paper's first claim);
  table1-derived    STUN's sigma^2 beside the triplet teacher's training-free
                    scores (L2, PA, SUE): the mean ± sd over the seeds;
  table1-derived-seeds  the same columns, each method's value per seed;
  nuisance          the Spearman correlations of each uncertainty with the
                    city's per-query ground truth, mean over the seeds;
  free-scores       per method, its sigma^2 against its own top-1 distance
                    (AUC-PR of top-1 correctness and the cleaning gain,
                    scripts/free_score_comparison.py on each seed's run.h5).

Nothing in these tables is typed.
"""
import argparse
import csv
import glob
import json
import math
import os
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from free_score_comparison import score_run  # noqa: E402
from readme_block import replace_block  # noqa: E402

# The paper's Table I on Pittsburgh30k (r@1 / AP / ECE mAP@1), per method.
PAPER = {
    "triplet": "0.548 / - / -",
    "mc_dropout": "0.302 / 0.463 / 0.205",
    "pfe": "0.550 / 0.690 / 0.413",
    "pfe_mls": "0.444 / 0.655 / 0.517",
    "btl": "0.515 / 0.591 / 0.236",
    "stun": "0.613 / 0.739 / 0.171",
    "stun_contrastive": "0.512 / 0.610 / 0.185",
    "stun_quadruplet": "0.625 / 0.740 / 0.114",
}
COLUMNS = [("r@1", "r@1", False), ("AP", "AP", False), ("ECE r@1", "ECE_r@1", False),
           ("ECE AP", "ECE_AP", False), ("equal-mass ECE r@1", "ECE_r@1_equal_mass", False),
           ("cleaning +", "cleaning_gain", True), ("AUSE", "AUSE", False)]
LEARNED = ["mc_dropout", "btl", "pfe", "stun", "pfe_mls"]
NUISANCE = [("mc_dropout", "MC Dropout"), ("pfe", "PFE (both rankings)"), ("btl", "BTL"),
            ("stun", "STUN"), ("stun_contrastive", "STUN (contrastive)"),
            ("stun_quadruplet", "STUN (quadruplet)")]
FREE = [("mc_dropout", "MC Dropout"), ("pfe", "PFE w/o MLS"), ("pfe_mls", "PFE w/ MLS"),
        ("btl", "BTL"), ("stun", "STUN"), ("stun_contrastive", "STUN (contrastive)"),
        ("stun_quadruplet", "STUN (quadruplet)")]


def read_rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        return {r["method"]: r for r in csv.DictReader(f)}


def seed_rows(metrics_json, labels):
    """One seed's metrics.json as rows keyed like table1.csv's columns."""
    with open(metrics_json, encoding="utf-8") as f:
        methods = json.load(f)["methods"]
    rows = {}
    for name, label in labels.items():
        if name not in methods:
            continue
        m = methods[name]
        ece = m.get("ece", {})
        em = m.get("variants", {}).get("equal_mass", {}).get("ece", {})
        clean = m.get("cleaning", {})
        decision = m.get("decision", {})
        rows[name] = {"label": label, "r@1": m["recall"]["1"], "AP": m["ap"],
                      "ECE_r@1": ece.get("recall@1"), "ECE_AP": ece.get("ap"),
                      "ECE_r@1_equal_mass": em.get("recall@1"),
                      "cleaning_gain": clean.get("improvement"), "AUSE": clean.get("ause"),
                      "AUC-PR": decision.get("auc_pr"), "R@100P": decision.get("recall_at_100p"),
                      "EP": decision.get("ep")}
    return rows


def number(s):
    return float(s) if s not in ("", None) else math.nan


# Each student and the teacher it learned from (the paper's first claim).
STUDENTS = [("stun", "triplet", "triplet"), ("stun_contrastive", "teacher_contrastive", "contrastive"),
            ("stun_quadruplet", "teacher_quadruplet", "quadruplet")]

# STUN's sigma^2 against the triplet teacher's training-free scores.
DERIVED_ROWS = [("stun", "STUN sigma^2"), ("triplet:l2", "triplet teacher, L2 (d1)"),
                ("triplet:pa", "triplet teacher, PA (d1/d2)"),
                ("triplet:sue", "triplet teacher, SUE")]
# (header, key, signed, lower is better)
DERIVED_COLUMNS = [("ECE r@1", "ECE_r@1", False, True),
                   ("equal-mass ECE r@1", "ECE_r@1_equal_mass", False, True),
                   ("cleaning +", "cleaning_gain", True, False), ("AUSE", "AUSE", False, True),
                   ("AUC-PR", "AUC-PR", False, False), ("R@100%P", "R@100P", False, False),
                   ("EP", "EP", False, False)]


def cell(row, key, signed, with_sd):
    v = number(row.get(key))
    if math.isnan(v):
        return "-"
    text = f"{v:+.3f}" if signed else f"{v:.3f}"
    if with_sd:
        text += f" ± {number(row.get(key + '_sd')):.3f}"
    return text


def mean_sd(xs):
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return m, sd


def table(rows, with_sd, paper):
    head = "| method | " + " | ".join(c for c, _, _ in COLUMNS)
    head += " | paper r@1 / AP / ECE mAP@1 (Pitts30k) |" if paper else " |"
    lines = [head, "|---|" + "---|" * (len(COLUMNS) + (1 if paper else 0))]
    for name, r in rows.items():
        if ":" in name:
            continue  # the derived rows are in the families table
        line = f"| {r['label']} | " + " | ".join(cell(r, k, s, with_sd) for _, k, s in COLUMNS)
        if paper:
            line += f" | {PAPER.get(name, 'not in the paper' + chr(39) + 's table')}"
        lines.append(line + " |")
    return "\n".join(lines)


def claims(seed_rows, mean_rows):
    """Orderings over the learned uncertainties: the mean, and STUN's rank per seed."""
    lines = []
    for title, key, best_low in [("ECE r@1 (zoomed bins), lowest first", "ECE_r@1", True),
                                 ("ECE r@1 (equal-mass bins), lowest first",
                                  "ECE_r@1_equal_mass", True),
                                 ("cleaning gain after removing 90%, highest first",
                                  "cleaning_gain", False),
                                 ("AUSE, lowest first", "AUSE", True)]:
        order = sorted(LEARNED, key=lambda m: number(mean_rows[m][key]) * (1 if best_low else -1))
        text = ", ".join(f"{mean_rows[m]['label']} {number(mean_rows[m][key]):.3f}" for m in order)
        ranks = []
        for rows in seed_rows:
            o = sorted(LEARNED, key=lambda m: number(rows[m][key]) * (1 if best_low else -1))
            ranks.append(str(o.index("stun") + 1))
        lines.append(f"- {title}: {text}; STUN's rank per seed: {', '.join(ranks)} of "
                     f"{len(LEARNED)}.")
    return "\n".join(lines)


def teachers(per_seed, seeds, mean_rows):
    """Each student's recall@1 minus its own teacher's, per seed, and the means."""
    lines = []
    for student, teacher, loss in STUDENTS:
        if student not in mean_rows or teacher not in mean_rows:
            continue
        diffs = [number(rows[student]["r@1"]) - number(rows[teacher]["r@1"])
                 for rows in per_seed if student in rows and teacher in rows]
        lines.append(f"- {mean_rows[student]['label']} minus its {loss} teacher, r@1 per seed "
                     f"({', '.join(str(s) for s in seeds)}): "
                     f"{', '.join(f'{d:+.3f}' for d in diffs)}; means "
                     f"{number(mean_rows[student]['r@1']):.3f} against "
                     f"{number(mean_rows[teacher]['r@1']):.3f}.")
    return "\n".join(lines)


def derived(mean_rows):
    """STUN's sigma^2 beside the triplet teacher's L2, PA and SUE: the mean ±
    sd over the seeds, the best of each column in bold."""
    rows = [(k, label) for k, label in DERIVED_ROWS if k in mean_rows]
    lines = ["| uncertainty | " + " | ".join(h for h, _, _, _ in DERIVED_COLUMNS) + " |",
             "|---|" + "---|" * len(DERIVED_COLUMNS)]
    best = {}
    for _, key, _, low in DERIVED_COLUMNS:
        values = [(number(mean_rows[k][key]), k) for k, _ in rows
                  if not math.isnan(number(mean_rows[k][key]))]
        if values:
            best[key] = (min(values) if low else max(values))[1]
    for k, label in rows:
        cells = []
        for _, key, signed, _ in DERIVED_COLUMNS:
            text = cell(mean_rows[k], key, signed, True)
            cells.append(f"**{text}**" if best.get(key) == k else text)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def derived_seeds(per_seed, seeds, mean_rows):
    """The same columns per seed, one line per column."""
    rows = [(k, label) for k, label in DERIVED_ROWS if k in mean_rows]
    lines = []
    for header, key, signed, low in DERIVED_COLUMNS:
        parts = []
        for k, label in rows:
            vals = [number(r[k].get(key)) if k in r else math.nan for r in per_seed]
            fmt = "{:+.3f}" if signed else "{:.3f}"
            parts.append(f"{label.replace('triplet teacher, ', '')} "
                         + ", ".join("-" if math.isnan(v) else fmt.format(v) for v in vals))
        lines.append(f"- {header} ({'lower' if low else 'higher'} is better), seeds "
                     f"{', '.join(str(s) for s in seeds)}: " + "; ".join(parts) + ".")
    return "\n".join(lines)


def nuisance(path):
    rows = read_rows(path)
    cols = [("occluded fraction", "spearman_occluded_fraction"),
            ("view openness", "spearman_view_openness"), ("contrast", "spearman_contrast"),
            ("blur sigma (px)", "spearman_blur_sigma_px"), ("haze", "spearman_haze")]
    lines = ["| method | " + " | ".join(c for c, _ in cols) + " |",
             "|---|" + "---|" * len(cols)]
    for m, label in NUISANCE:
        if m in rows:
            lines.append(f"| {label} | " +
                         " | ".join(f"{number(rows[m][k]):+.3f}" for _, k in cols) + " |")
    return "\n".join(lines)


def free_scores(runs):
    per = {}  # (method, uncertainty) -> [(auc, gain)] over the seeds
    for run in runs:
        for name, u, _base, auc, gain, _lo, _hi in score_run(run):
            per.setdefault((name, u), []).append((auc, gain))
    lines = ["| method | by its sigma^2: AUC-PR | cleaning + | by its top-1 distance: AUC-PR "
             "| cleaning + |", "|---|---|---|---|---|"]

    def pair(key):
        if key not in per:
            return " | "
        a, g = mean_sd([x for x, _ in per[key]]), mean_sd([y for _, y in per[key]])
        return f"{a[0]:.3f} ± {a[1]:.3f} | {g[0]:+.3f} ± {g[1]:.3f}"

    for m, label in FREE:
        lines.append(f"| {label} | {pair((m, 'sigma^2'))} | {pair((m, 'top-1 distance d1'))} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("t1", help="the output folder of stun experiment table1")
    ap.add_argument("--into", "--readme", dest="into", default="docs/results/README.md",
                    help="the Markdown page whose generated blocks are replaced "
                         "(default: %(default)s)")
    ap.add_argument("--docs", default="docs/results",
                    help="where table1.* and nuisance.* are copied (default: %(default)s)")
    ap.add_argument("--images", default="docs/images",
                    help="where the report's reliability and cleaning figures of seed 1 go "
                         "(default: %(default)s)")
    a = ap.parse_args()
    seeds = sorted(glob.glob(os.path.join(a.t1, "seed*", "metrics.json")),
                   key=lambda p: int(os.path.basename(os.path.dirname(p))[4:] or 0))
    if not seeds:
        sys.exit(f"{a.t1}: no seed*/metrics.json (run stun eval seed<S>/run.h5 --json first)")
    for f in ["table1.md", "table1.csv", "table1.tex", "nuisance.md", "nuisance.csv"]:
        shutil.copyfile(os.path.join(a.t1, f), os.path.join(a.docs, f))
    for figure, name in [("reliability_recall_1.png", "table1_reliability.png"),
                         ("query_cleaning.png", "table1_cleaning.png")]:
        shutil.copyfile(os.path.join(a.t1, "report", "figures", figure),
                        os.path.join(a.images, name))
    mean_rows = read_rows(os.path.join(a.t1, "table1.csv"))
    labels = {name: r["label"] for name, r in mean_rows.items()}
    per_seed = [seed_rows(p, labels) for p in seeds]
    seed_numbers = [int(os.path.basename(os.path.dirname(p))[4:] or 0) for p in seeds]
    replace_block(a.into, "table1-seed1",
                  table(seed_rows(os.path.join(a.t1, "seed1", "metrics.json"), labels), False,
                        True))
    replace_block(a.into, "table1-seeds", table(mean_rows, True, False))
    replace_block(a.into, "table1-claims", claims(per_seed, mean_rows))
    replace_block(a.into, "table1-teachers", teachers(per_seed, seed_numbers, mean_rows))
    replace_block(a.into, "table1-derived", derived(mean_rows))
    replace_block(a.into, "table1-derived-seeds", derived_seeds(per_seed, seed_numbers, mean_rows))
    replace_block(a.into, "nuisance", nuisance(os.path.join(a.t1, "nuisance.csv")))
    runs = [os.path.join(os.path.dirname(p), "run.h5") for p in seeds]
    replace_block(a.into, "free-scores", free_scores(runs))
    print(f"table1_readme: {len(seeds)} seeds from {a.t1} -> {a.into}, {a.docs}")


if __name__ == "__main__":
    main()
