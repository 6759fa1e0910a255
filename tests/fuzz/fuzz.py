#!/usr/bin/env python3
"""Seeded mutation fuzzing of every file reader `stun` has.

Not part of the product: the test suite runs a short fixed-seed subset
(ctest's fuzz/readers); a person runs the long mode. It needs Debian's
python3-numpy, python3-scipy, python3-h5py and python3-torch (setup.sh
installs them all).

  fuzz.py --stun BUILD/app/stun --helper BUILD/tests/fuzz/fuzz_mat73 --work DIR [--iterations N] [--seed S]
          [--formats npy,mat5,...] [--jobs J] [--keep]

It first makes one valid seed file per format with the project's own
writers (stun synth, stun train-teacher, stun embed) and the peers' (numpy,
scipy, h5py, torch), then derives N mutants per format from the seed:

  truncate   cut at a random offset
  flip       1 to 16 random bits flipped
  bytes      1 to 8 random bytes overwritten
  huge       a 4- or 8-byte word set to 0x7fffffff, 0xffffffff, 2^63 or -1
  splice     a random block of the file copied over another

Mutations land in the first or last 4 KB (headers, zip directories, HDF5
superblocks) half of the time. Besides the random mutants, crafted files
probe what random bytes rarely reach: .mat cells and structs nested
100,000 deep, a cell declaring 2^31 - 1 entries, a .mat cut at 200 bytes,
pickles and JSON nested 100,000 deep, an .npy declaring 2^40 rows, a
TorchScript file and a checkpoint whose tensor records are cut in half
inside a consistent zip, a run file whose dataset is an HDF5 external link,
structure files naming images outside their roots or an empty name, and a
JPEG cut before its end. Every crafted file but the deep pickles (legal)
and the deep sidecar (an unknown key is harmless) must be refused.

Each mutant is read by the stun commands that read that format (stun info,
and for some stun embed), each in a fresh folder, under a 2 GB address-space
limit and a 150 s timeout. A run fails when any of them

  - dies on a signal (a crash) or runs out of time (a hang),
  - exits with a code other than 0 (accepted) or 1 (refused),
  - refuses without naming the file in its message, or accepts a crafted
    file it must refuse,
  - lets the HDF5 library's own error stack through to the terminal,
  - leaves an output or a temporary file behind after refusing, or a
    temporary file after accepting.

Failing mutants are kept in DIR/failures/. The summary prints, per format,
the mutants tried, accepted, refused and failed.
"""

import argparse
import concurrent.futures
import io
import json
import os
import random
import resource
import shutil
import struct
import subprocess
import sys
import time
import zipfile

MEMORY_LIMIT = 2 << 30
TIMEOUT_S = 150  # above the 60 s the run-file reader gives HDF5 in its child
FORMATS = ["npy", "mat5", "mat5u", "mat73", "run", "checkpoint", "sidecar", "torchsave",
           "torchscript", "pickle", "jpeg", "png", "csv"]


def log(msg):
    print(msg, flush=True)


# ---------------------------------------------------------------------------
# Seeds.

def run_ok(cmd, cwd=None):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit("seed command failed: %s\n%s%s" % (" ".join(cmd), r.stdout, r.stderr))
    return r


