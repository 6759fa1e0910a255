#!/usr/bin/env python3
"""Fault tests: kill -9, SIGTERM and SIGHUP at seeded moments and a full disk, for every long command.

Not part of the product: ctest's fuzz/faults runs it with a fixed seed; a
person runs more rounds with --kills N. It needs the seeds fuzz.py makes
(run fuzz.py first with the same --work; ctest orders the two).

  faults.py --stun BUILD/app/stun --work DIR [--kills N] [--seed S]
            [--disk fsize|tmpfs]

The commands: stun synth, train-teacher, train-student, embed, eval --out
and report, each on the tiny synthetic city of the seeds.

kill -9: each command is timed once, then started N times and killed with
SIGKILL at a seeded moment within that time. After each kill every output
the command has left must be whole (stun info accepts it; a PDF ends with
%%EOF, an SVG with </svg>), and the rerun (with --resume for training) must
finish and leave no temporary file.

SIGTERM and SIGHUP: each command once with each, at a seeded moment. It
must exit 0 (it had finished) or 128 + the signal, leave no temporary and
no torn output (a report nothing at all), and the rerun (--resume for
training, from the last.pt the signal saved) must finish.

Full disk: each command runs with its files capped at a seeded size below
what it writes, by RLIMIT_FSIZE (portable: a write past the cap fails with
EFBIG as it would with ENOSPC) or, with --disk tmpfs and the right to mount,
on a tmpfs that small. It must exit 1 with a message, leave no temporary
and no torn output, and leave an earlier output it was replacing intact.
"""

import argparse
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import time

TIMEOUT_S = 300


def log(msg):
    print(msg, flush=True)


def commands(seeds, out):
    """(name, argv, outputs folder, resume argv or None) for each long command."""
    city = os.path.join(seeds, "city")
    structure = os.path.join(city, "structure")
    test = os.path.join(structure, "synthcity_test.mat")
    teacher = os.path.join(seeds, "checkpoint.pt")
    tiny = ["--preset", "tiny", "--threads", "1"]
    return [
        ("synth", ["synth", "--out", os.path.join(out, "city"), "--preset", "tiny", "--db", "60",
                   "--queries", "20", "--size", "64", "--threads", "1"], os.path.join(out, "city"),
         None),
        ("train-teacher", ["train-teacher", "--data", structure, "--out",
                           os.path.join(out, "teacher"), "--set", "epochs=3"] + tiny,
         os.path.join(out, "teacher"), ["--resume"]),
        ("train-student", ["train-student", "--data", structure, "--teacher", teacher, "--out",
                           os.path.join(out, "student"), "--set", "epochs=3"] + tiny,
         os.path.join(out, "student"), ["--resume"]),
        ("embed", ["embed", "--data", test, "--model", "t=" + teacher, "--out",
                   os.path.join(out, "embed", "run.h5"), "--threads", "1"],
         os.path.join(out, "embed"), None),
        ("eval", ["eval", os.path.join(seeds, "run.h5"), "--out",
                  os.path.join(out, "eval", "run.h5")], os.path.join(out, "eval"), None),
        ("report", ["report", os.path.join(seeds, "run.h5"), "--out",
                    os.path.join(out, "report")], os.path.join(out, "report"), None),
    ]


def prepare_folders(argv):
    """embed and eval write into an existing folder: make the --out file's folder."""
    if argv[0] in ("embed", "eval"):
        os.makedirs(os.path.dirname(argv[argv.index("--out") + 1]), exist_ok=True)


def run(stun, argv, limit=None, timeout=TIMEOUT_S):
    def pre():
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        if limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    prepare_folders(argv)
    return subprocess.run([stun] + argv, capture_output=True, preexec_fn=pre, timeout=timeout,
                          env=dict(os.environ, QT_QPA_PLATFORM="offscreen"))


def files_below(folder):
    out = []
    for root, _, names in os.walk(folder):
        for n in names:
            out.append(os.path.join(root, n))
    return sorted(out)


def is_temporary(path):
    name = os.path.basename(path)
    return ".tmp-" in name or name.endswith(".tmp") or name.endswith(".pending")


def whole(stun, path):
    """'' when the output at PATH is whole, else what is wrong with it. Images,
    figures and text are judged here by their endings (fast); run files,
    structure files, checkpoints and arrays by stun info."""
    name = os.path.basename(path)
    ext = os.path.splitext(name)[1]
    data = open(path, "rb").read()
    if ext == ".jpg":
        return "" if data.startswith(b"\xff\xd8") and data.endswith(b"\xff\xd9") else "a torn JPEG"
    if ext == ".png":
        return "" if data.startswith(b"\x89PNG") and data[-8:-4] == b"IEND" else "a torn PNG"
    if ext == ".pdf":
        return "" if data.rstrip().endswith(b"%%EOF") else "a PDF without %%EOF"
    if ext == ".svg":
        return "" if data.rstrip().endswith(b"</svg>") else "an SVG without </svg>"
    if ext == ".json":
        try:
            json.loads(data)
        except ValueError:
            return "torn JSON"
        if name.endswith(".pt.json") and not os.path.exists(path[:-5]):
            return "a sidecar without its checkpoint"
        return ""
    if ext in (".csv", ".md", ".tex", ".html"):
        return "" if data.endswith(b"\n") else "a text file cut mid-line"
    if ext == ".pt" and not os.path.exists(path + ".json"):
        return "a checkpoint without its sidecar"
    if ext in (".h5", ".mat", ".pt", ".npy"):
        r = run(stun, ["info", path], timeout=120)
        return "" if r.returncode == 0 else "refused by stun info: " + r.stderr.decode(
            errors="replace").strip()[-200:]
    return ""


