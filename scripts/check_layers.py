#!/usr/bin/env python3
"""Fails when a layer of the project reaches up to a layer above it.

The layer order is written once, here (LAYERS, lowest first). A source file
belongs to the deepest layer folder that holds it; it may include the
project's headers of its own layer and of the layers below, never above.
Every library and executable declared in the CMake files belongs to the
layer of its sources (all of them in one layer); it may link the project's
libraries of its own layer and below. tests/ and bench/ sit above
everything and are not checked.

  scripts/check_layers.py [--root DIR]   check the tree (default: this repository)
  scripts/check_layers.py --self-test    show that an upward include and an
                                         upward link are caught

Exit status: 0 clean, 1 a violation (each printed with file and line), 2 a
CMake file it cannot read as expected.
"""

import argparse
import os
import re
import shutil
import sys
import tempfile

# Lowest first. A layer may use the layers before it in this list.
LAYERS = [
    "core/util",       # errors, progress, files, threads, matrices
    "core/eval",       # positives, kNN, every metric
    "core/io",         # datasets, structure files, .npy, run files
    "core/retrieval",  # datasets partitioned by city, ranking within each
    "core/verify",     # local features and geometric verification
    "core/torchio",    # the pickle subset, torch.save files
    "core/model",      # networks, losses, presets, devices
    "core/dist",       # data-parallel jobs: the rendezvous, c10d's collectives
    "core/synth",      # the synthetic city
    "core/train",      # training, embedding, checkpoints
    "core/jobs",       # the jobs both front ends run
    "ui",              # the QThread bridge to core jobs
    "ui/charts",       # chart builders shared by the GUI and the report
    "ui/report",       # the headless report
    "ui/gui",          # the desktop application
    "app",             # the command line
]

INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')
SOURCE_SUFFIXES = (".h", ".hpp", ".cpp", ".cc")


def layer_of(path):
    """The index of the deepest layer folder holding `path` (relative, '/'), or None."""
    best = None
    for i, layer in enumerate(LAYERS):
        if path == layer or path.startswith(layer + "/"):
            if best is None or len(layer) > len(LAYERS[best]):
                best = i
    return best


def checked_files(root):
    for top in sorted({layer.split("/")[0] for layer in LAYERS}):
        for dirpath, dirnames, filenames in os.walk(os.path.join(root, top)):
            dirnames.sort()
            for name in sorted(filenames):
                if name.endswith(SOURCE_SUFFIXES):
                    full = os.path.join(dirpath, name)
                    yield os.path.relpath(full, root).replace(os.sep, "/")


def include_violations(root):
    found = []
    for rel in checked_files(root):
        own = layer_of(rel)
        if own is None:
            continue
        with open(os.path.join(root, rel), encoding="utf-8", errors="replace") as f:
            for number, line in enumerate(f, 1):
                m = INCLUDE.match(line)
                if not m:
                    continue
                target = layer_of(m.group(1))
                if target is not None and target > own:
                    found.append(f"{rel}:{number}: {LAYERS[own]} includes \"{m.group(1)}\" of "
                                 f"{LAYERS[target]}, a layer above it")
    return found


