#!/usr/bin/env python3
"""Lays out an MSLS (Mapillary Street-Level Sequences) folder as the dataset ships.

Not part of the product: the test suite runs it with Debian's python3-numpy
and python3-scipy to make folders by the peer's conventions. Given a split's
NetVLAD structure file and its image folders, it writes

  OUT/train_val/<city>/{database,query}/
      images/<key>.jpg     the split's images (copied), keys as Mapillary's
                           22-character image keys
      postprocessed.csv    ,key,easting,northing,night,control_panel,
                           view_direction,unique_cluster
      raw.csv              ,key,lon,lat,ca,captured_at,pano
      seq_info.csv         ,key,sequence_key,frame_number
      subtask_index.csv    ,key,all,s2w,w2s,o2n,n2o,d2n,n2d

for each --city, every city with the same images and the same UTM positions
(so that ranking across cities would find false positives: a reader must keep
each query within its own city). The tables are written as pandas'
DataFrame.to_csv writes them: the index as an unnamed first column, booleans
as True/False, floats by repr. mapillary_sls's datasets/msls.py reads them with
pd.read_csv(..., index_col=0) and aligns the three tables by row.

--test-city NAME adds OUT/test/NAME/{database,query}/ with images/,
seq_info.csv and subtask_index.csv only (the test cities have no positions).

Panoramas: every --pano-every'th database image and query (from the second
one) has pano=True. Night: every fourth query. View direction cycles
Forward, Forward, Backward, Sideways. Sequences hold five frames.

  msls_writer.py STRUCT.mat DB_ROOT Q_ROOT OUT --city cph [--city sf]
      [--test-city miami] [--pano-every 7]
"""

import argparse
import os
import random
import shutil

import numpy as np
import scipy.io

ALPHABET = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_"
VIEWS = ["Forward", "Forward", "Backward", "Sideways"]


def load_struct(path):
    m = scipy.io.loadmat(path)["dbStruct"][0, 0]

    def names(key):
        return [str(np.asarray(c).ravel()[0]) for c in np.asarray(m[key]).ravel()]

    def positions(key):  # NetVLAD stores 2 x N
        u = np.asarray(m[key], dtype=np.float64)
        return u.T if u.shape[0] == 2 else u

    return names("dbImageFns"), positions("utmDb"), names("qImageFns"), positions("utmQ")


def cell(v):
    """One value as pandas' to_csv writes it."""
    if isinstance(v, (bool, np.bool_)):
        return "True" if v else "False"
    if isinstance(v, float):
        return repr(v)
    s = str(v)
    if any(c in s for c in ',"\n\r'):
        return '"' + s.replace('"', '""') + '"'
    return s


def write_table(path, columns, rows):
    with open(path, "w", newline="") as f:
        f.write("," + ",".join(columns) + "\n")
        for i, row in enumerate(rows):
            f.write(str(i) + "," + ",".join(cell(v) for v in row) + "\n")


def write_side(side_dir, names, root, utm, rng, pano_every, night_every, with_positions):
    os.makedirs(os.path.join(side_dir, "images"), exist_ok=True)
    keys = ["".join(rng.choice(ALPHABET) for _ in range(22)) for _ in names]
    for key, name in zip(keys, names):
        shutil.copyfile(os.path.join(root, name), os.path.join(side_dir, "images", key + ".jpg"))
    n = len(names)
    pano = [pano_every > 0 and i % pano_every == 1 for i in range(n)]
    night = [night_every > 0 and i % night_every == 3 for i in range(n)]
    seq = [(keys[i - i % 5], i % 5) for i in range(n)]
    write_table(os.path.join(side_dir, "seq_info.csv"), ["key", "sequence_key", "frame_number"],
                [(keys[i], seq[i][0], seq[i][1]) for i in range(n)])
    write_table(os.path.join(side_dir, "subtask_index.csv"),
                ["key", "all", "s2w", "w2s", "o2n", "n2o", "d2n", "n2d"],
                [(keys[i], True, False, False, False, False, night[i], False) for i in range(n)])
    if not with_positions:
        return
    write_table(os.path.join(side_dir, "raw.csv"),
                ["key", "lon", "lat", "ca", "captured_at", "pano"],
                [(keys[i], 12.5 + utm[i, 0] * 1e-5, 55.6 + utm[i, 1] * 1e-5,
                  float(rng.randrange(360)), 1500000000000 + 1000 * i, pano[i]) for i in range(n)])
    write_table(os.path.join(side_dir, "postprocessed.csv"),
                ["key", "easting", "northing", "night", "control_panel", "view_direction",
                 "unique_cluster"],
                [(keys[i], float(utm[i, 0]), float(utm[i, 1]), night[i], i % 9 == 5,
                  VIEWS[i % len(VIEWS)], i // 10) for i in range(n)])


def main():
    ap = argparse.ArgumentParser()
    for name in ("mat", "db_root", "q_root", "out"):
        ap.add_argument(name)
    ap.add_argument("--city", action="append", required=True)
    ap.add_argument("--test-city")
    ap.add_argument("--pano-every", type=int, default=7)
    a = ap.parse_args()
    db_names, utm_db, q_names, utm_q = load_struct(a.mat)
    rng = random.Random(7)
    for city in a.city:
        base = os.path.join(a.out, "train_val", city)
        write_side(os.path.join(base, "database"), db_names, a.db_root, utm_db, rng,
                   a.pano_every, 0, True)
        write_side(os.path.join(base, "query"), q_names, a.q_root, utm_q, rng, a.pano_every, 4,
                   True)
    if a.test_city:
        base = os.path.join(a.out, "test", a.test_city)
        write_side(os.path.join(base, "database"), db_names, a.db_root, utm_db, rng, 0, 0, False)
        write_side(os.path.join(base, "query"), q_names, a.q_root, utm_q, rng, 0, 4, False)


if __name__ == "__main__":
    main()