def check_outputs(stun, folder, allow_temporaries=False):
    problems = []
    for f in files_below(folder):
        if is_temporary(f):
            if not allow_temporaries:
                problems.append("temporary left: " + os.path.relpath(f, folder))
            continue
        why = whole(stun, f)
        if why:
            problems.append(os.path.relpath(f, folder) + ": " + why)
    return problems


def kill_tests(stun, seeds, work, rng, kills, durations):
    failures = []
    counts = {}
    for name, argv, folder, resume in commands(seeds, os.path.join(work, "kill_ref")):
        t0 = time.time()
        ref = run(stun, argv)
        duration = time.time() - t0
        durations[name] = duration
        log("kill -9: %s takes %.1f s uninterrupted" % (name, duration))
        if ref.returncode != 0:
            failures.append("%s: the uninterrupted run failed: %s" % (
                name, ref.stderr.decode(errors="replace")[-300:]))
            continue
        for i in range(kills):
            base = os.path.join(work, "kill", "%s_%d" % (name, i))
            shutil.rmtree(base, ignore_errors=True)
            os.makedirs(base)
            _, argv_i, folder_i, resume_i = [c for c in commands(seeds, base) if c[0] == name][0]
            at = rng.uniform(0.05, 0.95) * duration
            prepare_folders(argv_i)
            p = subprocess.Popen([stun] + argv_i, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL,
                                 env=dict(os.environ, QT_QPA_PLATFORM="offscreen"))
            time.sleep(at)
            p.send_signal(signal.SIGKILL)
            p.wait()
            counts[name] = counts.get(name, 0) + 1
            # A kill leaves its temporaries (nothing runs after SIGKILL); what it
            # left that looks finished must be whole.
            for problem in check_outputs(stun, folder_i, allow_temporaries=True):
                failures.append("%s killed at %.2f s: %s" % (name, at, problem))
            again = run(stun, argv_i + (resume_i or [])
                        if resume_i and os.path.exists(os.path.join(folder_i, "last.pt"))
                        else argv_i)
            if again.returncode != 0:
                failures.append("%s killed at %.2f s: the rerun failed: %s" % (
                    name, at, again.stderr.decode(errors="replace").strip()[-300:]))
                continue
            for problem in check_outputs(stun, folder_i):
                failures.append("%s killed at %.2f s, then rerun: %s" % (name, at, problem))
            shutil.rmtree(base, ignore_errors=True)
    return counts, failures


def signal_tests(stun, seeds, work, rng, durations):
    """SIGTERM and SIGHUP (what kill, timeout, batch schedulers and a closed
    terminal send) must do what Ctrl-C does: stop at the next check, remove
    every temporary, save what --resume needs, exit 128 + the signal."""
    failures = []
    counts = {}
    for name, duration in durations.items():
        for i, sig in enumerate((signal.SIGTERM, signal.SIGHUP)):
            base = os.path.join(work, "signal", "%s_%d" % (name, i))
            shutil.rmtree(base, ignore_errors=True)
            os.makedirs(base)
            _, argv, folder, resume = [c for c in commands(seeds, base) if c[0] == name][0]
            # Not in the first 0.15 s: before main() installs its handler a
            # signal ends the process the default way, having written nothing.
            at = max(0.15, rng.uniform(0.1, 0.8) * duration)
            prepare_folders(argv)
            p = subprocess.Popen([stun] + argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                 env=dict(os.environ, QT_QPA_PLATFORM="offscreen"))
            time.sleep(at)
            p.send_signal(sig)
            try:
                _, err = p.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                p.kill()
                failures.append("%s: did not stop within 60 s of %s" % (name, sig.name))
                continue
            counts[name] = counts.get(name, 0) + 1
            label = "%s, %s at %.2f s" % (name, sig.name, at)
            if p.returncode not in (0, 128 + sig):
                failures.append("%s: exit %d: %s" % (label, p.returncode,
                                                     err.decode(errors="replace")[-300:]))
            for problem in check_outputs(stun, folder):
                failures.append("%s: %s" % (label, problem))
            if p.returncode != 0 and name == "report" and files_below(folder):
                failures.append("%s: an interrupted report left files (it is all or nothing)"
                                % label)
            again = run(stun, argv + (resume or [])
                        if resume and os.path.exists(os.path.join(folder, "last.pt")) else argv)
            if again.returncode != 0:
                failures.append("%s: the rerun failed: %s" % (
                    label, again.stderr.decode(errors="replace").strip()[-300:]))
                continue
            for problem in check_outputs(stun, folder):
                failures.append("%s, then rerun: %s" % (label, problem))
            shutil.rmtree(base, ignore_errors=True)
    return counts, failures


