#!/usr/bin/python3
"""The whole `stun eval` process against faiss's exact kNN alone, in one run.

Writes random unit descriptors (.npy, float32) and UTM positions of the given
size, then alternates, best of --rounds:

  * `stun eval --db-mu --q-mu --db-utm --q-utm [--q-sigma-sq]` as a process
    (start-up, reading the files, kNN, positives, every metric, the report);
  * faiss.IndexFlatL2 (add + search, K = 10) on the same arrays, already in
    memory, in this process: the kNN alone;
  * `stun --version`, the process start-up alone.

Both use the same thread count. Needs python3-faiss (scripts/setup.sh
--bench). Prints the times and the ratio of the whole stun process to faiss.

  bench/eval_process_bench.py --stun build/app/stun [--db 10000 --queries 7000 --dim 2048]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stun", required=True)
    ap.add_argument("--db", type=int, default=10000)
    ap.add_argument("--queries", type=int, default=7000)
    ap.add_argument("--dim", type=int, default=2048)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--work", help="folder for the .npy files (default: a temporary one)")
    a = ap.parse_args()
    try:
        import faiss
    except ImportError:
        sys.exit("eval_process_bench: needs faiss (apt install python3-faiss, or "
                 "scripts/setup.sh --bench)")
    faiss.omp_set_num_threads(a.threads)

    work = a.work or tempfile.mkdtemp(prefix="stun-eval-bench-")
    os.makedirs(work, exist_ok=True)
    rng = np.random.default_rng(1)
    db = rng.standard_normal((a.db, a.dim), dtype=np.float32)
    db /= np.linalg.norm(db, axis=1, keepdims=True)
    src = rng.integers(0, a.db, a.queries)
    q = db[src] + 0.03 * rng.standard_normal((a.queries, a.dim), dtype=np.float32)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q = q.astype(np.float32)
    utm_db = rng.uniform(0, 4000, (a.db, 2)) + [584000.0, 4477000.0]
    utm_q = utm_db[src] + rng.normal(0, 3, (a.queries, 2))
    qv = rng.uniform(0.01, 0.1, (a.queries, 1)).astype(np.float32)
    files = {}
    for name, arr in (("db", db), ("q", q), ("db_utm", utm_db), ("q_utm", utm_q), ("qv", qv)):
        files[name] = os.path.join(work, name + ".npy")
        np.save(files[name], arr)

    cmd = [a.stun, "eval", "--db-mu", files["db"], "--q-mu", files["q"], "--db-utm",
           files["db_utm"], "--q-utm", files["q_utm"], "--q-sigma-sq", files["qv"],
           "--threads", str(a.threads)]
    best = {"stun eval (process)": 1e30, "faiss IndexFlatL2 kNN": 1e30,
            "stun --version (start-up)": 1e30}
    for r in range(a.rounds):
        t = time.perf_counter()
        p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        el = time.perf_counter() - t
        if p.returncode != 0:
            sys.exit("stun eval failed: " + p.stderr.decode()[-500:])
        best["stun eval (process)"] = min(best["stun eval (process)"], el)

        t = time.perf_counter()
        index = faiss.IndexFlatL2(a.dim)
        index.add(db)
        index.search(q, 10)
        best["faiss IndexFlatL2 kNN"] = min(best["faiss IndexFlatL2 kNN"],
                                            time.perf_counter() - t)
        del index

        t = time.perf_counter()
        subprocess.run([a.stun, "--version"], stdout=subprocess.DEVNULL, check=True)
        best["stun --version (start-up)"] = min(best["stun --version (start-up)"],
                                                time.perf_counter() - t)
    print(f"whole stun eval process vs faiss kNN: {a.db} database x {a.queries} queries x "
          f"{a.dim} dims, {a.threads} threads, best of {a.rounds} (alternating)")
    for k, v in best.items():
        print(f"  {k:28s} {v:8.3f} s")
    ratio = best["stun eval (process)"] / best["faiss IndexFlatL2 kNN"]
    print(f"  stun eval / faiss kNN        {ratio:8.2f}x")


if __name__ == "__main__":
    main()
