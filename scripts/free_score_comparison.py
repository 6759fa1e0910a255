#!/usr/bin/python3
"""Is a learned uncertainty more informative than the top-1 distance?

Reads a STUN Studio run file (docs/formats.md) and prints, per
method, two measures of how well a per-query uncertainty u separates the
queries whose top-1 match is correct from those whose is not:

  AUC-PR     area under the precision-recall curve of the decision "accept
             the top-1 match when u <= t", over all thresholds t, with the
             trapezoidal rule over recall (scikit-learn's
             auc(recall, precision) on precision_recall_curve), as
             docs/metrics.md defines it under "Top-1 decision metrics";
  cleaning   recall@1 of the 10% most certain queries minus recall@1 of all
             (the query-cleaning curve at the removed fraction 0.9).

For every method with a variance, u is the mean over dimensions of the
query's sigma^2; for every method, also u = d1, its unsquared top-1 L2
distance (the free score). The base rate (overall recall@1) is what a random
order gives for AUC-PR.

With --residual STUDENT=TEACHER (both methods of the run file) it also scores
u = ||mu_S - mu_T||, the student's distance to its teacher on each query:
the quantity the released student loss trains sigma^2 to follow. If that
residual itself does not separate correct from wrong matches, no variance
head trained on it can.

  scripts/free_score_comparison.py RUN.h5 [--residual stun=teacher] [--markdown]

Needs python3-numpy and python3-h5py (scripts/setup.sh --test installs both).
"""
import argparse
import sys

import h5py
import numpy as np


def correct_top1(f, preds):
    offsets = f["dataset/positives/offsets"][()]
    indices = f["dataset/positives/indices"][()]
    top1 = preds[:, 0]
    out = np.zeros(len(top1), dtype=bool)
    for q, p in enumerate(top1):
        out[q] = p in indices[offsets[q]:offsets[q + 1]]
    has_pos = offsets[1:] > offsets[:-1]
    return out, has_pos


def auc_pr(u, correct):
    """Trapezoidal area under precision(recall), thresholds at every distinct
    u, most certain first; the curve starts at recall 0 with precision 1, as
    scikit-learn's precision_recall_curve does."""
    order = np.lexsort((np.arange(len(u)), u))  # ascending u, ties by index
    u_s, c_s = u[order], correct[order]
    tp = np.cumsum(c_s)
    fp = np.cumsum(~c_s)
    last = np.r_[np.nonzero(np.diff(u_s))[0], len(u_s) - 1]  # end of each distinct u
    tp, fp = tp[last], fp[last]
    positives = c_s.sum()
    if positives == 0:
        return float("nan")
    recall = np.r_[0.0, tp / positives]
    precision = np.r_[1.0, tp / (tp + fp)]
    return float(np.sum(np.diff(recall) * (precision[1:] + precision[:-1]) / 2))


def cleaning_gain(u, correct, removed=0.9):
    order = np.lexsort((np.arange(len(u)), -u))  # most uncertain first
    keep = order[int(np.floor(removed * len(u))):]
    return float(correct[keep].mean() - correct.mean())


def score_run(path, residual=()):
    """Rows (method, uncertainty, base rate, AUC-PR, cleaning gain, u min, u max)
    of every method of a run file, and of each STUDENT=TEACHER residual."""
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        sys.exit(f"{path}: cannot open as HDF5: {e}")
    rows = []
    with f:
        for name in f["methods"]:
            g = f["methods"][name]
            preds, dists = g["preds"][()], g["dists"][()]
            correct, has_pos = correct_top1(f, preds)
            # Queries without a positive are culled, as everywhere else.
            correct = correct[has_pos]
            kind = g.attrs.get("kind", b"")
            kind = kind.decode() if isinstance(kind, bytes) else str(kind)
            base = correct.mean()
            if kind != "pfe_mls":
                d1 = np.sqrt(np.maximum(dists[has_pos, 0].astype(np.float64), 0))
                rows.append((name, "top-1 distance d1", base, auc_pr(d1, correct),
                             cleaning_gain(d1, correct), d1.min(), d1.max()))
            if "q_sigma_sq" in g:
                u = g["q_sigma_sq"][()].astype(np.float64).mean(axis=1)[has_pos]
                rows.append((name, "sigma^2", base, auc_pr(u, correct),
                             cleaning_gain(u, correct), u.min(), u.max()))
        for pair in residual:
            student, _, teacher = pair.partition("=")
            if student not in f["methods"] or teacher not in f["methods"]:
                sys.exit(f"{path}: --residual {pair}: no such methods")
            g = f["methods"][student]
            correct, has_pos = correct_top1(f, g["preds"][()])
            correct = correct[has_pos]
            diff = g["q_mu"][()].astype(np.float64) - f["methods"][teacher]["q_mu"][()]
            r = np.linalg.norm(diff, axis=1)[has_pos]
            rows.append((student, f"\u2016mu - mu_{teacher}\u2016", correct.mean(),
                         auc_pr(r, correct), cleaning_gain(r, correct), r.min(), r.max()))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table")
    ap.add_argument("--residual", action="append", default=[], metavar="STUDENT=TEACHER",
                    help="also score ||mu_S - mu_T|| of these two methods (repeatable)")
    a = ap.parse_args()
    rows = score_run(a.run, a.residual)
    if a.markdown:
        print("| method | uncertainty | recall@1 (base rate) | AUC-PR | cleaning + | u range |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r[0]} | {r[1]} | {r[2]:.3f} | {r[3]:.3f} | {r[4]:+.3f} | {r[5]:.6g} - {r[6]:.6g} |")
    else:
        print(f"{'method':<22} {'uncertainty':<18} {'recall@1':>9} {'AUC-PR':>7} {'cleaning+':>10}  u range")
        for r in rows:
            print(f"{r[0]:<22} {r[1]:<18} {r[2]:>9.3f} {r[3]:>7.3f} {r[4]:>+10.3f}  {r[5]:.6g} - {r[6]:.6g}")


if __name__ == "__main__":
    main()