def mount_tmpfs(path, size):
    os.makedirs(path, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=%d" % size, "tmpfs", path],
                       capture_output=True)
    return r.returncode == 0


def disk_tests(stun, seeds, work, rng, rounds, mode):
    failures = []
    counts = {}
    ref_dir = os.path.join(work, "disk_ref")
    shutil.rmtree(ref_dir, ignore_errors=True)
    sizes = {}
    for name, argv, folder, _ in commands(seeds, ref_dir):
        if run(stun, argv).returncode != 0:
            failures.append("%s: the reference run failed" % name)
            continue
        files = files_below(folder)
        sizes[name] = (max(os.path.getsize(f) for f in files), sum(os.path.getsize(f) for f in files))
    for name, (largest, total) in sizes.items():
        log("full disk: %s writes %d bytes, the largest file %d" % (name, total, largest))
        for i in range(rounds):
            base = os.path.join(work, "disk", "%s_%d" % (name, i))
            shutil.rmtree(base, ignore_errors=True)
            os.makedirs(base)
            # Every other round (files cap only) replaces an earlier, whole output.
            overwrite = mode == "fsize" and i % 2 == 1
            mounted, limit = False, None
            if mode == "tmpfs":
                cap = rng.randint(4096, max(8192, total - 1))
                mounted = mount_tmpfs(base, cap)
                if not mounted:
                    failures.append("cannot mount a tmpfs (run as root, or use --disk fsize)")
                    return counts, failures
            else:
                cap = limit = rng.randint(1024, max(2048, largest - 1))
            try:
                _, argv_i, folder_i, _ = [c for c in commands(seeds, base) if c[0] == name][0]
                before = {}
                if overwrite:
                    if run(stun, argv_i).returncode != 0:
                        failures.append("%s: the write before the overwrite failed" % name)
                        continue
                    before = {f: open(f, "rb").read() for f in files_below(folder_i)}
                r = run(stun, argv_i, limit=limit)
                counts[name] = counts.get(name, 0) + 1
                err = r.stderr.decode(errors="replace").strip()
                label = "%s, %s capped at %d bytes%s" % (
                    name, "tmpfs" if mounted else "files", cap, ", overwriting" if overwrite else "")
                if r.returncode not in (0, 1):
                    failures.append("%s: exit %d: %s" % (label, r.returncode, err[-300:]))
                elif r.returncode == 1 and not err:
                    failures.append("%s: exit 1 without a message" % label)
                for problem in check_outputs(stun, folder_i):
                    failures.append("%s: %s" % (label, problem))
                # A single-file result that failed to be replaced is the old one, byte for byte.
                if r.returncode == 1 and name in ("embed", "eval"):
                    for f, data in before.items():
                        if not os.path.exists(f) or open(f, "rb").read() != data:
                            failures.append("%s: the earlier %s was changed" % (
                                label, os.path.basename(f)))
            finally:
                if mounted:
                    subprocess.run(["umount", base])
            shutil.rmtree(base, ignore_errors=True)
    return counts, failures


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stun", required=True)
    ap.add_argument("--work", required=True, help="the fuzz.py work folder (its seeds/)")
    ap.add_argument("--kills", type=int, default=2, help="kills per command")
    ap.add_argument("--disk-rounds", type=int, default=2, help="full-disk runs per command")
    ap.add_argument("--disk", choices=["fsize", "tmpfs"], default="fsize")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    stun = os.path.abspath(args.stun)
    work = os.path.abspath(args.work)
    seeds = os.path.join(work, "seeds")
    if not os.path.isfile(os.path.join(seeds, "done")):
        raise SystemExit("no seeds in %s: run fuzz.py --work %s first" % (seeds, work))
    faults = os.path.join(work, "faults")
    shutil.rmtree(faults, ignore_errors=True)
    os.makedirs(faults)
    rng = random.Random(args.seed)
    t0 = time.time()
    durations = {}
    kill_counts, failures = kill_tests(stun, seeds, faults, rng, args.kills, durations)
    signal_counts, signal_failures = signal_tests(stun, seeds, faults, rng, durations)
    failures += signal_failures
    disk_counts, disk_failures = disk_tests(stun, seeds, faults, rng, args.disk_rounds, args.disk)
    failures += disk_failures
    log("%-14s %6s %8s %10s" % ("command", "kills", "signals", "full disk"))
    for name in [c[0] for c in commands(seeds, faults)]:
        log("%-14s %6d %8d %10d" % (name, kill_counts.get(name, 0), signal_counts.get(name, 0),
                                    disk_counts.get(name, 0)))
    log("seed %d, %s, %.0f s; %d problems" % (args.seed, args.disk, time.time() - t0,
                                              len(failures)))
    for f in failures:
        log("FAIL " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
