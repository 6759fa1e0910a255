#!/usr/bin/env python3
"""Runs clang-tidy (.clang-tidy, every warning an error) over the project's sources.

  scripts/tidy.py --build-dir BUILD          the sources that do not include LibTorch
  scripts/tidy.py --build-dir BUILD --all    every source of core/, ui/ and app/

clang-tidy cannot read GCC's precompiled headers, which the build's compile
commands use, so the script first configures BUILD/tidy-db without them
(configure only: nothing is built there) and reads its compile commands.
A source that includes LibTorch takes clang-tidy about a minute to parse (all
of them together more than half an hour on two cores), the others seconds
(a few minutes together), so the test suite (style/tidy) runs the latter and
`cmake --build build --target tidy` (this script with --all) the lot.

Exit status: 0 clean, 1 a finding (each printed with file and line), 2 the
tools or the compile database missing.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHECKED = ("core/", "ui/", "app/")
TORCH_INCLUDE = "torch/csrc/api/include"
FINDING = re.compile(r"^(\S+?):(\d+):(\d+): (warning|error): (.*)$")
COLOUR = re.compile(r"\x1b\[[0-9;]*m")


def compile_database(build_dir):
    db = os.path.join(build_dir, "tidy-db")
    cmd = ["cmake", "-S", ROOT, "-B", db, "-G", "Ninja", "-DCMAKE_DISABLE_PRECOMPILE_HEADERS=ON",
           "-DSTUN_BUILD_TESTS=OFF"]
    cache = os.path.join(build_dir, "CMakeCache.txt")
    if os.path.exists(cache):
        with open(cache, encoding="utf-8") as f:
            for line in f:
                if line.startswith(("Torch_DIR:", "CMAKE_PREFIX_PATH:")):
                    name, value = line.rstrip("\n").split("=", 1)
                    if value and not value.endswith("-NOTFOUND"):
                        cmd.append("-D" + name.split(":")[0] + "=" + value)
    done = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stdout)
        raise RuntimeError("configuring the compile database in " + db + " failed")
    return db


def sources(db, everything):
    with open(os.path.join(db, "compile_commands.json"), encoding="utf-8") as f:
        entries = json.load(f)
    out = []
    for e in entries:
        rel = os.path.relpath(e["file"], ROOT).replace(os.sep, "/")
        if not rel.startswith(CHECKED) or "_autogen" in rel:
            continue
        if not everything and TORCH_INCLUDE in e.get("command", " ".join(e.get("arguments", []))):
            continue
        out.append(rel)
    return sorted(set(out))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build-dir", required=True)
    parser.add_argument("--all", action="store_true", help="also the sources that include LibTorch")
    parser.add_argument("-j", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    runner = shutil.which("run-clang-tidy") or shutil.which("run-clang-tidy-14")
    if not runner or not shutil.which("clang-tidy"):
        print("tidy: clang-tidy and run-clang-tidy are needed (scripts/setup.sh --test)",
              file=sys.stderr)
        return 2
    start = time.monotonic()
    try:
        db = compile_database(os.path.abspath(args.build_dir))
        files = sources(db, args.all)
    except (OSError, RuntimeError, ValueError) as e:
        print(f"tidy: {e}", file=sys.stderr)
        return 2
    if not files:
        print("tidy: no source found in the compile database", file=sys.stderr)
        return 2
    done = subprocess.run([runner, "-p", db, "-j", str(args.j), "-quiet"] +
                          [os.path.join(ROOT, f) for f in files],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    findings = []
    for line in COLOUR.sub("", done.stdout).splitlines():
        m = FINDING.match(line)
        if m:
            findings.append(os.path.relpath(m.group(1), ROOT) + ":" + ":".join(m.groups()[1:3]) +
                            ": " + m.group(5))
    findings = sorted(set(findings))
    seconds = time.monotonic() - start
    scope = "every source" if args.all else "the sources without LibTorch"
    if findings or done.returncode != 0:
        print(f"tidy: {len(findings)} finding(s) in {len(files)} files ({scope}), {seconds:.0f} s:")
        for f in findings:
            print("  " + f)
        if not findings:
            print(done.stdout[-4000:])
        return 1
    print(f"tidy: {len(files)} files clean ({scope}), {seconds:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
