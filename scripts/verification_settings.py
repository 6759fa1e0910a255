#!/usr/bin/python3
"""The geometric verification's settings on the validation split, tabulated
from the runs' own output.

  scripts/verification_settings.py DIR OUT.md [docs/results/README.md]

DIR holds, per setting, `<features>-up<factor>-<model>.json` (`stun eval
RUN --json`) and `.log` (the output of `stun verify RUN --method teacher
--features F --upscale X --model M`) and `.time` (GNU time's "%e s %M KB").
Writes one row per setting: the teacher's top-1 AUC-PR beside the inliers'
AUC-PR and AUROC, recall@1 before and after re-ranking the top-10, and the
job's seconds (features, pairs, wall) and peak memory. The best row by
re-ranked recall@1 is marked; the selection is by this table only. With a
third argument, the Markdown page (the results page, docs/results/README.md)
whose generated block `<!-- verification-settings:begin/end -->` gets the
same table.
"""

import glob
import json
import os
import re
import sys


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    folder, out = sys.argv[1], sys.argv[2]
    rows = []
    for path in sorted(glob.glob(os.path.join(folder, "*-up*-*.json"))):
        stem = path[:-5]
        kind, up, model = re.match(r".*/(\w+)-up([\d.]+)-(\w+)$", stem).groups()
        m = json.load(open(path))["methods"]
        log = open(stem + ".log").read()
        feat = re.search(r"^features: (\d+) images \((\d+) from the cache\) in ([\d.]+) s", log, re.M)
        pairs = re.search(r"^pairs: (\d+) \((\d+) from the cache\) in ([\d.]+) s", log, re.M)
        wall, mem = re.match(r"([\d.]+) s (\d+) KB", open(stem + ".time").read()).groups()
        rows.append({
            "kind": kind, "up": float(up), "model": model,
            "l2": m["teacher"]["decision"]["auc_pr"],
            "inl_auc": m["teacher:inliers"]["decision"]["auc_pr"],
            "inl_roc": m["teacher:inliers"]["decision"]["auroc"],
            "r1": m["teacher"]["recall"]["1"],
            "rr1": m["teacher:rerank"]["recall"]["1"],
            "feat_s": float(feat.group(3)), "cached": int(feat.group(2)) == int(feat.group(1)),
            "pair_s": float(pairs.group(3)), "wall": float(wall), "mb": int(mem) / 1024,
        })
    if not rows:
        sys.exit(f"{folder}: no <features>-up<factor>-<model>.json files")
    best = max(rows, key=lambda r: (r["rr1"], r["inl_auc"]))
    lines = [
        "<!-- written by scripts/verification_settings.py from the validation runs' output -->",
        "| features | upscale | model | teacher AUC-PR (L2) | inliers AUC-PR | inliers AUROC "
        "| r@1 | r@1 re-ranked | features s | pairs s | wall s | peak MB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda r: (r["kind"], r["up"], r["model"])):
        mark = " **(chosen)**" if r is best else ""
        feat = "cached" if r["cached"] else f"{r['feat_s']:.1f}"
        lines.append(
            f"| {r['kind']}{mark} | {r['up']:g} | {r['model']} | {r['l2']:.3f} | {r['inl_auc']:.3f} "
            f"| {r['inl_roc']:.3f} | {r['r1']:.3f} | {r['rr1']:.3f} | {feat} | {r['pair_s']:.1f} "
            f"| {r['wall']:.1f} | {r['mb']:.0f} |")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    if len(sys.argv) == 4:  # the results page's block 'verification-settings' too
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        from readme_block import replace_block
        replace_block(sys.argv[3], "verification-settings", "\n".join(lines[1:]))
    print(f"{out}: {len(rows)} settings; best by re-ranked r@1: {best['kind']} x{best['up']:g} "
          f"{best['model']}")


if __name__ == "__main__":
    main()
