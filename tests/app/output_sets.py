#!/usr/bin/env python3
"""Output folders own their set of files: no stale file of an earlier run stays.

Not part of the product: ctest's app/output_sets runs it on the seeds
fuzz.py makes (their run file, with one method). It checks, with the real
`stun`:

- export descriptors of a method with variances, then of one without, into
  the same folder: the variances go, the descriptors are the second method's;
- a report of a run with two methods, then of a run with one, into the same
  folder: every file left in figures/ is one index.html shows, and the first
  report's extra figures are gone;
- export pairs of every query, then of the wrong ones only: the PNGs left are
  the second set;
- gui --screenshot of a run, then of the start page: start.png alone;
- a report into a folder holding a descriptors export is refused, naming the
  folder and the command, writing nothing; with --force it replaces it;
- files of a report's names that stun has no record of writing (an earlier
  version's report) are refused, named; with --force replaced, and a file of
  another name beside them (notes.txt) is kept.

  output_sets.py --stun BUILD/app/stun --work DIR
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from fuzz_seeds import seeds_and_work  # noqa: E402


def log(msg):
    print(msg, flush=True)


class Checks:
    def __init__(self):
        self.failures = []

    def expect(self, ok, what):
        if not ok:
            self.failures.append(what)
        log(("ok   " if ok else "FAIL ") + what)


def run(stun, argv, expect=0):
    p = subprocess.run([stun] + argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=600,
                       env=dict(os.environ, QT_QPA_PLATFORM="offscreen"))
    if (p.returncode == 0) != (expect == 0):
        raise SystemExit("stun %s exited %d, expected %s:\n%s" % (
            " ".join(argv), p.returncode, "0" if expect == 0 else "an error",
            p.stderr.decode("utf-8", "replace")[-800:]))
    return p


def files_in(folder):
    out = set()
    for root, _, names in os.walk(folder):
        for n in names:
            out.add(os.path.relpath(os.path.join(root, n), folder))
    return out


def with_student(src, dst):
    """The seeds' run with a second method, 'stun': the teacher's arrays and variances."""
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        teacher = list(f["methods"].keys())[0]
        f.copy("methods/" + teacher, "methods/stun")
        g = f["methods/stun"]
        g.attrs["kind"] = "stun"
        g.attrs["order"] = 1
        rng = np.random.default_rng(1)
        g.create_dataset("db_sigma_sq", data=rng.uniform(0.1, 1, (g["db_mu"].shape[0], 1))
                         .astype(np.float32))
        g.create_dataset("q_sigma_sq", data=rng.uniform(0.1, 1, (g["q_mu"].shape[0], 1))
                         .astype(np.float32))
        return teacher


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stun", required=True)
    ap.add_argument("--work", required=True, help="the fuzz.py work folder (its seeds/)")
    args = ap.parse_args()
    stun = os.path.abspath(args.stun)
    seeds, work = seeds_and_work(args.work, "output_sets")
    one = os.path.join(seeds, "run.h5")
    two = os.path.join(work, "two.h5")
    teacher = with_student(one, two)
    c = Checks()

    # Descriptors: stun's (with variances), then the teacher's (without).
    d = os.path.join(work, "descriptors")
    run(stun, ["export", "descriptors", two, "--method", "stun", "--out", d])
    c.expect("database_variances.npy" in files_in(d), "stun's export writes its variances")
    run(stun, ["export", "descriptors", two, "--method", teacher, "--out", d])
    left = files_in(d)
    c.expect(not any("variances" in f for f in left),
             "the teacher's export removes stun's variances (left: %s)" % sorted(left))
    with h5py.File(two, "r") as f:
        same = np.array_equal(np.load(os.path.join(d, "database_descriptors.npy")),
                              f["methods/" + teacher + "/db_mu"][...])
    c.expect(same, "the descriptors left are the teacher's")
    record = json.load(open(os.path.join(d, ".stun-output.json")))
    c.expect(sorted(record["files"]) == sorted(left - {".stun-output.json"}) and
             record["command"] ==
             "stun export descriptors" and not record["writing"],
             "the folder's record lists exactly the files of the last export")

    # Reports: two methods, then one, into the same folder.
    r = os.path.join(work, "report")
    run(stun, ["report", two, "--out", r])
    first = {f for f in files_in(r) if f.startswith("figures")}
    run(stun, ["report", one, "--out", r])
    second = {f for f in files_in(r) if f.startswith("figures")}
    html = open(os.path.join(r, "index.html"), encoding="utf-8").read()
    linked = set(re.findall(r'(?:src|href)="(figures/[^"]+)"', html))
    c.expect(len(second) < len(first), "the one-method report has fewer figures (%d < %d)" %
             (len(second), len(first)))
    stale = sorted(f for f in second if f not in linked)
    c.expect(not stale, "every figure file left is one index.html shows (stale: %s)" % stale[:5])

    # Pairs: every query, then the wrong ones only.
    p = os.path.join(work, "pairs")
    run(stun, ["export", "pairs", one, "--out", p, "--k", "2"])
    every = files_in(p) - {".stun-output.json"}
    out = run(stun, ["export", "pairs", one, "--out", p, "--k", "2", "--only-wrong"])
    wrong = files_in(p) - {".stun-output.json"}
    c.expect(0 < len(wrong) < len(every), "the wrong queries' pairs are fewer (%d < %d)" %
             (len(wrong), len(every)))
    told = out.stdout.decode().split(" images of")[0].strip().split("\n")[-1]
    c.expect(told == str(len(wrong)), "the folder holds the %s pairs the export wrote, no more "
             "(it holds %d)" % (told, len(wrong)))

    # Screenshots: a run's views, then the start page alone.
    s = os.path.join(work, "shots")
    run(stun, ["gui", one, "--screenshot", s])
    c.expect(len(files_in(s)) > 3, "the run's screenshots are written")
    run(stun, ["gui", "--screenshot", s])
    c.expect(files_in(s) - {".stun-output.json"} == {"start.png"},
             "the start page's screenshot replaces the run's (left: %s)" % sorted(files_in(s)))

    # Another command's output is refused, named, nothing written; --force replaces it.
    e = run(stun, ["report", one, "--out", d], expect=1)
    message = e.stderr.decode()
    c.expect(d in message and "stun export descriptors" in message and "--force" in message,
             "a report into a descriptors folder is refused, naming both: %s" % message.strip())
    c.expect(files_in(d) == left | {".stun-output.json"}, "the refused report wrote nothing")
    run(stun, ["report", one, "--out", d, "--force"])
    c.expect(not any(f.endswith(".npy") for f in files_in(d)) and
             os.path.isfile(os.path.join(d, "index.html")),
             "with --force the report replaces the descriptors")

    # Files of a report's names with no record (an earlier version's report).
    old = os.path.join(work, "old_report")
    os.makedirs(os.path.join(old, "figures"))
    for name in ("index.html", "figures/reliability_old.png"):
        open(os.path.join(old, name), "w").write("an earlier report\n")
    open(os.path.join(old, "notes.txt"), "w").write("mine\n")
    e = run(stun, ["report", one, "--out", old], expect=1)
    message = e.stderr.decode()
    c.expect("no record" in message and "index.html" in message and "--force" in message,
             "unrecorded files of a report's names are refused, named: %s" % message.strip())
    run(stun, ["report", one, "--out", old, "--force"])
    c.expect(not os.path.exists(os.path.join(old, "figures", "reliability_old.png")),
             "with --force the earlier report's figure goes")
    c.expect(open(os.path.join(old, "notes.txt")).read() == "mine\n",
             "a file of another name beside it is kept")

    log("output sets: %d problems" % len(c.failures))
    return 1 if c.failures else 0


if __name__ == "__main__":
    sys.exit(main())