def cmake_commands(text):
    """(name, [arguments], line) for every command call, comments removed."""
    text = re.sub(r"#[^\n]*", "", text)
    for m in re.finditer(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\(", text):
        depth, i = 1, m.end()
        while i < len(text) and depth:
            depth += {"(": 1, ")": -1}.get(text[i], 0)
            i += 1
        body = text[m.end():i - 1]
        yield m.group(1), body.split(), text.count("\n", 0, m.start()) + 1


TARGET_KEYWORDS = {"SOURCES", "LINKS", "PUBLIC_LINKS", "PUBLIC", "PRIVATE", "INTERFACE", "STATIC",
                   "SHARED", "OBJECT"}


def read_targets(root):
    """{target: (cmake file, line, [sources], [(linked target, line)])} of the project's targets."""
    targets = {}
    links = []
    tops = sorted({layer.split("/")[0] for layer in LAYERS})
    for dirpath, dirnames, filenames in (w for top in tops for w in os.walk(os.path.join(root, top))):
        dirnames.sort()
        rel_dir = os.path.relpath(dirpath, root).replace(os.sep, "/")
        if "CMakeLists.txt" not in filenames:
            continue
        cmake = os.path.join(dirpath, "CMakeLists.txt")
        rel_cmake = os.path.relpath(cmake, root).replace(os.sep, "/")
        with open(cmake, encoding="utf-8") as f:
            text = f.read()
        for command, args, line in cmake_commands(text):
            if command in ("stun_add_library", "add_library", "add_executable") and args:
                name = args[0]
                if name.startswith("${") or "IMPORTED" in args or "ALIAS" in args:
                    continue
                sources, section = [], "SOURCES"
                own_links = []
                for a in args[1:]:
                    if a in TARGET_KEYWORDS:
                        section = a
                    elif section == "SOURCES" and a.endswith(SOURCE_SUFFIXES) and "$" not in a:
                        path = rel_dir + "/" + a
                        sources.append(os.path.normpath(path).replace(os.sep, "/"))
                    elif section in ("LINKS", "PUBLIC_LINKS"):
                        own_links.append(a)
                targets[name] = (rel_cmake, line, sources)
                links += [(name, l, rel_cmake, line) for l in own_links]
            elif command == "target_link_libraries" and args:
                links += [(args[0], l, rel_cmake, line) for l in args[1:] if l not in TARGET_KEYWORDS]
    return targets, links


def link_violations(root):
    targets, links = read_targets(root)
    layer = {}
    found = []
    for name, (cmake, line, sources) in targets.items():
        layers = {layer_of(s) for s in sources} - {None}
        if len(layers) > 1:
            names = ", ".join(LAYERS[i] for i in sorted(layers))
            found.append(f"{cmake}:{line}: {name} has sources in several layers ({names})")
        if layers:
            layer[name] = max(layers)
    for name, linked, cmake, line in links:
        if name in layer and linked in layer and layer[linked] > layer[name]:
            found.append(f"{cmake}:{line}: {name} ({LAYERS[layer[name]]}) links {linked} "
                         f"({LAYERS[layer[linked]]}), a layer above it")
    if not layer:
        raise RuntimeError(f"no project target found in the CMake files under {root}")
    return found


def check(root):
    return include_violations(root) + link_violations(root)


def self_test():
    """A clean tree passes; one upward include and one upward link are both reported."""
    with tempfile.TemporaryDirectory() as tmp:
        def write(rel, text):
            os.makedirs(os.path.dirname(os.path.join(tmp, rel)), exist_ok=True)
            with open(os.path.join(tmp, rel), "w", encoding="utf-8") as f:
                f.write(text)

        write("core/CMakeLists.txt",
              "stun_add_library(stun_util SOURCES util/a.cpp)\n"
              "stun_add_library(stun_train SOURCES train/t.cpp PUBLIC_LINKS stun_util)\n"
              "stun_add_library(stun_jobs SOURCES jobs/j.cpp\n  PUBLIC_LINKS stun_train)\n")
        write("core/util/a.cpp", '#include "core/util/a.h"\n')
        write("core/train/t.cpp", '#include "core/util/a.h"\n')
        write("core/jobs/j.cpp", '#include "core/train/t.h"\n')
        clean = check(tmp)
        if clean:
            print("self-test: a clean tree was reported:\n  " + "\n  ".join(clean))
            return 1
        write("core/train/t.cpp", '#include "core/util/a.h"\n#include "core/jobs/j.h"\n')
        write("core/CMakeLists.txt",
              "stun_add_library(stun_util SOURCES util/a.cpp)\n"
              "stun_add_library(stun_train SOURCES train/t.cpp PUBLIC_LINKS stun_util stun_jobs)\n"
              "stun_add_library(stun_jobs SOURCES jobs/j.cpp\n  PUBLIC_LINKS stun_train)\n")
        found = check(tmp)
        want = ['core/train/t.cpp:2: core/train includes "core/jobs/j.h"',
                "core/CMakeLists.txt:2: stun_train (core/train) links stun_jobs"]
        missing = [w for w in want if not any(f.startswith(w) for f in found)]
        if missing or len(found) != len(want):
            print("self-test: expected exactly\n  " + "\n  ".join(want) + "\ngot\n  " +
                  "\n  ".join(found))
            return 1
        print("self-test: a clean tree passes; caught:\n  " + "\n  ".join(found))
        return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--root", default=here)
    parser.add_argument("--self-test", action="store_true")
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    try:
        found = check(args.root)
    except (OSError, RuntimeError) as e:
        print(f"check_layers: {e}", file=sys.stderr)
        return 2
    if found:
        print(f"{len(found)} reach(es) up the layers (order in scripts/check_layers.py):")
        for f in found:
            print("  " + f)
        return 1
    print(f"layers: every include and link points down ({len(LAYERS)} layers: "
          + " < ".join(LAYERS) + ")")
    return 0


if __name__ == "__main__":
    sys.exit(main())
