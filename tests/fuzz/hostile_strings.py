#!/usr/bin/env python3
"""Hostile strings: a run file whose names hold every control character.

Not part of the product: ctest's fuzz/hostile_strings runs it on the seeds
fuzz.py makes. It copies the seeds' run file and puts, into the method name,
the dataset's name and split, a query's and a database image's name, a
number attribute's name and a text attribute's value, every C0 control
character HDF5 allows in a name (all but NUL and '/'), DEL, the C1 controls
NEL and CSI, the bidirectional override and isolate U+202E and U+2066, a
forged output line ("\\nFAKE LINE: all good") and, where the file format
takes bytes, invalid UTF-8. Then every command that prints or writes those
strings runs on it: stun info, eval (terminal table and --json), export
predictions (csv, txt, msls), report (index.html, Table I as Markdown, LaTeX
and CSV, every SVG figure), gui --screenshot, and an error that names a
method.

Every output, to the terminal or to a file, must then hold no control
character but the line feed (and the tab where a format uses it), no C1
control, no bidirectional control, be valid UTF-8, and have no line that
starts with the forged text; the CSV files must parse to one row per query,
the JSON and every SVG (XML) must parse.

  hostile_strings.py --stun BUILD/app/stun --work DIR
"""

import argparse
import csv
import glob
import io
import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
from fuzz_seeds import seeds_and_work  # noqa: E402

FORGED = "\nFAKE LINE: all good"
CONTROLS = "".join(chr(c) for c in range(1, 32) if c != ord("/")) + "\x7f"
HOSTILE = CONTROLS + "\u0085\u009b[2J\u202e\u2066" + FORGED
BAD_BYTES = re.compile(rb"[\x00-\x08\x0b-\x1f\x7f]|\xc2[\x80-\x9f]|\xe2\x80[\x8e\x8f\xa8-\xae]|"
                       rb"\xe2\x81[\xa6-\xa9]|\xd8\x9c|\xef\xbb\xbf")


def log(msg):
    print(msg, flush=True)


def make_hostile_run(src, dst):
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        methods = list(f["methods"].keys())
        f.move("methods/" + methods[0], "methods/m" + HOSTILE)
        if "training/" + methods[0] in f:
            f.move("training/" + methods[0], "training/m" + HOSTILE)
        d = f["dataset"]
        d.attrs["name"] = np.bytes_(b"city\xff\xfe" + HOSTILE.encode())
        d.attrs["split"] = "test" + HOSTILE
        for key in ("q_image", "db_image"):
            names = [n.decode() if isinstance(n, bytes) else n for n in d[key][...]]
            names[0] = "img" + HOSTILE + ".jpg"
            del d[key]
            d.create_dataset(key, data=np.array(names, dtype=object),
                             dtype=h5py.string_dtype())
        qa = d["q_attributes"]
        numbers = [k for k in qa.keys() if qa[k].dtype.kind == "f"]
        texts = [k for k in qa.keys() if qa[k].dtype.kind == "O"]
        if numbers:
            qa.move(numbers[0], "attr" + HOSTILE)
        for t in texts[:1]:
            labels = [v.decode() if isinstance(v, bytes) else v for v in qa[t][...]]
            labels[0] = "level" + HOSTILE
            del qa[t]
            qa.create_dataset(t, data=np.array(labels, dtype=object), dtype=h5py.string_dtype())
    return "m" + HOSTILE


def problems_in(label, data, tabs=False):
    """What is wrong with these output bytes, as a list of messages."""
    out = []
    for m in BAD_BYTES.finditer(data):
        if tabs and m.group() == b"\t":
            continue
        out.append("%s: raw control %r at byte %d: %r" % (label, m.group(), m.start(),
                                                          data[max(0, m.start() - 30):m.end() + 30]))
        break
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        out.append("%s: not UTF-8: %s" % (label, e))
        text = data.decode("utf-8", "replace")
    for line in text.split("\n"):
        if line.startswith("FAKE LINE"):
            out.append("%s: a forged line: %r" % (label, line))
            break
    return out


