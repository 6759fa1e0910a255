#!/usr/bin/python3
"""`stun embed` at Pittsburgh250k size: peak memory against the database's size.

Builds, once per size, a NetVLAD structure file whose database and queries
cycle through --images distinct small PNG images (so 250,000 database
entries need no 250,000 files), and a TorchScript model whose forward
returns (mu, sigma_sq) with D = Ds = --dim from a fixed random projection of
the pooled pixels (cheap, so the run is dominated by what `stun embed`
itself does: decoding, writing, ranking). Then runs

  stun embed --data STRUCT --model m=MODEL.pt --input-size 32 --out run.h5

for each database size and prints the wall time, the process's peak RSS,
the run file's size and the descriptors' own size (Ndb x (D + Ds) float32).
A `stun embed` that holds the database in memory needs at least that much;
one that streams it to the file stays near the queries' size.

  bench/embed_scale_bench.py --stun build/app/stun [--db 50000,250000 --queries 8000 --dim 2048]

Not part of the product: run with Debian's python3 (numpy, scipy, Pillow,
torch 1.13). Keeps its files in --work (default: a temporary folder).
"""

import argparse
import os
import subprocess
import tempfile

import numpy as np


def write_images(folder, count, rng):
    from PIL import Image

    os.makedirs(folder, exist_ok=True)
    names = []
    for i in range(count):
        name = "img/%05d.png" % i
        path = os.path.join(folder, name)
        if not os.path.exists(path):
            os.makedirs(os.path.dirname(path), exist_ok=True)
            base = rng.integers(0, 256, (6, 8, 3), dtype=np.uint8)
            img = Image.fromarray(base).resize((64, 48), Image.BILINEAR)
            img.save(path)
        names.append(name)
    return names


def write_structure(path, names, ndb, nq, rng):
    import scipy.io

    db = [names[i % len(names)] for i in range(ndb)]
    utm_db = np.stack([584000.0 + (np.arange(ndb) % 500) * 8.0,
                       4477000.0 + (np.arange(ndb) // 500) * 8.0])
    src = rng.integers(0, ndb, nq)
    q = [db[i] for i in src]
    utm_q = utm_db[:, src] + rng.normal(0.0, 2.0, (2, nq))

    def cells(items):
        c = np.empty((len(items), 1), dtype=object)
        for i, s in enumerate(items):
            c[i, 0] = s
        return c

    s = {"whichSet": "test", "dbImageFns": cells(db), "utmDb": utm_db, "qImageFns": cells(q),
         "utmQ": utm_q, "numImages": float(ndb), "numQueries": float(nq), "posDistThr": 25.0,
         "posDistSqThr": 625.0, "nonTrivPosDistSqThr": 100.0}
    scipy.io.savemat(path, {"dbStruct": s}, do_compression=False)


def write_model(path, dim):
    import torch

    class Projection(torch.nn.Module):
        def __init__(self):
            super().__init__()
            g = torch.Generator().manual_seed(3)
            self.w = torch.nn.Parameter(torch.randn(3 * 8 * 8, dim, generator=g))
            self.v = torch.nn.Parameter(0.1 * torch.randn(3 * 8 * 8, dim, generator=g))

        def forward(self, x):
            f = torch.nn.functional.adaptive_avg_pool2d(x, 8).flatten(1)
            mu = torch.nn.functional.normalize(f @ self.w, dim=1)
            return mu, torch.nn.functional.softplus(f @ self.v) + 1e-3

    torch.jit.save(torch.jit.script(Projection().eval()), path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stun", required=True)
    ap.add_argument("--db", default="50000,250000", help="database sizes, comma separated")
    ap.add_argument("--queries", type=int, default=8000)
    ap.add_argument("--dim", type=int, default=2048)
    ap.add_argument("--images", type=int, default=5000, help="distinct images cycled through")
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--work", help="folder for the files (default: a temporary one)")
    a = ap.parse_args()
    work = a.work or tempfile.mkdtemp(prefix="stun-embed-bench-")
    os.makedirs(work, exist_ok=True)
    rng = np.random.default_rng(1)
    names = write_images(os.path.join(work, "images"), a.images, rng)
    model = os.path.join(work, "projection_%d.pt" % a.dim)
    if not os.path.exists(model):
        write_model(model, a.dim)
    print("stun embed, TorchScript projection D = Ds = %d, %d queries, %d threads, %s"
          % (a.dim, a.queries, a.threads, a.stun))
    print("%10s %10s %12s %14s %16s" % ("database", "wall s", "peak RSS GB", "run file GB",
                                          "descriptors GB"))
    for ndb in [int(x) for x in a.db.split(",")]:
        struct = os.path.join(work, "scale_%d.mat" % ndb)
        if not os.path.exists(struct):
            write_structure(struct, names, ndb, a.queries, rng)
        out = os.path.join(work, "run_%d.h5" % ndb)
        if os.path.exists(out):
            os.remove(out)
        # A fresh child per size: ru_maxrss of RUSAGE_CHILDREN is the largest
        # child's, so each size runs in its own measuring process.
        cmd = [a.stun, "embed", "--data", struct, "--db-root", os.path.join(work, "images"),
               "--q-root", os.path.join(work, "images"), "--model", "m=" + model,
               "--input-size", "32", "--out", out, "--threads", str(a.threads)]
        probe = ("import resource, subprocess, sys, time\n"
                 "t = time.perf_counter()\n"
                 "r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL)\n"
                 "dt = time.perf_counter() - t\n"
                 "rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss\n"
                 "print(r.returncode, dt, rss)\n")
        res = subprocess.run(["/usr/bin/python3", "-c", probe] + cmd, capture_output=True,
                             text=True, check=True)
        code, wall, rss_kb = res.stdout.split()
        if int(code) != 0:
            raise SystemExit("stun embed failed (exit %s) for %d database images" % (code, ndb))
        desc = ndb * 2 * a.dim * 4 / 1e9
        print("%10d %10.1f %12.2f %14.2f %16.2f" % (ndb, float(wall), int(rss_kb) / 1e6,
                                                    os.path.getsize(out) / 1e9, desc),
              flush=True)
        os.remove(out)


if __name__ == "__main__":
    main()
