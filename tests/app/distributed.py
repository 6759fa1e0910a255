#!/usr/bin/env python3
"""Data-parallel training and embedding on c10d, on loopback.

Not part of the product: ctest's app/distributed runs it on a tiny city.

- Two ranks with one thread each (`--nproc 2`) against one process with one
  thread, the same global batch and seed: a teacher, a STUN student and a
  BTL baseline, one optimizer step per epoch (--max-steps 1), so each
  epoch's loss is one step's. Step 1's loss agrees to 1e-5 (relative; the
  ranks' BatchNorm sums its statistics in another order), and the
  validation recall@1 of every epoch is the same. Later steps drift as
  any change of rounding makes them drift: their bound is 1e-3 or ten
  times the drift of one process with two threads instead of one (the
  same arithmetic, summed in another order), whichever is larger. Without
  BatchNorm over the ranks, or with gradients not averaged, the steps
  differ by far more. The sidecars record world_size 2 and gloo.
- A distributed `stun embed` (blocks of 64 rows over two ranks) writes a
  run file whose every array (retrieval, descriptors, variances, positives)
  equals the one-process file's, bit for bit.
- Killing rank 1 mid-epoch makes rank 0 exit within the timeout, naming
  rank 1; `--resume` (one process) then finishes the run.
- Bad configurations give a clear error: a world size of 0, a rank out of
  range, an unreachable master, ranks started with different settings, and
  `stun demo` started as a rank.

  distributed.py --stun BUILD/app/stun --work DIR
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np


def log(msg):
    print(msg, flush=True)


def fail(msg):
    log("FAIL: " + msg)
    sys.exit(1)


def run(cmd, expect=0, timeout=600):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout,
                       text=True)
    if expect is not None and p.returncode != expect:
        fail(f"{' '.join(cmd)}: exit {p.returncode}, expected {expect}\n{p.stdout}\n{p.stderr}")
    return p


def curves(folder):
    with open(os.path.join(folder, "curves.json")) as f:
        return json.load(f)


def sidecar(path):
    with open(path + ".json") as f:
        return json.load(f)


def compare_training(name, single, ranks, recall_key, reference):
    a, b, r = curves(single), curves(ranks), curves(reference)
    la, lb, lr = np.array(a["loss"]), np.array(b["loss"]), np.array(r["loss"])
    if la.shape != lb.shape or la.shape != lr.shape or la.size < 3:
        fail(f"{name}: epochs {la.size}, {lb.size} and {lr.size}")
    rel = np.abs(la - lb) / np.maximum(np.abs(la), 1e-12)
    ref = np.abs(la - lr) / np.maximum(np.abs(la), 1e-12)
    log(f"{name}: step losses {la.tolist()} vs {lb.tolist()}; relative differences {rel.tolist()}"
        f"; one process with two threads: {ref.tolist()}")
    if rel[0] > 1e-5:
        fail(f"{name}: the first step's loss differs by {rel[0]:.3g} (relative), above 1e-5")
    # Later steps drift as any change of rounding makes them drift: the
    # bound is 1e-3 or ten times the drift of one process with two threads
    # instead of one, whichever is larger.
    bound = np.maximum(1e-3, 10 * ref)
    if np.any(rel > bound):
        k = int(np.argmax(rel / bound))
        fail(f"{name}: step {k + 1}'s loss differs by {rel[k]:.3g} (relative), above "
             f"{bound[k]:.3g} (two threads' rounding drifts by {ref[k]:.3g})")
    if a[recall_key] != b[recall_key]:
        fail(f"{name}: validation {recall_key} {a[recall_key]} vs {b[recall_key]}")
    side = sidecar(os.path.join(ranks, "last.pt"))
    if side.get("world_size") != 2 or side.get("dist_backend") != "gloo":
        fail(f"{name}: the sidecar records world_size {side.get('world_size')}, "
             f"dist_backend {side.get('dist_backend')}")
    one = sidecar(os.path.join(single, "last.pt"))
    if one.get("world_size") != 1 or one.get("dist_backend") != "none":
        fail(f"{name}: the one-process sidecar records {one.get('world_size')}, "
             f"{one.get('dist_backend')}")


def h5_arrays(path):
    out = {}
    with h5py.File(path, "r") as h:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        h.visititems(visit)
    return out


def expect_error(cmd, words, timeout=120):
    p = run(cmd, expect=None, timeout=timeout)
    if p.returncode == 0:
        fail(f"{' '.join(cmd)}: succeeded, expected an error")
    for w in words:
        if w not in p.stderr:
            fail(f"{' '.join(cmd)}: the message does not say '{w}':\n{p.stderr}")
    log(f"refused: {p.stderr.strip().splitlines()[-1]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--stun", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    stun = a.stun
    work = a.work
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    city = os.path.join(work, "city")
    run([stun, "synth", "--preset", "tiny", "--out", city])
    W = lambda *p: os.path.join(work, *p)  # noqa: E731
    common = ["--data", city, "--preset", "tiny", "--epochs", "4", "--max-steps", "1"]
    one = ["--threads", "1"]
    two = ["--nproc", "2"]
    threads = ["--threads", "2"]  # the rounding reference

    # Training: one process against two ranks.
    runs = (("1", one), ("2", two), ("t", threads))
    for tag, extra in runs:
        run([stun, "train-teacher", *common, "--out", W("teacher" + tag), *extra])
    compare_training("teacher", W("teacher1"), W("teacher2"), "recall@1", W("teachert"))
    teacher = W("teacher1", "best.pt")
    for tag, extra in runs:
        run([stun, "train-student", *common, "--teacher", teacher, "--out", W("student" + tag),
             *extra])
        run([stun, "train-baseline", "--method", "btl", *common, "--out", W("btl" + tag),
             *extra])
    compare_training("student", W("student1"), W("student2"), "recall@1", W("studentt"))
    compare_training("btl", W("btl1"), W("btl2"), "recall@1", W("btlt"))

    # Embedding: the run files are equal.
    test = os.path.join(city, "structure", "synthcity_test.mat")
    models = ["--model", "teacher=" + teacher, "--model", "stun=" + W("student1", "best.pt")]
    for tag, extra in (("1", one), ("2", two)):
        run([stun, "embed", "--data", test, *models, "--block-rows", "64",
             "--out", W(f"run{tag}.h5"), *extra])
    r1, r2 = h5_arrays(W("run1.h5")), h5_arrays(W("run2.h5"))
    if sorted(r1) != sorted(r2):
        fail(f"the run files hold different arrays: {sorted(set(r1) ^ set(r2))}")
    for k, v in r1.items():
        if isinstance(v, np.ndarray) and not np.array_equal(v, r2[k]):
            fail(f"run file array {k} differs between one process and two ranks")
    log(f"embed: the two-rank run file's {len(r1)} arrays equal the one-process file's")

    # A rank killed mid-epoch: rank 0 stops within the timeout, naming it.
    out = W("killed")
    job = [stun, "train-teacher", "--data", city, "--preset", "tiny", "--epochs", "6",
           "--set", "early_stopping_patience=10", "--out", out, "--threads", "1", "--world-size", "2", "--dist-url",
           "tcp://127.0.0.1:29647", "--dist-timeout", "30"]
    ranks = [subprocess.Popen(job + ["--rank", str(r)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for r in (0, 1)]
    deadline = time.time() + 120
    while not os.path.exists(os.path.join(out, "curves.json")):  # the first epoch is saved
        if time.time() > deadline or any(p.poll() is not None for p in ranks):
            fail("the two-rank job did not finish its first epoch")
        time.sleep(0.1)
    time.sleep(0.5)  # into the second epoch's steps
    ranks[1].send_signal(signal.SIGKILL)
    killed = time.time()
    try:
        _, err0 = ranks[0].communicate(timeout=60)
    except subprocess.TimeoutExpired:
        ranks[0].kill()
        fail("rank 0 went on for 60 s after rank 1 was killed")
    ranks[1].communicate()
    waited = time.time() - killed
    if ranks[0].returncode == 0:
        fail("rank 0 succeeded with rank 1 killed")
    if "rank 1" not in err0 or "stopped" not in err0:
        fail(f"rank 0's message does not name rank 1:\n{err0}")
    if waited > 30:
        fail(f"rank 0 took {waited:.1f} s to stop, beyond the 30 s timeout")
    log(f"rank 1 killed: rank 0 stopped after {waited:.1f} s: {err0.strip().splitlines()[-1]}")
    run([stun, "train-teacher", "--data", city, "--preset", "tiny", "--epochs", "6",
         "--set", "early_stopping_patience=10", "--out", out, "--threads", "1", "--resume"])
    if len(curves(out)["loss"]) != 6:
        fail(f"--resume after the kill left {len(curves(out)['loss'])} epochs, expected 6")
    log("--resume after the kill trained to the last epoch")

    # Bad configurations.
    bad = [stun, "train-teacher", *common, "--out", W("bad")]
    expect_error(bad + ["--world-size", "0"], ["--world-size is 0"])
    expect_error(bad + ["--world-size", "2", "--rank", "2", "--dist-url", "tcp://127.0.0.1:1"],
                 ["--rank is 2", "outside 0..1"])
    expect_error(bad + ["--world-size", "2", "--rank", "1", "--dist-url",
                        "tcp://127.0.0.1:29648", "--dist-timeout", "2"],
                 ["cannot reach rank 0's rendezvous at 127.0.0.1:29648"])
    expect_error(bad + ["--world-size", "2", "--rank", "0", "--dist-url", "udp://x:1"],
                 ["expected tcp://HOST:PORT"])
    expect_error(bad + ["--nproc", "2", "--rank", "0"], ["--nproc starts the ranks itself"])
    env = dict(os.environ, WORLD_SIZE="2")
    env.pop("RANK", None)
    p = subprocess.run(bad, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                       timeout=60)
    if p.returncode == 0 or "needs this process's rank" not in p.stderr:
        fail(f"$WORLD_SIZE without a rank: {p.returncode}\n{p.stderr}")
    # The demo runs in one process: as a rank of a job it is refused.
    env = dict(os.environ, WORLD_SIZE="2", RANK="0")
    p = subprocess.run([stun, "demo", "--out", W("demo"), "--no-gui", "--preset", "tiny"], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=60)
    if p.returncode == 0 or "runs in one process" not in p.stderr or os.path.exists(W("demo")):
        fail(f"stun demo under WORLD_SIZE=2: exit {p.returncode}\n{p.stderr}")
    log("refused: stun demo as a rank")
    # Ranks started with different settings: both refuse, naming the field.
    mixed = [stun, "train-teacher", *common, "--out", W("mixed"), "--threads", "1",
             "--world-size", "2", "--dist-url", "tcp://127.0.0.1:29649", "--dist-timeout", "30"]
    procs = [subprocess.Popen(mixed + ["--rank", "0"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True),
             subprocess.Popen(mixed + ["--rank", "1", "--seed", "2"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)]
    for r, p in enumerate(procs):
        _, err = p.communicate(timeout=120)
        if p.returncode == 0 or "differ from rank 0's" not in err or '"seed": 2' not in err:
            fail(f"rank {r} with another seed: exit {p.returncode}\n{err}")
    log("refused: ranks with different seeds")
    log("PASS")


if __name__ == "__main__":
    main()
