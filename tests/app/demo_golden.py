#!/usr/bin/python3
"""Golden metrics of `stun demo`: any change that moves a trained number fails.

Runs the demo from an empty folder on the tiny city with the tiny preset,
two threads and OpenBLAS's Haswell kernel (training is bit-deterministic
for a thread count and a BLAS kernel; other thread counts or kernels round
differently and train other models, see docs/results/student_uncertainty.md),
and compares what it trained with the
stored copy in tests/golden/demo_tiny.json:

  * every number of the demo's metrics.json (every method, every metric,
    the curves and bins included);
  * the kept epoch and the validation numbers per epoch of the teacher and
    of the student (their done.json and the curves of their best.pt).

Numbers must agree to TOLERANCE (absolute, or relative for large values):
far below anything training changes, wide enough for the last digit of a
printed double. A difference lists the first differing fields and fails.

When a change moves the numbers on purpose, refresh the golden copy and the
published tables in the same commit:

  tests/app/demo_golden.py --stun build/app/stun --update

which writes tests/golden/demo_tiny.json from the run's own files.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

TOLERANCE = 1e-6
HERE = os.path.dirname(os.path.abspath(__file__))
GOLDEN = os.path.normpath(os.path.join(HERE, "..", "golden", "demo_tiny.json"))
DEMO_ARGS = ["--threads", "2", "demo", "--no-gui", "--no-report", "--city-preset", "tiny",
             "--preset", "tiny", "--seed", "1"]
# Curves that time a run rather than say what it computed.
TIMINGS = ("seconds",)


def numbers(value, prefix=""):
    """Every number and string leaf of a JSON value, keyed by its path."""
    out = {}
    if isinstance(value, dict):
        for k, v in value.items():
            out.update(numbers(v, f"{prefix}/{k}"))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.update(numbers(v, f"{prefix}[{i}]"))
    elif isinstance(value, bool) or value is None or isinstance(value, str):
        out[prefix] = value
    else:
        out[prefix] = float(value)
    return out


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def stage_record(stage_dir):
    """What a trained stage computed: its kept epoch, the kept checkpoint's
    validation metrics and every epoch's curves (last.pt's, which hold every
    epoch; not their timings)."""
    best = read_json(os.path.join(stage_dir, "best.pt.json"))
    last = read_json(os.path.join(stage_dir, "last.pt.json"))
    done = read_json(os.path.join(stage_dir, "done.json"))
    curves = {k: v for k, v in last["curves"].items() if not k.startswith(TIMINGS)}
    return {"best_epoch": done["best_epoch"], "metrics": best["metrics"], "curves": curves}


def collect(out_dir):
    return {
        "metrics": read_json(os.path.join(out_dir, "metrics.json")),
        "teacher": stage_record(os.path.join(out_dir, "teacher")),
        "student": stage_record(os.path.join(out_dir, "student")),
    }


def close(a, b):
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return True
        return abs(a - b) <= TOLERANCE * max(1.0, abs(a), abs(b))
    return a == b


def compare(got, want):
    g, w = numbers(got), numbers(want)
    problems = []
    for key in sorted(set(g) | set(w)):
        if key not in g:
            problems.append(f"{key}: missing from the run (golden {w[key]!r})")
        elif key not in w:
            problems.append(f"{key}: new in the run ({g[key]!r}), not in the golden copy")
        elif not close(g[key], w[key]):
            problems.append(f"{key}: run {g[key]!r}, golden {w[key]!r}")
    return problems, len(g)


# OpenBLAS picks its kernel by the CPU (SkylakeX on an AVX-512 machine,
# Haswell on an AVX2 one), and another kernel sums in another order: the
# student then trains to other digits. The golden copy was made with the
# Haswell kernel, which every x86-64 CPU with AVX2 runs, so the demo runs
# with it whatever the machine.
BLAS_KERNEL = {"OPENBLAS_CORETYPE": "Haswell"}


def run_demo(stun, out_dir):
    cmd = [stun] + DEMO_ARGS + ["--out", out_dir]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200,
                       env=dict(os.environ, **BLAS_KERNEL))
    if r.returncode != 0:
        sys.exit(f"demo_golden: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")


def self_test():
    base = {"a": 0.5, "b": [1.0, 2.0], "c": {"d": "reference"}}
    same = {"a": 0.5 + 1e-9, "b": [1.0, 2.0], "c": {"d": "reference"}}
    moved = {"a": 0.501, "b": [1.0], "c": {"d": "gaussian-nll"}}
    assert compare(same, base)[0] == [], "a rounding-level difference must pass"
    problems = compare(moved, base)[0]
    assert any(p.startswith("/a:") for p in problems), problems
    assert any(p.startswith("/b[1]") and "missing" in p for p in problems), problems
    assert any(p.startswith("/c/d") for p in problems), problems
    assert close(float("nan"), float("nan")) and not close(float("nan"), 0.0)
    print("demo_golden self-test: ok")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stun", help="the stun program")
    ap.add_argument("--golden", default=GOLDEN, help="the stored copy (default: %(default)s)")
    ap.add_argument("--update", action="store_true", help="write the golden copy from this run")
    ap.add_argument("--self-test", action="store_true", help="check the comparison itself")
    a = ap.parse_args()
    if a.self_test:
        self_test()
        return
    if not a.stun:
        ap.error("--stun is required")
    work = tempfile.mkdtemp(prefix="stun-golden-")
    try:
        out_dir = os.path.join(work, "demo")
        run_demo(a.stun, out_dir)
        got = collect(out_dir)
        if a.update:
            tmp = a.golden + ".tmp"
            os.makedirs(os.path.dirname(os.path.abspath(a.golden)), exist_ok=True)
            with open(tmp, "w", encoding="utf-8") as f:
                json.dump(got, f, indent=1, sort_keys=True)
                f.write("\n")
            os.replace(tmp, a.golden)
            print(f"demo_golden: wrote {a.golden} ({len(numbers(got))} values)")
            return
        if not os.path.exists(a.golden):
            sys.exit(f"demo_golden: {a.golden}: no golden copy; make it with --update")
        problems, count = compare(got, read_json(a.golden))
        if problems:
            print(f"demo_golden: {len(problems)} of {count} values differ from {a.golden} "
                  f"(tolerance {TOLERANCE}):")
            for p in problems[:40]:
                print("  " + p)
            print("A change that moves a trained number on purpose refreshes the golden copy\n"
                  "(tests/app/demo_golden.py --stun build/app/stun --update) and the published\n"
                  "tables in the same commit.")
            sys.exit(1)
        print(f"demo_golden: {count} values agree with {a.golden} (tolerance {TOLERANCE})")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