def build_seeds(stun, helper, work, tests_dir):
    """One valid file per format, all under WORK/seeds."""
    seeds = os.path.join(work, "seeds")
    if os.path.isfile(os.path.join(seeds, "done")):
        return seeds
    shutil.rmtree(seeds, ignore_errors=True)
    os.makedirs(seeds)
    import numpy as np
    import scipy.io
    import h5py
    import torch

    city = os.path.join(seeds, "city")
    run_ok([stun, "synth", "--out", city, "--preset", "tiny", "--db", "40", "--queries", "12",
            "--size", "64"])
    struct_test = os.path.join(city, "structure", "synthcity_test.mat")
    teacher = os.path.join(seeds, "teacher")
    run_ok([stun, "train-teacher", "--data", os.path.join(city, "structure"), "--out", teacher,
            "--preset", "tiny", "--set", "epochs=1", "--threads", "1"])
    run_ok([stun, "embed", "--data", struct_test, "--model", "teacher=" + teacher + "/best.pt",
            "--out", os.path.join(seeds, "run.h5"), "--threads", "1"])
    shutil.copy(os.path.join(teacher, "best.pt"), os.path.join(seeds, "checkpoint.pt"))
    shutil.copy(os.path.join(teacher, "best.pt.json"), os.path.join(seeds, "checkpoint.pt.json"))
    shutil.copy(struct_test, os.path.join(seeds, "mat5.mat"))

    rng = np.random.default_rng(1)
    np.save(os.path.join(seeds, "npy.npy"), rng.standard_normal((20, 8)).astype(np.float32))

    # The same dbStruct uncompressed, as scipy (and MATLAB's -v6) writes it.
    m = scipy.io.loadmat(struct_test, squeeze_me=False)
    scipy.io.savemat(os.path.join(seeds, "mat5u.mat"), {"dbStruct": m["dbStruct"]},
                     do_compression=False)
    run_ok([helper, struct_test, os.path.join(seeds, "mat73.mat")])

    # torch.save of a small dict, and a TorchScript model with a forward.
    torch.manual_seed(1)
    torch.save({"epoch": 3, "state_dict": {"w": torch.randn(4, 3), "b": torch.randn(4)}},
               os.path.join(seeds, "torchsave.pth"))

    class Tiny(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.fc = torch.nn.Linear(3, 8)

        def forward(self, x):
            f = torch.nn.functional.adaptive_avg_pool2d(x, 1).flatten(1)
            return torch.nn.functional.normalize(self.fc(f), p=2.0, dim=1)

    torch.jit.save(torch.jit.script(Tiny()), os.path.join(seeds, "torchscript.pt"))

    import pickle
    with open(os.path.join(seeds, "pickle.pickle"), "wb") as f:
        for shape in [(6, 8), (10, 8), (6, 1)]:
            f.write(pickle.dumps(rng.standard_normal(shape).astype(np.float32), protocol=4))

    q0 = sorted(os.listdir(os.path.join(city, "queries", "test")))[0]
    shutil.copy(os.path.join(city, "queries", "test", q0), os.path.join(seeds, "jpeg.jpg"))
    png = os.path.join(seeds, "png.png")
    run_ok([helper, "--png", os.path.join(seeds, "jpeg.jpg"), png])

    msls = os.path.join(seeds, "msls")
    run_ok([sys.executable, os.path.join(tests_dir, "python", "msls_writer.py"), struct_test,
            os.path.join(city, "database"), os.path.join(city, "queries"), msls,
            "--city", "cph"])
    open(os.path.join(seeds, "done"), "w").close()
    return seeds


# ---------------------------------------------------------------------------
# Mutations.

def mutate(data, rng):
    data = bytearray(data)
    n = len(data)
    if n == 0:
        return bytes(data), "empty"

    def pos(width=1):
        if rng.random() < 0.5 and n > 8192:
            base = rng.randrange(0, 4096) if rng.random() < 0.5 else n - 4096 + rng.randrange(0, 4096)
        else:
            base = rng.randrange(0, n)
        return max(0, min(base, n - width))

    kind = rng.choice(["truncate", "flip", "flip", "bytes", "huge", "splice"])
    if kind == "truncate":
        cut = pos()
        return bytes(data[:cut]), "truncate@%d" % cut
    if kind == "flip":
        where = []
        for _ in range(rng.randint(1, 16)):
            p = pos()
            data[p] ^= 1 << rng.randrange(8)
            where.append(p)
        return bytes(data), "flip@" + ",".join(map(str, where[:4]))
    if kind == "bytes":
        where = []
        for _ in range(rng.randint(1, 8)):
            p = pos()
            data[p] = rng.randrange(256)
            where.append(p)
        return bytes(data), "bytes@" + ",".join(map(str, where[:4]))
    if kind == "huge":
        width = rng.choice([4, 8])
        p = pos(width)
        value = rng.choice([0x7FFFFFFF, 0xFFFFFFFF, 0x80000000]) if width == 4 else rng.choice(
            [1 << 63, (1 << 64) - 1, 1 << 40])
        data[p:p + width] = value.to_bytes(width, rng.choice(["little", "big"]))
        return bytes(data), "huge%d@%d" % (width, p)
    length = rng.randint(1, min(4096, n))
    src, dst = rng.randrange(0, n - length + 1), rng.randrange(0, n - length + 1)
    data[dst:dst + length] = data[src:src + length]
    return bytes(data), "splice %d->%d x%d" % (src, dst, length)


def mutate_json(text, rng):
    """Sidecars: half byte mutations, half well-formed JSON with a bad value."""
    if rng.random() < 0.5:
        return mutate(text, rng)
    doc = json.loads(text)
    keys = list(doc.keys())
    key = rng.choice(keys)
    bad = rng.choice([1e9, -1, "256", None, [], {}, 1e308, -1e308, 0, "nope", 99, 2 ** 40])
    if rng.random() < 0.2:
        del doc[key]
        return json.dumps(doc).encode(), "delete %s" % key
    doc[key] = bad
    return json.dumps(doc).encode(), "%s=%r" % (key, bad)


# ---------------------------------------------------------------------------
# Crafted files.

def mat_header():
    text = b"MATLAB 5.0 MAT-file, crafted by stun's fuzz suite"
    return text.ljust(116, b" ") + b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"


def pad8(b):
    return b + b"\0" * ((8 - len(b) % 8) % 8)


def mat_element(dtype, payload):
    return struct.pack("<II", dtype, len(payload)) + pad8(payload)


def mat_small_int32(value):
    """A small data element (type and size share the tag), as MATLAB writes field name lengths."""
    return struct.pack("<Ii", (4 << 16) | 5, value)


def mat_matrix(cls, dims, name, content):
    """A miMATRIX element: flags, dimensions, name, then its content."""
    body = (mat_element(6, struct.pack("<II", cls, 0)) +
            mat_element(5, struct.pack("<%di" % len(dims), *dims)) +
            mat_element(1, name.encode()) + content)
    return struct.pack("<II", 14, len(body)) + body


def mat_char(text):
    return mat_matrix(4, [1, len(text)], "", mat_element(4, text.encode("utf-16-le")))


def mat_double(values, rows, cols):
    return mat_matrix(6, [rows, cols], "", mat_element(9, struct.pack("<%dd" % len(values), *values)))


def mat_struct(name, fields, values):
    longest = 32
    names = b"".join(f.encode().ljust(longest, b"\0") for f in fields)
    content = mat_small_int32(longest) + mat_element(1, names) + b"".join(values)
    return mat_matrix(2, [1, 1], name, content)


def mat_deep(depth, cls):
    """A cell (cls 1) or struct (cls 2) nested DEPTH deep, written outside in."""
    inner = mat_double([1.0], 1, 1)
    field = mat_small_int32(32) + mat_element(1, b"x".ljust(32, b"\0"))
    fixed = (mat_element(6, struct.pack("<II", cls, 0)) + mat_element(5, struct.pack("<2i", 1, 1)) +
             mat_element(1, b""))
    if cls == 2:
        fixed += field
    sizes = [len(inner)]
    for _ in range(depth):
        sizes.append(8 + len(fixed) + sizes[-1])
    out = io.BytesIO()
    for level in range(depth, 0, -1):
        out.write(struct.pack("<II", 14, sizes[level] - 8))
        out.write(fixed)
    out.write(inner)
    return out.getvalue()


def crafted_db_struct(q_cell_dims=None, whichset=None, db_names=None):
    fields = ["whichSet", "dbImageFns", "utmDb", "qImageFns", "utmQ", "numImages", "numQueries",
              "posDistThr", "posDistSqThr", "nonTrivPosDistSqThr"]
    db = db_names or ["a.jpg", "b.jpg"]
    qs = ["q.jpg"]
    names_cell = lambda items, dims: mat_matrix(1, dims, "", b"".join(mat_char(s) for s in items))
    values = [whichset if whichset is not None else mat_char("test"),
              names_cell(db, [len(db), 1]),
              mat_double([0.0] * (2 * len(db)), 2, len(db)),
              names_cell(qs, q_cell_dims or [len(qs), 1]),
              mat_double([0.0, 0.0], 2, 1),
              mat_double([float(len(db))], 1, 1), mat_double([1.0], 1, 1),
              mat_double([25.0], 1, 1), mat_double([625.0], 1, 1), mat_double([100.0], 1, 1)]
    return mat_header() + mat_struct("dbStruct", fields, values)


def zip_with_cut_records(src, dst):
    """TorchScript: every tensor record (.../data/N) cut in half; the zip stays consistent."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            parts = info.filename.split("/")
            if len(parts) >= 3 and parts[-2] == "data" and parts[-1].isdigit():
                data = data[:len(data) // 2]
            zout.writestr(info.filename, data)


def crafted(seeds, out_dir):
    """(format, name, file, must_refuse) for the files random mutation rarely makes."""
    import numpy as np
    import h5py
    os.makedirs(out_dir, exist_ok=True)
    cases = []

    def add(fmt, name, data=None, path=None, must_refuse=True):
        p = path or os.path.join(out_dir, name)
        if data is not None:
            with open(p, "wb") as f:
                f.write(data)
        cases.append((fmt, name, p, must_refuse))

    mat = open(os.path.join(seeds, "mat5.mat"), "rb").read()
    add("mat5", "cut_at_200.mat", mat[:200])
    add("mat5u", "cells_100000_deep.mat", mat_header() + mat_deep(100000, 1))
    add("mat5u", "structs_100000_deep.mat", mat_header() + mat_deep(100000, 2))
    add("mat5u", "whichset_cells_100000_deep.mat",
        crafted_db_struct(whichset=mat_deep(100000, 1)))
    add("mat5u", "qimagefns_2e31_cells.mat", crafted_db_struct(q_cell_dims=[2 ** 31 - 1, 1]))
    add("mat5u", "qimagefns_2e31_squared.mat",
        crafted_db_struct(q_cell_dims=[2 ** 31 - 1, 2 ** 31 - 1]))
    # Lists (EMPTY_LIST, then APPEND into the one below) and tuples (MARK ...
    # TUPLE) nested 100,000 deep: legal pickles, to be read without recursion.
    add("pickle", "lists_100000_deep.pickle",
        b"\x80\x04" + b"]" * 100000 + b"a" * 99999 + b".", must_refuse=False)
    add("pickle", "tuples_100000_deep.pickle",
        b"\x80\x04" + b"(" * 100000 + b"t" * 100000 + b".", must_refuse=False)
    side = json.load(open(os.path.join(seeds, "checkpoint.pt.json")))
    add("sidecar", "deep.pt.json",
        (json.dumps(side)[:-1] + ', "x": ' + "[" * 100000 + "]" * 100000 + "}").encode(),
        must_refuse=False)  # an unknown key, however deep, is harmless
    shutil.copy(os.path.join(seeds, "checkpoint.pt"), os.path.join(out_dir, "deep.pt"))
    add("npy", "rows_2e40.npy",
        b"\x93NUMPY\x01\x00" + struct.pack("<H", 118) +
        b"{'descr': '<f4', 'fortran_order': False, 'shape': (1099511627776, 8), }".ljust(117) +
        b"\n" + b"\0" * 64)
    cut = os.path.join(out_dir, "records_cut_in_half.pt")
    zip_with_cut_records(os.path.join(seeds, "torchscript.pt"), cut)
    add("torchscript", "records_cut_in_half.pt", path=cut)
    cut = os.path.join(out_dir, "checkpoint_records_cut.pt")
    zip_with_cut_records(os.path.join(seeds, "checkpoint.pt"), cut)
    shutil.copy(os.path.join(seeds, "checkpoint.pt.json"), cut + ".json")
    add("checkpoint", "checkpoint_records_cut.pt", path=cut)

    # A run file whose query positions are an external link to another file.
    ext = os.path.join(out_dir, "external_link.h5")
    shutil.copy(os.path.join(seeds, "run.h5"), ext)
    with h5py.File(os.path.join(out_dir, "elsewhere.h5"), "w") as f:
        f["q_utm"] = np.zeros((8, 2))
    with h5py.File(ext, "r+") as f:
        del f["dataset/q_utm"]
        f["dataset/q_utm"] = h5py.ExternalLink("elsewhere.h5", "/q_utm")
    add("run", "external_link.h5", path=ext)

    # Structure files naming images outside their roots.
    import scipy.io
    for label, name in [("parent", "../../outside.jpg"), ("absolute", "/etc/hostname")]:
        m = scipy.io.loadmat(os.path.join(seeds, "mat5.mat"), squeeze_me=False)
        m["dbStruct"][0, 0]["dbImageFns"][0, 0] = np.array([name])
        p = os.path.join(out_dir, "synthcity_%s.mat" % label)
        scipy.io.savemat(p, {"dbStruct": m["dbStruct"]})
        add("names", "synthcity_%s.mat" % label, path=p)
    m = scipy.io.loadmat(os.path.join(seeds, "mat5.mat"), squeeze_me=False)
    m["dbStruct"][0, 0]["qImageFns"][1, 0] = np.array([""])
    p = os.path.join(out_dir, "synthcity_empty_name.mat")
    scipy.io.savemat(p, {"dbStruct": m["dbStruct"]})
    add("names", "synthcity_empty_name.mat", path=p)

    # A JPEG cut short: libjpeg decodes it with only a warning.
    jpeg = open(os.path.join(seeds, "jpeg.jpg"), "rb").read()
    add("jpeg", "cut_before_end.jpg", jpeg[:len(jpeg) * 2 // 3])
    return cases


# ---------------------------------------------------------------------------
# Running one mutant.

def limits():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def commands(fmt, path, seeds, use_embed):
    """The stun commands that read FMT, each as (argv, expected output)."""
    city = os.path.join(seeds, "city")
    db_root = os.path.join(city, "database")
    q_root = os.path.join(city, "queries")
    ckpt = os.path.join(seeds, "checkpoint.pt")
    info = [(["info", path], None)]
    embed_data = (["embed", "--data", path, "--db-root", db_root, "--q-root", q_root, "--model",
                   "t=" + ckpt, "--out", "out.h5", "--threads", "1"], "out.h5")
    if fmt in ("mat5", "mat5u", "mat73"):
        return info + ([embed_data] if use_embed else [])
    if fmt == "names":  # read by stun info without complaint; refused where images are opened
        return [embed_data]
    if fmt in ("checkpoint", "sidecar", "torchscript"):
        model = path[:-5] if fmt == "sidecar" else path
        out = info if fmt != "sidecar" else [(["info", model], None)]
        if use_embed:
            out.append((["embed", "--data", os.path.join(city, "structure", "synthcity_test.mat"),
                         "--model", "m=" + model, "--out", "out.h5", "--threads", "1"], "out.h5"))
        return out
    if fmt == "run":
        return info + [(["eval", path, "--out", "again.h5"], "again.h5")]
    if fmt == "csv":
        msls = path
        for _ in range(4):  # msls/train_val/<city>/<side>/<table>.csv
            msls = os.path.dirname(msls)
        return [(["info", msls], None)]
    return info


def run_command(stun, argv, cwd):
    t0 = time.time()
    try:
        r = subprocess.run([stun] + argv, cwd=cwd, capture_output=True, preexec_fn=limits,
                           timeout=TIMEOUT_S)
        return r.returncode, r.stderr.decode(errors="replace"), time.time() - t0
    except subprocess.TimeoutExpired:
        return "timeout", "", time.time() - t0


def snapshot(folder):
    out = set()
    for root, _, files in os.walk(folder):
        for f in files:
            out.add(os.path.relpath(os.path.join(root, f), folder))
    return out


def check_mutant(stun, fmt, label, path, seeds, use_embed, must_refuse=False):
    """Runs every reader of FMT on PATH; returns (outcome, problems)."""
    folder = os.path.dirname(path)
    problems = []
    accepted = True
    for argv, output in commands(fmt, path, seeds, use_embed):
        before = snapshot(folder)
        rc, err, seconds = run_command(stun, argv, folder)
        after = snapshot(folder)
        new = sorted(after - before)
        cmd = "stun " + argv[0]
        if rc == "timeout":
            problems.append("%s: hang (no exit in %d s)" % (cmd, TIMEOUT_S))
        elif rc < 0:
            problems.append("%s: crash (signal %d)" % (cmd, -rc))
        elif rc not in (0, 1):
            problems.append("%s: exit %d: %s" % (cmd, rc, err.strip()[-300:]))
        if "HDF5-DIAG" in err or "infinite loop" in err:
            problems.append("%s: the HDF5 library's own messages leak: %s" % (cmd, err.strip()[-200:]))
        if rc == 1:
            accepted = False
            named = os.path.basename(path) in err or (fmt == "sidecar" and ".json" in err) or (
                fmt == "csv" and ".csv" in err) or (
                # a name the mutation changed: the message names the missing image
                fmt.startswith("mat") and argv[0] == "embed" and "image file not found" in err)
            if not named:
                problems.append("%s: refused without naming the file: %s" % (cmd, err.strip()[-300:]))
            if new:
                problems.append("%s: refused but left %s" % (cmd, ", ".join(new)))
        elif rc == 0:
            if must_refuse:
                problems.append("%s: accepted a file it must refuse" % cmd)
            temps = [f for f in new if ".tmp" in f]
            if temps:
                problems.append("%s: left temporaries %s" % (cmd, ", ".join(temps)))
        for f in new:
            p = os.path.join(folder, f)
            if os.path.isfile(p):
                os.remove(p)
    return ("accepted" if accepted else "refused"), problems


def prepare(fmt, seeds, folder, rng):
    """Writes one random mutant of FMT into FOLDER; returns (path, label)."""
    os.makedirs(folder)
    if fmt == "sidecar":
        shutil.copy(os.path.join(seeds, "checkpoint.pt"), os.path.join(folder, "m.pt"))
        text = open(os.path.join(seeds, "checkpoint.pt.json"), "rb").read()
        data, label = mutate_json(text, rng)
        path = os.path.join(folder, "m.pt.json")
    elif fmt == "csv":
        dst = os.path.join(folder, "msls")
        shutil.copytree(os.path.join(seeds, "msls"), dst, symlinks=True)
        side = rng.choice(["database", "query"])
        table = rng.choice(["postprocessed.csv", "raw.csv", "seq_info.csv"])
        path = os.path.join(dst, "train_val", "cph", side, table)
        data, label = mutate(open(path, "rb").read(), rng)
        label = "%s/%s %s" % (side, table, label)
        if os.path.islink(path):
            os.remove(path)
    else:
        seed = [f for f in os.listdir(seeds) if f.startswith(fmt + ".")][0]
        data, label = mutate(open(os.path.join(seeds, seed), "rb").read(), rng)
        path = os.path.join(folder, "m" + os.path.splitext(seed)[1])
        if fmt == "checkpoint":
            shutil.copy(os.path.join(seeds, "checkpoint.pt.json"), path + ".json")
    with open(path, "wb") as f:
        f.write(data)
    return path, label


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stun", required=True)
    ap.add_argument("--helper", required=True, help="the fuzz_mat73 seed writer")
    ap.add_argument("--work", required=True)
    ap.add_argument("--iterations", type=int, default=10, help="random mutants per format")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--formats", default=",".join(FORMATS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-crafted", action="store_true")
    ap.add_argument("--keep", action="store_true", help="keep every mutant, not only failures")
    args = ap.parse_args()
    stun = os.path.abspath(args.stun)
    work = os.path.abspath(args.work)
    tests_dir = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    formats = args.formats.split(",")
    for f in formats:
        if f not in FORMATS:
            raise SystemExit("unknown format %s (known: %s)" % (f, ", ".join(FORMATS)))
    os.makedirs(work, exist_ok=True)
    t0 = time.time()
    seeds = build_seeds(stun, os.path.abspath(args.helper), work, tests_dir)
    log("seeds ready in %s (%.0f s)" % (seeds, time.time() - t0))

    mutants_dir = os.path.join(work, "mutants")
    shutil.rmtree(mutants_dir, ignore_errors=True)
    jobs = []
    rng = random.Random(args.seed)
    for fmt in formats:
        for i in range(args.iterations):
            folder = os.path.join(mutants_dir, "%s_%04d" % (fmt, i))
            path, label = prepare(fmt, seeds, folder, rng)
            jobs.append((fmt, label, path, i % 4 == 0, False))
    if not args.no_crafted:
        for fmt, name, path, must_refuse in crafted(seeds, os.path.join(work, "crafted")):
            folder = os.path.join(mutants_dir, "crafted_" + os.path.splitext(name)[0])
            os.makedirs(folder)
            dst = os.path.join(folder, name)
            shutil.copy(path, dst)
            if os.path.isfile(path + ".json"):
                shutil.copy(path + ".json", dst + ".json")
            if fmt == "sidecar":
                shutil.copy(path[:-5], dst[:-5])
            if name == "external_link.h5":
                shutil.copy(os.path.join(os.path.dirname(path), "elsewhere.h5"), folder)
            jobs.append((fmt, name, dst, True, must_refuse))

    stats = {}
    failures = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(check_mutant, stun, fmt, label, path, seeds, embed, refuse):
                   (fmt, label, path) for fmt, label, path, embed, refuse in jobs}
        for fut in concurrent.futures.as_completed(futures):
            fmt, label, path = futures[fut]
            outcome, problems = fut.result()
            s = stats.setdefault(fmt, {"mutants": 0, "accepted": 0, "refused": 0, "failed": 0})
            s["mutants"] += 1
            s[outcome] += 1
            if problems:
                s["failed"] += 1
                failures.append((fmt, label, path, problems))
                keep = os.path.join(work, "failures", os.path.basename(os.path.dirname(path)))
                shutil.rmtree(keep, ignore_errors=True)
                shutil.copytree(os.path.dirname(path), keep)
            elif not args.keep:
                shutil.rmtree(os.path.dirname(path), ignore_errors=True)

    log("\n%-12s %8s %9s %8s %7s" % ("format", "mutants", "accepted", "refused", "failed"))
    total = {"mutants": 0, "accepted": 0, "refused": 0, "failed": 0}
    for fmt in formats + sorted(set(stats) - set(formats)):
        if fmt not in stats:
            continue
        s = stats[fmt]
        log("%-12s %8d %9d %8d %7d" % (fmt, s["mutants"], s["accepted"], s["refused"], s["failed"]))
        for k in total:
            total[k] += s[k]
    log("%-12s %8d %9d %8d %7d" % ("all", total["mutants"], total["accepted"], total["refused"],
                                   total["failed"]))
    log("seed %d, %d random mutants per format, %.0f s" % (args.seed, args.iterations,
                                                         time.time() - t0))
    for fmt, label, path, problems in sorted(failures):
        log("FAIL %s %s (%s)" % (fmt, label, os.path.basename(os.path.dirname(path))))
        for p in problems:
            log("     " + p)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