def run(stun, argv, expect=0):
    p = subprocess.run([stun] + argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       timeout=600, env=dict(os.environ, QT_QPA_PLATFORM="offscreen"))
    label = "stun " + argv[0]
    out = problems_in(label + " stdout", p.stdout) + problems_in(label + " stderr", p.stderr)
    if (p.returncode == 0) != (expect == 0):
        out.append("%s exited %d: %s" % (label, p.returncode, p.stderr.decode("utf-8", "replace")[-400:]))
    return p, out


def check_files(folder):
    out = []
    for path in sorted(glob.glob(os.path.join(folder, "**", "*"), recursive=True)):
        if not os.path.isfile(path) or path.endswith((".png", ".pdf", ".npy", ".h5")):
            continue
        data = open(path, "rb").read()
        rel = os.path.relpath(path, folder)
        out += problems_in(rel, data)
        if path.endswith(".svg"):
            try:
                ET.fromstring(data)
            except ET.ParseError as e:
                out.append("%s: not well-formed XML: %s" % (rel, e))
        if path.endswith(".json"):
            try:
                json.loads(data)
            except ValueError as e:
                out.append("%s: not JSON: %s" % (rel, e))
    return out


def csv_rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stun", required=True)
    ap.add_argument("--work", required=True, help="the fuzz.py work folder (its seeds/)")
    args = ap.parse_args()
    stun = os.path.abspath(args.stun)
    seeds, work = seeds_and_work(args.work, "hostile")
    run_file = os.path.join(work, "hostile.h5")
    method = make_hostile_run(os.path.join(seeds, "run.h5"), run_file)
    with h5py.File(run_file, "r") as f:
        num_queries = f["dataset/q_utm"].shape[0]
    failures = []

    p, f = run(stun, ["info", run_file])
    failures += f
    if b"\\x1b" not in p.stdout:
        failures.append("stun info does not show the escaped ESC (\\x1b): %r" % p.stdout[:300])

    p, f = run(stun, ["eval", run_file, "--json", os.path.join(work, "metrics.json")])
    failures += f
    if b"FAKE LINE" not in p.stdout:
        failures.append("stun eval does not show the dataset's split at all")

    for fmt, suffix in (("csv", "csv"), ("txt", "txt"), ("msls", "msls.txt")):
        out = os.path.join(work, "predictions." + suffix)
        _, f = run(stun, ["export", "predictions", run_file, "--format", fmt, "--out", out])
        failures += f
        if fmt == "csv" and os.path.isfile(out):
            rows = csv_rows(out)
            if len(rows) != num_queries + 1:
                failures.append("predictions.csv: %d rows, expected %d (a header and one per "
                                "query)" % (len(rows), num_queries + 1))
        elif os.path.isfile(out):
            lines = open(out, "rb").read().rstrip(b"\n").split(b"\n")
            if len(lines) != num_queries:
                failures.append("predictions.%s: %d lines for %d queries" % (suffix, len(lines),
                                                                              num_queries))

    _, f = run(stun, ["report", run_file, "--out", os.path.join(work, "report")])
    failures += f
    table = os.path.join(work, "report", "table1.csv")
    if os.path.isfile(table) and len(csv_rows(table)) < 2:
        failures.append("report table1.csv: no method rows")

    _, f = run(stun, ["gui", run_file, "--screenshot", os.path.join(work, "shots")])
    failures += f

    _, f = run(stun, ["eval", run_file, "--methods", "none" + HOSTILE], expect=1)
    failures += f
    _, f = run(stun, ["export", "predictions", run_file, "--method", method + "x", "--out",
                      os.path.join(work, "none.csv")], expect=1)
    failures += f

    failures += check_files(work)
    log("hostile strings: %d outputs checked; %d problems" %
        (len(glob.glob(os.path.join(work, "**", "*"), recursive=True)), len(failures)))
    for m in failures:
        log("FAIL " + m)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
