#!/usr/bin/env python3
"""Writes a result pickle the way the released STUN evaluation's test phase does.

Not part of the product: the test suite runs it with Debian's python3-numpy
and python3-scipy to make files by the peer's own code path. Given a split's
NetVLAD structure file and descriptors, it computes, as STUN's dataset and
test code do:
  - the positives per query: database images within sqrt(nonTrivPosDistSqThr)
    of the query on UTM (scikit-learn's radius_neighbors semantics, <=);
  - the queries with at least one positive (the others are culled);
  - faiss IndexFlatL2's top-10 of the culled set: int64 indices, float32
    squared L2, ascending;
and pickle.dumps nine objects one after another into one file:
  mu_q, mu_db, sigma_q, sigma_db, preds, dists, gt, whole_mu, whole_var.

  stun_pickle_writer.py STRUCT.mat DB_MU.npy Q_MU.npy DB_VAR.npy Q_VAR.npy OUT
      [--protocol 5] [--numpy2-names] [--fortran]

--numpy2-names writes numpy._core.* module names as NumPy 2 does (by
re-homing NumPy 1's reconstruction functions before pickling). --fortran
stores mu_db in Fortran order. Other modes write damaged files for the
reader's tests:
  --evil       a first object whose REDUCE calls posix.system
  --dict-first a dict instead of mu_q
"""

import argparse
import pickle
import sys

import numpy as np
import scipy.io


def load_struct(path):
    m = scipy.io.loadmat(path)["dbStruct"][0, 0]
    def positions(key):  # NetVLAD stores 2 x N
        u = np.asarray(m[key], dtype=np.float64)
        return u.T if u.shape[0] == 2 else u
    utm_db, utm_q = positions("utmDb"), positions("utmQ")
    thr = float(np.asarray(m["nonTrivPosDistSqThr"]).ravel()[0])
    return utm_db, utm_q, thr


def rehome_numpy2():
    import numpy.core.multiarray as ma
    import numpy.core.numeric as nu
    sys.modules["numpy._core"] = sys.modules["numpy.core"]
    sys.modules["numpy._core.multiarray"] = ma
    sys.modules["numpy._core.numeric"] = nu
    ma._reconstruct.__module__ = "numpy._core.multiarray"
    nu._frombuffer.__module__ = "numpy._core.numeric"


class Evil:
    def __reduce__(self):
        import os
        return (os.system, ("echo never run",))


def main():
    ap = argparse.ArgumentParser()
    for name in ("mat", "db_mu", "q_mu", "db_var", "q_var", "out"):
        ap.add_argument(name)
    ap.add_argument("--protocol", type=int, default=pickle.HIGHEST_PROTOCOL)
    ap.add_argument("--numpy2-names", action="store_true")
    ap.add_argument("--fortran", action="store_true")
    ap.add_argument("--evil", action="store_true")
    ap.add_argument("--dict-first", action="store_true")
    a = ap.parse_args()
    if a.numpy2_names:
        rehome_numpy2()
    utm_db, utm_q, thr = load_struct(a.mat)
    db_mu, q_mu = np.load(a.db_mu), np.load(a.q_mu)
    db_var, q_var = np.load(a.db_var), np.load(a.q_var)
    d2 = ((utm_q[:, None, :] - utm_db[None, :, :]) ** 2).sum(-1)
    radius = thr ** 0.5
    positives = [np.nonzero(np.sqrt(row) <= radius)[0].astype(np.int64) for row in d2]
    valid = np.array([len(p) > 0 for p in positives])
    gt = np.empty(int(valid.sum()), dtype=object)
    for i, p in enumerate([p for p, v in zip(positives, valid) if v]):
        gt[i] = p
    mu_q, sigma_q = q_mu[valid], q_var[valid]
    # faiss IndexFlatL2: squared L2 in float32, ascending.
    dd = ((mu_q[:, None, :].astype(np.float64) - db_mu[None, :, :]) ** 2).sum(-1)
    preds = np.argsort(dd, axis=1, kind="stable")[:, :10].astype(np.int64)
    dists = np.take_along_axis(dd, preds, axis=1).astype(np.float32)
    whole_mu = np.concatenate([db_mu, q_mu]).astype(np.float32)
    whole_var = np.concatenate([db_var, q_var]).astype(np.float32)
    mu_db = np.asfortranarray(db_mu) if a.fortran else db_mu
    objects = [mu_q, mu_db, sigma_q, db_var, preds, dists, gt, whole_mu, whole_var]
    if a.dict_first:
        objects[0] = {"mu_q": mu_q}
    with open(a.out, "wb") as handle:
        if a.evil:
            pickle.dump(Evil(), handle, protocol=a.protocol)
        for obj in objects:
            pickle.dump(obj, handle, protocol=a.protocol)
    print(f"{int(valid.sum())} of {len(valid)} queries with a positive")
    return 0


if __name__ == "__main__":
    sys.exit(main())
