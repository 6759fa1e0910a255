#!/usr/bin/env python3
"""Writes a NetVLAD structure file in the shapes of Tokyo 24/7's and Pittsburgh250k's.

Not part of the product: the test suite runs it with Debian's python3-scipy.
NetVLAD's MATLAB code saves one struct `dbStruct` (datasets/dbTokyo247.m,
dbPitts.m) with, in order:

  whichSet             char row ('test')
  dbImageFns           cell, Ndb x 1, of char rows
  utmDb                double, 2 x Ndb (easting; northing)
  qImageFns            cell, Nq x 1
  utmQ                 double, 2 x Nq
  numImages            double scalar (Ndb)
  numQueries           double scalar (Nq)
  posDistThr           25
  posDistSqThr         625
  nonTrivPosDistSqThr  100

Tokyo 24/7's database images are Google Street View .png files in folders
named by easting (03814/...); its queries are .jpg. Pittsburgh250k's are
.jpg in 000/ ... 010/ folders, queries under queries_real/. This script takes
the names and positions of an existing split's structure file (the tiny
synthetic city in the tests) and rewrites them in that form:

  netvlad_struct_writer.py SOURCE.mat OUT.mat --kind tokyo247|pitts250k

For tokyo247 every database name becomes <folder>/<stem>.png (the test
converts the images); for pitts250k names keep .jpg under 000/ and
queries_real/000/.
"""

import argparse
import os

import numpy as np
import scipy.io


def load(path):
    m = scipy.io.loadmat(path)["dbStruct"][0, 0]

    def names(key):
        return [str(np.asarray(c).ravel()[0]) for c in np.asarray(m[key]).ravel()]

    def utm(key):
        u = np.asarray(m[key], dtype=np.float64)
        return u if u.shape[0] == 2 else u.T

    return names("dbImageFns"), utm("utmDb"), names("qImageFns"), utm("utmQ")


def cell_column(items):
    c = np.empty((len(items), 1), dtype=object)
    for i, s in enumerate(items):
        c[i, 0] = s
    return c


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("source")
    ap.add_argument("out")
    ap.add_argument("--kind", choices=["tokyo247", "pitts250k"], required=True)
    a = ap.parse_args()
    db, utm_db, q, utm_q = load(a.source)
    if a.kind == "tokyo247":
        db = [os.path.splitext(n)[0] + ".png" for n in db]
    else:
        db = ["000/" + os.path.basename(n) for n in db]
        q = ["queries_real/000/" + os.path.basename(n) for n in q]
    s = {
        "whichSet": "test",
        "dbImageFns": cell_column(db),
        "utmDb": utm_db,
        "qImageFns": cell_column(q),
        "utmQ": utm_q,
        "numImages": float(len(db)),
        "numQueries": float(len(q)),
        "posDistThr": 25.0,
        "posDistSqThr": 625.0,
        "nonTrivPosDistSqThr": 100.0,
    }
    scipy.io.savemat(a.out, {"dbStruct": s}, format="5", oned_as="column")


if __name__ == "__main__":
    main()
