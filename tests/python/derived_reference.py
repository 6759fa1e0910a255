#!/usr/bin/env python3
"""Independent check of the derived uncertainties and the decision metrics.

Not part of the product: the test suite runs it (ctest app/derived_reference)
with Debian's python3-numpy. It writes a random run as .npy files, runs

  stun eval --db-mu --q-mu --q-sigma-sq --db-utm --q-utm --derived all
            --derived-from external --json

and recomputes, in numpy, from the definitions of docs/metrics.md
("Derived uncertainties", "Top-1 decision metrics", "Query cleaning")
and nothing of the C++ code:
  - the exact top-10 by squared L2, positives within 10 m, top-1 correctness;
  - L2 = d1, PA = d1/d2, SUE over the top 10 with weights exp(-350 d_i)
    (d unsquared), the signed cap min(500, offset);
  - AUC-PR as scikit-learn's auc(recall, precision) on its
    precision_recall_curve: one point per distinct u plus (0, 1);
  - R@100%P and EP on the ranking by ascending u, ties by query index;
  - the query-cleaning gain (recall@1 after dropping the 90% most uncertain).
Each number must match the metrics JSON to 1e-9. Exit 0 on success.

  derived_reference.py STUN_BINARY [--seed 5]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np


def knn(db, q, k):
    """Exact top-k by squared L2 in float64, ties to the lower index."""
    d2 = ((q[:, None, :].astype(np.float64) - db[None, :, :].astype(np.float64)) ** 2).sum(-1)
    order = np.argsort(d2, axis=1, kind="stable")[:, :k]
    return order, np.take_along_axis(d2, order, axis=1).astype(np.float32)


def l2_score(dists):
    return np.sqrt(np.maximum(dists[:, 0].astype(np.float64), 0))


def pa_score(dists):
    d = np.sqrt(np.maximum(dists[:, :2].astype(np.float64), 0))
    out = np.ones(len(d))
    nz = d[:, 1] > 0
    out[nz] = d[nz, 0] / d[nz, 1]
    return out


def sue_score(preds, dists, utm_db, k=10, slope=350.0, cap=500.0):
    out = np.zeros(len(preds))
    for i in range(len(preds)):
        d = np.sqrt(np.maximum(dists[i, :k].astype(np.float64), 0))
        w = np.exp(-slope * d)
        assert w.sum() > 0, "weights underflow: choose closer matches"
        w = w / w.sum()
        pos = utm_db[preds[i, :k]]
        m = (w[:, None] * pos).sum(0)
        off = np.minimum(cap, pos - m)
        out[i] = ((w * off[:, 0] ** 2).sum() + (w * off[:, 1] ** 2).sum()) / 2
    return out


def decision(u, correct):
    """AUC-PR (sklearn's construction), R@100%P, EP over the given queries."""
    n_pos = int(correct.sum())
    if n_pos == 0:
        return 0.0, 0.0, 0.0
    values = np.unique(u)  # ascending distinct thresholds
    rec, prec = [0.0], [1.0]
    for t in values:
        acc = u <= t
        tp = int((correct & acc).sum())
        rec.append(tp / n_pos)
        prec.append(tp / int(acc.sum()))
    auc = float(np.trapz(prec, rec))
    order = np.lexsort((np.arange(len(u)), u))  # by u, then by index
    lead = 0
    while lead < len(order) and correct[order[lead]]:
        lead += 1
    r100 = lead / n_pos
    p0 = 1.0 if lead > 0 else 0.0
    return auc, r100, (p0 + r100) / 2


def auroc(u, correct):
    """The share of correct-wrong pairs whose correct query is more certain, ties half."""
    uc, uw = u[correct], u[~correct]
    if len(uc) == 0 or len(uw) == 0:
        return float("nan")
    less = (uc[:, None] < uw[None, :]).sum()
    ties = (uc[:, None] == uw[None, :]).sum()
    return float((less + 0.5 * ties) / (len(uc) * len(uw)))


def cleaning_gain(u, correct):
    n = len(u)
    order = np.lexsort((np.arange(n), -u))  # most uncertain first, ties by index
    first = correct.mean()
    keep = order[9 * n // 10:]  # floor(0.9 N)
    return float(correct[keep].mean() - first)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("stun")
    ap.add_argument("--seed", type=int, default=5)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    n_db, n_q, dim = 500, 240, 24
    # Places on a 25 x 20 grid 8 m apart; each query near a random place.
    grid = np.stack(np.meshgrid(np.arange(25) * 8.0, np.arange(20) * 8.0), -1).reshape(-1, 2)
    utm_db = grid[:n_db] + rng.normal(0, 1.0, (n_db, 2)) + [585000.0, 4477000.0]
    home = rng.integers(0, n_db, n_q)
    utm_q = utm_db[home] + rng.normal(0, 4.0, (n_q, 2))
    # Descriptors: a smooth function of position plus noise, so neighbours
    # look alike and SUE's spread carries information.
    freq = rng.normal(0, 0.02, (2, dim))
    phase = rng.uniform(0, 2 * np.pi, dim)
    def embed(p, noise):
        x = np.sin((p - [585000.0, 4477000.0]) @ freq + phase) + rng.normal(0, noise, (len(p), dim))
        return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)
    db_mu = embed(utm_db, 0.15)
    q_noise = rng.uniform(0.05, 0.6, n_q)
    q_mu = np.concatenate([embed(utm_q[i:i + 1], q_noise[i]) for i in range(n_q)])
    q_sigma = (q_noise[:, None] * rng.uniform(0.8, 1.2, (n_q, 4))).astype(np.float32)
    q_sigma[:5] = q_sigma[0]  # ties in the learned uncertainty
    db_sigma = np.ones((n_db, 4), np.float32)

    with tempfile.TemporaryDirectory() as tmp:
        files = {}
        for name, arr in [("db_mu", db_mu), ("q_mu", q_mu), ("q_sigma", q_sigma),
                          ("db_sigma", db_sigma), ("db_utm", utm_db), ("q_utm", utm_q)]:
            files[name] = os.path.join(tmp, name + ".npy")
            np.save(files[name], arr)
        out = os.path.join(tmp, "metrics.json")
        cmd = [a.stun, "eval", "--db-mu", files["db_mu"], "--q-mu", files["q_mu"],
               "--q-sigma-sq", files["q_sigma"], "--db-sigma-sq", files["db_sigma"],
               "--db-utm", files["db_utm"], "--q-utm", files["q_utm"], "--derived", "all",
               "--derived-from", "external", "--json", out]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            print(p.stdout, p.stderr, file=sys.stderr)
            return 1
        with open(out) as f:
            got = json.load(f)["methods"]

    preds, dists = knn(db_mu, q_mu, 10)
    d_pos = np.sqrt(((utm_q[:, None, :] - utm_db[None, :, :]) ** 2).sum(-1)) <= 10.0
    evaluated = d_pos.any(1)
    correct = d_pos[np.arange(n_q), preds[:, 0]]
    scores = {
        "external": q_sigma.astype(np.float64).mean(1),
        "external:l2": l2_score(dists),
        "external:pa": pa_score(dists),
        "external:sue": sue_score(preds, dists, utm_db),
    }
    failures = 0
    for name, u in scores.items():
        ue, ce = u[evaluated], correct[evaluated]
        auc, r100, ep = decision(ue, ce)
        want = {"auc_pr": auc, "recall_at_100p": r100, "ep": ep, "auroc": auroc(ue, ce),
                "cleaning": cleaning_gain(ue, ce)}
        if name not in got:
            print(f"{name}: missing from the metrics JSON", file=sys.stderr)
            failures += 1
            continue
        m = got[name]
        have = {"auc_pr": m["decision"]["auc_pr"], "recall_at_100p": m["decision"]["recall_at_100p"],
                "ep": m["decision"]["ep"], "auroc": m["decision"]["auroc"],
                "cleaning": m["cleaning"]["improvement"]}
        for key in want:
            ok = abs(want[key] - have[key]) <= 1e-9
            print(f"{name:14s} {key:15s} reference {want[key]:.12f} stun {have[key]:.12f}"
                  f" {'ok' if ok else 'MISMATCH'}")
            failures += 0 if ok else 1
        if name != "external" and m.get("derived_from") != "external":
            print(f"{name}: derived_from is {m.get('derived_from')!r}", file=sys.stderr)
            failures += 1
    r1 = float(correct[evaluated].mean())
    if abs(got["external"]["recall"]["1"] - r1) > 1e-12:
        print(f"recall@1 {got['external']['recall']['1']} != {r1}", file=sys.stderr)
        failures += 1
    # The random run must exercise the metrics: neither all right nor all wrong.
    if not (0.2 < r1 < 0.95):
        print(f"degenerate random run: recall@1 {r1}", file=sys.stderr)
        failures += 1
    print(f"{int(evaluated.sum())} evaluated queries, recall@1 {r1:.3f}, {failures} mismatches")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
