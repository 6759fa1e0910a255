#!/usr/bin/env python3
"""stun decide end to end, on the seeds fuzz.py makes.

Not part of the product: ctest's app/decide runs it. The seeds' teacher
embeds the validation split (the calibration run) beside the seeds' test
run. Then:

- `stun decide test.h5 --calibration val.h5 --json F`: every method of the
  run has both rules; each rule's numbers agree with its own counts (the
  accepted fraction, the realized FDR, the power), lie in [0, 1], and the
  derived methods (L2, PA, SUE) are there;
- one run alone: the random halvings are stated, seeded (the same seed gives
  the same JSON, another seed another);
- a calibration run of another dataset, at another radius, or without one of
  the methods is refused, the message naming the difference;
- options that split one run are refused beside --calibration.

  decide.py --stun BUILD/app/stun --stun-full BUILD/app/stun-full --work DIR
"""

import argparse
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from fuzz_seeds import seeds_and_work  # noqa: E402


def log(msg):
    print(msg, flush=True)


def run(cmd, expect=0):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=600)
    if (p.returncode == 0) != (expect == 0):
        raise SystemExit("%s exited %d:\n%s%s" % (" ".join(cmd), p.returncode,
                                                  p.stdout.decode()[-1500:],
                                                  p.stderr.decode()[-1500:]))
    return p


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stun", required=True)
    ap.add_argument("--stun-full", required=True)
    ap.add_argument("--work", required=True, help="the fuzz.py work folder (its seeds/)")
    args = ap.parse_args()
    seeds, work = seeds_and_work(args.work, "decide")
    test = os.path.join(seeds, "run.h5")
    val = os.path.join(work, "val.h5")
    with h5py.File(test, "r") as f:
        method = list(f["methods"].keys())[0]
    run([args.stun_full, "embed", "--data", os.path.join(seeds, "city", "structure",
                                                           "synthcity_val.mat"),
         "--model", method + "=" + os.path.join(seeds, "checkpoint.pt"), "--out", val,
         "--threads", "1"])
    failures = []

    def expect(ok, what):
        log(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    out = os.path.join(work, "decide.json")
    p = run([args.stun, "decide", test, "--calibration", val, "--alpha", "0.2", "--json", out])
    j = json.load(open(out))
    names = set(j["methods"])
    expect({method, method + ":l2", method + ":pa", method + ":sue"} <= names,
           "every method and its derived ones are decided (%s)" % sorted(names))
    for name, m in j["methods"].items():
        for rule in ("conformal", "fixed_threshold"):
            r = m[rule]
            acc, wrong, correct = r["num_accepted"], r["num_accepted_wrong"], r["num_correct"]
            n = m["study_queries"]
            consistent = (abs(r["accepted_fraction"] - acc / n) < 1e-12 and
                          abs(r["realized_fdr"] - (wrong / acc if acc else 0.0)) < 1e-12 and
                          abs(r["power"] - ((acc - wrong) / correct if correct else 0.0)) < 1e-12)
            expect(consistent and all(0 <= r[k] <= 1 for k in
                                      ("accepted_fraction", "realized_fdr", "power")),
                   "%s %s: the numbers agree with the counts (%d accepted, %d wrong)" %
                   (name, rule, acc, wrong))
            expect((r["threshold"] is None) == (acc == 0),
                   "%s %s: a threshold exactly when something is accepted" % (name, rule))
    expect(j["methods"][method]["ranked_by"] == "top-1 distance" and
           j["methods"][method + ":sue"]["ranked_by"] == "uncertainty",
           "a method without an uncertainty is ranked by its top-1 distance")
    text = p.stdout.decode()
    expect("conformal" in text and "fixed-threshold" in text and "power" in text,
           "the terminal table names both rules")

    # One run alone: a run of 400 queries from descriptors (the seeds' test
    # split is too small for a split to accept anything), halved at random.
    rng = np.random.default_rng(5)
    places = rng.standard_normal((200, 16)).astype(np.float32)
    db_utm = np.stack([np.arange(200) * 30.0, np.zeros(200)], 1)
    pick = rng.integers(0, 200, 400)
    q_mu = (places[pick] + rng.normal(0, 0.9, (400, 16))).astype(np.float32)
    q_utm = db_utm[pick] + rng.normal(0, 2.0, (400, 2))
    arrays = {}
    for name, a in (("db", places), ("q", q_mu), ("dbu", db_utm), ("qu", q_utm)):
        arrays[name] = os.path.join(work, name + ".npy")
        np.save(arrays[name], a)
    big = os.path.join(work, "big.h5")
    run([args.stun, "eval", "--db-mu", arrays["db"], "--q-mu", arrays["q"], "--db-utm",
         arrays["dbu"], "--q-utm", arrays["qu"], "--out", big])
    jsons = []
    for i, seed in enumerate(("3", "3", "4")):
        jsons.append(os.path.join(work, "split%d.json" % i))
        run([args.stun, "decide", big, "--repeats", "5", "--seed", seed, "--json", jsons[-1]])
    a, b, c = (json.load(open(x)) for x in jsons)
    conf = a["methods"]["external:sue"]["conformal"]
    expect(a["splits"] == 5 and "random halvings" in a["calibration"] and
           conf["splits"] == 5 and conf["accepted_fraction"] > 0,
           "one run: five halvings, stated, accepting %.3f of the queries" %
           conf["accepted_fraction"])
    expect(a == b and a["methods"] != c["methods"], "the halvings are seeded")

    foreign = os.path.join(work, "foreign.h5")
    shutil.copy(val, foreign)
    with h5py.File(foreign, "r+") as f:
        f["dataset"].attrs["name"] = "another_city"
    e = run([args.stun, "decide", test, "--calibration", foreign], expect=1).stderr.decode()
    expect("another_city" in e and "synthcity" in e, "another dataset is refused, named: " +
           e.strip().splitlines()[-1])
    wide = os.path.join(work, "wide.h5")
    shutil.copy(val, wide)
    with h5py.File(wide, "r+") as f:
        f["dataset"].attrs["radius_m"] = 25.0
    e = run([args.stun, "decide", test, "--calibration", wide], expect=1).stderr.decode()
    expect("25" in e and "radius" in e, "another radius is refused, named: " +
           e.strip().splitlines()[-1])
    lacking = os.path.join(work, "lacking.h5")
    shutil.copy(val, lacking)
    with h5py.File(lacking, "r+") as f:
        f.move("methods/" + method, "methods/renamed")
    e = run([args.stun, "decide", test, "--calibration", lacking], expect=1).stderr.decode()
    expect(method in e and "renamed" in e, "a missing method is refused, named: " +
           e.strip().splitlines()[-1])
    e = run([args.stun, "decide", test, "--calibration", val, "--repeats", "3"],
            expect=1).stderr.decode()
    expect("--repeats" in e, "--repeats beside --calibration is refused")

    log("decide: %d problems" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
