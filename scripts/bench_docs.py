#!/usr/bin/python3
"""docs/benchmarks.md's figures, written from the benchmarks' own output.

  scripts/bench_docs.py [--only NAME[,NAME...]] [--list] [--stun-build DIR] [--work DIR]
                        [--from DIR] [--save DIR] [--doc docs/benchmarks.md] [--print]

For each benchmark (`--list` names them with their command lines) it runs
the command from the repository root, or with --from DIR reads the output a
run saved as DIR/NAME.txt, and replaces the generated block
`<!-- bench-NAME:begin -->` ... `<!-- bench-NAME:end -->` of the page with:

  * a line "Measured DATE on MACHINE (...), command: `...`": the date of the
    run, the machine as read from /proc/cpuinfo, the CPU affinity (nproc),
    /proc/meminfo, /etc/os-release, the LibTorch that `ldconfig -p` finds
    and the BLAS that the libblas.so.3 alternative points to (with their
    Debian packages' versions), and the 1-minute load average before the
    run;
  * for the commands timed from outside (`stun report`, `stun gui
    --screenshot`, `stun eval` of a large run, `stun demo`, ...), the wall
    time and the peak resident memory of the process, measured by a fresh
    /usr/bin/python3 around it (RUSAGE_CHILDREN);
  * the benchmark's printed output: as a Markdown table where it is
    easily parsed (`stun bench`, eval_process_bench.py, embed_scale_bench.py,
    the demo's stage times, ctest's slowest tests), else verbatim in a code
    block. A code block that holds a line reading like a `stun` command line
    (which tests/app/readme_commands.py would try to parse) is indented
    instead of fenced.

Entries run in the order listed; some use what an earlier one left in the
work folder (`demo` makes the run and checkpoints `train-epochs` and
`add-run` read; `gui-250k` makes the Pittsburgh250k-sized run that
`report-250k`, `screenshot-250k` and `eval-run-250k` read), and say so when
it is missing. The work folder (default STUN_BUILD/bench-work, inside the
build tree) keeps the generated inputs between runs: the large run file
alone is several GB.

--save DIR keeps each run's stdout as DIR/NAME.txt and its date, machine,
load and command as DIR/NAME.json, which --from DIR reads back (without
NAME.json the date is the file's modification time and the machine this
one's). A benchmark that fails (exit status non-zero) leaves its block as it
was and is reported; the others still run. Nothing is typed: every number
of the page's blocks comes from a run.

Long: the whole list takes a few hours on two cores (bench_train alone
about half an hour, bench_verify_scale and the Pittsburgh250k-sized runs
several minutes each). Time on a quiet machine; the load average in each
block's line says how quiet it was.
"""
import argparse
import datetime
import glob
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_block import write_or_print  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PYTHON = "/usr/bin/python3"

# Runs the command given as its arguments in a child, passes its output
# through, and reports the child's wall time and peak RSS on stderr's last
# line. A fresh process per measurement, since RUSAGE_CHILDREN is the
# largest child's.
PROBE = (
    "import json, resource, subprocess, sys, time\n"
    "t = time.perf_counter()\n"
    "r = subprocess.run(sys.argv[1:])\n"
    "dt = time.perf_counter() - t\n"
    "rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss\n"
    "sys.stderr.write('\\nbench_docs: ' + json.dumps({'rc': r.returncode, 'wall_s': dt,"
    " 'peak_rss_kb': rss}) + '\\n')\n"
)


class Bench:
    """One benchmark: its block name, a title, its command line (templates
    of {stun}, {stun_full}, {bench}, {build}, {work}, {python}), and how it
    is run and shown."""

    def __init__(self, name, title, argv, parse=None, timed=False, needs=(), fresh=(),
                 env=None, shell=False):
        self.name, self.title, self.argv = name, title, argv
        self.parse = parse          # output -> Markdown lines, or None for verbatim
        self.timed = timed          # wall time and peak RSS measured from outside
        self.needs = needs          # paths an earlier entry makes (templates)
        self.fresh = fresh          # paths under the work folder removed first
        self.env = env or {}
        self.shell = shell          # argv is one shell command line

    def expand(self, paths):
        return [a.format(**paths) for a in self.argv]


# ---------------------------------------------------------------- parsers


def table_row(cells):
    return "| " + " | ".join(re.sub(r"\s{2,}", " ", c.replace("|", "\\|")).strip()
                             for c in cells) + " |"


def two_columns(text):
    """A header line, then indented `label<2+ spaces>value` lines (stun
    bench, eval_process_bench.py): a paragraph and a two-column table. Lines
    of neither kind become notes under the table."""
    head, rows, notes = [], [], []
    for line in text.splitlines():
        if not line.strip():
            continue
        m = re.match(r"^\s{2,}(\S.*?)\s{2,}(\S.*)$", line)
        if m:
            rows.append((m.group(1), m.group(2)))
        elif not line.startswith(" ") and not rows:
            head.append(line.strip())
        else:
            notes.append(line.strip())
    if not rows:
        return None
    out = [" ".join(head), ""] if head else []
    out += [table_row(["measure", "figure"]), "|---|---|"] + [table_row(r) for r in rows]
    if notes:
        out += [""] + [n for n in notes]
    return out


def embed_scale(text):
    """embed_scale_bench.py: its header, then one row of five numbers per size."""
    head, rows = [], []
    for line in text.splitlines():
        f = line.split()
        if len(f) == 5 and all(re.match(r"^[\d.]+$", x) for x in f):
            rows.append(f)
        elif line.strip() and not rows and "wall s" not in line:
            head.append(line.strip())
    if not rows:
        return None
    out = [" ".join(head), ""] if head else []
    out += [table_row(["database images", "wall s", "peak RSS GB", "run file GB",
                       "descriptors GB (N x (D + Ds) float32)"]), "|---|---|---|---|---|"]
    out += [table_row(r) for r in rows]
    return out


def demo_times(text):
    """stun demo: its stage times ("times: synthetic city 0:14; ...") as a
    table, then the whole output verbatim."""
    m = re.search(r"^times:(.*)$", text, re.M)
    if not m:
        return None
    out = [table_row(["stage", "time (m:ss)"]), "|---|---|"]
    for part in m.group(1).split(";"):
        part = part.strip()
        if part:
            what, _, t = part.rpartition(" ")
            out.append(table_row([what, t]))
    return out + [""] + code_block(text)


def ctest_summary(text):
    """ctest: the summary lines and the ten slowest tests."""
    tests = []
    for m in re.finditer(r"Test\s+#\d+:\s+(\S+)\s+\.*\s*(\*{0,3}\w[\w ]*?)\s+([\d.]+) sec", text):
        tests.append((float(m.group(3)), m.group(1), m.group(2).strip("* ")))
    summary = [l.strip() for l in text.splitlines()
               if re.search(r"tests passed|tests failed|Total Test time", l)]
    if not tests and not summary:
        return None
    out = [s + "  " for s in summary] + [""]
    out += [table_row(["slowest tests", "result", "seconds"]), "|---|---|---|"]
    for secs, name, result in sorted(tests, reverse=True)[:10]:
        out.append(table_row([f"`{name}`", result, f"{secs:.1f}"]))
    return out


COMMAND_LIKE = re.compile(r"^\s*(?:\S*/)?stun(?:-full)?\s+(-\S*|[a-z][a-z-]*)(\s|$)")


def spaced_table(text):
    """Columns separated by two or more spaces, the first line the header."""
    rows = [re.split(r"\s{2,}", line.strip()) for line in text.splitlines() if line.strip()]
    if not rows:
        return None
    out = [table_row(rows[0]), table_row(["---"] * len(rows[0]))]
    out += [table_row(r) for r in rows[1:]]
    return out


def code_block(text):
    """Verbatim output: fenced, or indented when a line reads like a `stun`
    command line (the documentation test parses fenced ones)."""
    lines = [l.rstrip() for l in text.rstrip("\n").splitlines()]
    if any(COMMAND_LIKE.match(l) for l in lines):
        return ["    " + l if l else "" for l in lines]
    return ["```text"] + lines + ["```"]


# ---------------------------------------------------------------- the list

GUI_250K = "{work}/run250k.h5"
BENCHES = [
    Bench("eval-30k", "stun bench at Pittsburgh30k's test size",
          ["{stun}", "bench"], parse=two_columns),
    Bench("eval-250k", "stun bench at Pittsburgh250k's size",
          ["{stun}", "bench", "--db", "250000", "--queries", "8000", "--repeats", "1"],
          parse=two_columns),
    Bench("eval-sfxl", "stun bench at SF-XL's test size",
          ["{stun}", "bench", "--db", "2800000", "--queries", "1000", "--dim", "512",
           "--repeats", "1"], parse=two_columns),
    Bench("eval-process", "the whole stun eval process against faiss's kNN",
          ["{python}", "bench/eval_process_bench.py", "--stun", "{stun}", "--work",
           "{work}/eval-process"], parse=two_columns),
    Bench("gui-30k", "the desktop application on a Pittsburgh30k-sized run",
          ["{bench}/bench_gui"]),
    Bench("gui-250k", "the desktop application on a Pittsburgh250k-sized run",
          ["{bench}/bench_gui", GUI_250K, "--db", "250000", "--queries", "8000"]),
    Bench("report-250k", "stun report of the Pittsburgh250k-sized run",
          ["{stun}", "report", GUI_250K, "--out", "{work}/report250k"], timed=True,
          needs=(GUI_250K,)),
    Bench("screenshot-250k", "every GUI view of the Pittsburgh250k-sized run",
          ["{stun}", "gui", GUI_250K, "--screenshot", "{work}/screenshots250k", "--platform",
           "offscreen"], timed=True, needs=(GUI_250K,)),
    Bench("eval-run-250k", "stun eval of the Pittsburgh250k-sized run",
          ["{stun}", "eval", GUI_250K], timed=True, needs=(GUI_250K,)),
    Bench("embed-scale", "stun embed at Pittsburgh250k's size",
          ["{python}", "bench/embed_scale_bench.py", "--stun", "{stun}", "--work",
           "{work}/embed-scale"], parse=embed_scale),
    Bench("demo", "stun demo from an empty folder",
          ["{stun}", "demo", "--out", "{work}/demo", "--no-gui"], parse=demo_times, timed=True,
          fresh=("{work}/demo",)),
    Bench("train-epochs", "where a train-teacher epoch goes",
          ["{stun}", "train-teacher", "--data", "{work}/demo/city", "--out",
           "{work}/teacher-2-epochs", "--epochs", "2"], timed=True,
          needs=("{work}/demo/city",), fresh=("{work}/teacher-2-epochs",)),
    Bench("add-run", "adding a method to a run file",
          ["{bench}/bench_add_run", "{work}/demo/run.h5", "{work}/demo/student/best.pt"],
          needs=("{work}/demo/run.h5", "{work}/demo/student/best.pt")),
    Bench("inference", "network inference against the sgemm rate and PyTorch",
          ["{bench}/bench_inference"]),
    Bench("train", "training steps against the sgemm rate and PyTorch eager",
          ["{bench}/bench_train"]),
    Bench("distributed", "two ranks against one process (Gloo over loopback)",
          ["{python}", "bench/dist_bench.py", "--stun", "{stun}", "--work",
           "{work}/distributed"], parse=spaced_table),
    Bench("verify", "SIFT and pair verification against OpenCV's Python bindings",
          ["{bench}/bench_verify", "120"]),
    Bench("verify-scale", "stun verify at Pittsburgh30k's size",
          ["{bench}/bench_verify_scale", "{work}/verify-scale"]),
    Bench("render", "the synthetic city's renderer", ["{bench}/bench_render"]),
    Bench("ci", "the whole CI job from a fresh clone, cold",
          ['d=$(mktemp -d) && git clone -q . "$d" && (cd "$d" && bash .ci/run); s=$?; '
           'rm -rf "$d"; exit $s'],
          parse=ctest_summary, timed=True, shell=True),
]


# ---------------------------------------------------------------- the machine


def read(path):
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.read()
    except OSError:
        return ""


def output(argv):
    try:
        return subprocess.run(argv, capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def package_of(path):
    """'package version' of the Debian package holding `path`, or ''."""
    if not path:
        return ""
    for p in (path, os.path.realpath(path)):
        owner = output(["dpkg-query", "-S", p]).split(":")[0].strip()
        if owner:
            version = output(["dpkg-query", "-W", "-f=${Version}", owner]).strip()
            return f"{owner} {version}".strip()
    return ""


def blas():
    """The BLAS libblas.so.3 resolves to: the alternative's value, else ldconfig's."""
    value = ""
    for alt in sorted(glob.glob("/etc/alternatives/libblas.so.3*")):
        q = output(["update-alternatives", "--query", os.path.basename(alt)])
        m = re.search(r"^Value: (\S+)", q, re.M)
        value = m.group(1) if m else os.path.realpath(alt)
        break
    if not value:
        m = re.search(r"libblas\.so\.3 \(.*\) => (\S+)", output(["ldconfig", "-p"]))
        value = os.path.realpath(m.group(1)) if m else ""
    return package_of(value) or value or "unknown BLAS"


def libtorch():
    m = re.search(r"libtorch_cpu\.so\.([\d.]+) \(.*\) => (\S+)", output(["ldconfig", "-p"]))
    if not m:
        return "no LibTorch found by ldconfig"
    return f"LibTorch {m.group(1)} ({package_of(m.group(2)) or m.group(2)})"


def machine():
    cpu = read("/proc/cpuinfo")
    model = re.search(r"^model name\s*:\s*(.*)$", cpu, re.M)
    flags = re.search(r"^flags\s*:\s*(.*)$", cpu, re.M)
    flags = set(flags.group(1).split()) if flags else set()
    isa = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else ""
    cores = len(os.sched_getaffinity(0))
    mem = re.search(r"^MemTotal:\s*(\d+) kB", read("/proc/meminfo"), re.M)
    gib = f"{int(mem.group(1)) / 1048576:.0f} GiB" if mem else "unknown memory"
    osname = re.search(r'^PRETTY_NAME="?([^"\n]*)"?', read("/etc/os-release"), re.M)
    cpu_text = ", ".join(x for x in [model.group(1).strip() if model else "", isa] if x)
    # OpenBLAS picks its kernels by the CPU unless OPENBLAS_CORETYPE names
    # them; the kernel sets the sgemm rate and the rounding.
    kernel = os.environ.get("OPENBLAS_CORETYPE")
    kernel = f" with the {kernel} kernel (OPENBLAS_CORETYPE)" if kernel else ""
    return (f"{cores} cores ({cpu_text}), {gib}, {osname.group(1) if osname else 'unknown OS'}, "
            f"{libtorch()}, BLAS {blas()}{kernel}")


def load_average():
    return read("/proc/loadavg").split(" ")[0] or "?"


# ---------------------------------------------------------------- running


def shown(argv, shell):
    """The command line as the page shows it: paths inside the repository
    relative to it."""
    def rel(a):
        if os.path.isabs(a) and (a == REPO or a.startswith(REPO + os.sep)):
            return os.path.relpath(a, REPO)
        return a
    if shell:
        return argv[0]
    return " ".join(shlex.quote(rel(a)) for a in argv)


def run(bench, argv, env):
    """Runs one benchmark; returns (stdout, measurement or None), or raises
    RuntimeError with its stderr's tail."""
    cmd = ["/bin/sh", "-c", argv[0]] if bench.shell else argv
    if bench.timed:
        cmd = [PYTHON, "-c", PROBE] + cmd
    t0 = time.time()
    print(f"bench_docs: {bench.name}: {shown(argv, bench.shell)}", file=sys.stderr, flush=True)
    try:
        p = subprocess.run(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, errors="replace")
    except OSError as e:  # not built, not executable
        raise RuntimeError(f"cannot run it: {e}") from e
    measured = None
    if bench.timed:
        m = re.search(r"^bench_docs: (\{.*\})\s*$", p.stderr, re.M)
        measured = json.loads(m.group(1)) if m else None
        rc = measured["rc"] if measured else p.returncode
    else:
        rc = p.returncode
    if rc != 0:
        raise RuntimeError(f"exit status {rc} after {time.time() - t0:.0f} s:\n"
                           + "\n".join(p.stderr.strip().splitlines()[-15:]))
    return p.stdout, measured


def clean(text):
    """Progress lines rewritten in place keep their last state; no colours."""
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)
    return "\n".join(l.split("\r")[-1] for l in text.splitlines())


def block(bench, stdout, meta):
    load = f" (1-minute load average {meta['load']} before the run)" if meta.get("load") else ""
    lines = [f"Measured {meta['date']} on {meta['machine']}{load}, command: "
             f"`{meta['command']}`", ""]
    m = meta.get("measured")
    if m:
        lines += [f"Wall time {m['wall_s']:.1f} s; peak resident memory "
                  f"{m['peak_rss_kb'] / 1048576:.2f} GiB (of its largest process); "
                  f"exit status {m['rc']}.", ""]
    text = clean(stdout)
    parsed = None
    if bench.parse:
        try:
            parsed = bench.parse(text)
        except (ValueError, KeyError, IndexError, AttributeError):
            parsed = None
    lines += parsed if parsed else code_block(text)
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("--only", help="comma-separated benchmark names (default: all, in order)")
    ap.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    ap.add_argument("--stun-build", default="build",
                    help="the build folder with app/stun and bench/ (default: %(default)s)")
    ap.add_argument("--work", help="folder for generated inputs (default: STUN_BUILD/bench-work)")
    ap.add_argument("--from", dest="saved", metavar="DIR",
                    help="read DIR/NAME.txt (and NAME.json) instead of running")
    ap.add_argument("--save", metavar="DIR", help="also keep each run's stdout and metadata here")
    ap.add_argument("--doc", default=os.path.join(REPO, "docs", "benchmarks.md"),
                    help="the page whose bench-NAME blocks are replaced (default: "
                         "docs/benchmarks.md)")
    ap.add_argument("--print", action="store_true", help="print the blocks instead of writing")
    a = ap.parse_args()

    build = os.path.abspath(os.path.join(REPO, a.stun_build))
    work = os.path.abspath(a.work) if a.work else os.path.join(build, "bench-work")

    def arg(path):
        """A path as the commands get it: relative to the repository root (their
        working directory) when inside it, so the page shows no local path."""
        if path == REPO or path.startswith(REPO + os.sep):
            return os.path.relpath(path, REPO)
        return path

    paths = {"stun": arg(os.path.join(build, "app", "stun")),
             "stun_full": arg(os.path.join(build, "app", "stun-full")),
             "bench": arg(os.path.join(build, "bench")), "build": arg(build),
             "work": arg(work), "python": PYTHON}
    names = [b.name for b in BENCHES]
    chosen = BENCHES
    if a.only:
        wanted = [n.strip() for n in a.only.split(",") if n.strip()]
        unknown = [n for n in wanted if n not in names]
        if unknown:
            sys.exit(f"bench_docs: no benchmark {', '.join(unknown)} (--list names them)")
        chosen = [b for b in BENCHES if b.name in wanted]
    if a.list:
        for b in chosen:
            extra = " [timed from outside]" if b.timed else ""
            if b.needs:
                extra += " [needs " + ", ".join(n.format(**paths) for n in b.needs) + "]"
            print(f"{b.name:16s} {b.title}{extra}\n{'':16s} {shown(b.expand(paths), b.shell)}")
        return 0

    env = dict(os.environ)
    if not a.saved:
        os.makedirs(work, exist_ok=True)
    if a.save:
        os.makedirs(a.save, exist_ok=True)
    host = machine()
    failed = []
    for b in chosen:
        argv = b.expand(paths)
        if a.saved:
            txt = os.path.join(a.saved, b.name + ".txt")
            if not os.path.exists(txt):
                print(f"bench_docs: {b.name}: no {txt}, block left as it was", file=sys.stderr)
                failed.append(b.name)
                continue
            with open(txt, encoding="utf-8", errors="replace") as f:
                stdout = f.read()
            meta_path = os.path.join(a.saved, b.name + ".json")
            if os.path.exists(meta_path):
                with open(meta_path, encoding="utf-8") as f:
                    meta = json.load(f)
            else:
                date = datetime.date.fromtimestamp(os.path.getmtime(txt)).isoformat()
                meta = {"date": f"{date} (the saved output's date)",
                        "machine": f"{host} (the machine this page was written on: the saved "
                                   "output does not record its own)",
                        "load": None, "command": shown(argv, b.shell)}
        else:
            missing = [n.format(**paths) for n in b.needs
                       if not os.path.exists(os.path.join(REPO, n.format(**paths)))]
            if missing:
                print(f"bench_docs: {b.name}: needs {', '.join(missing)} (run the entry that "
                      "makes it first); block left as it was", file=sys.stderr)
                failed.append(b.name)
                continue
            for f in b.fresh:
                target = os.path.abspath(os.path.join(REPO, f.format(**paths)))
                if target.startswith(work + os.sep) and os.path.isdir(target):
                    shutil.rmtree(target)
            meta = {"date": datetime.date.today().isoformat(), "machine": host,
                    "load": load_average(), "command": shown(argv, b.shell)}
            run_env = dict(env, **b.env)
            try:
                stdout, meta["measured"] = run(b, argv, run_env)
            except RuntimeError as e:
                print(f"bench_docs: {b.name} failed, block left as it was: {e}", file=sys.stderr)
                failed.append(b.name)
                continue
            if a.save:
                with open(os.path.join(a.save, b.name + ".txt"), "w", encoding="utf-8") as f:
                    f.write(stdout)
                with open(os.path.join(a.save, b.name + ".json"), "w", encoding="utf-8") as f:
                    json.dump(meta, f, indent=2)
        lines = block(b, stdout, meta)
        try:
            write_or_print(None if a.print else a.doc, "bench-" + b.name, lines)
        except SystemExit as e:  # the page has no such block
            print(f"bench_docs: {b.name}: {e}", file=sys.stderr)
            failed.append(b.name)
            continue
        if not a.print:
            print(f"bench_docs: {b.name} -> {os.path.relpath(a.doc, REPO)}", file=sys.stderr)
    if failed:
        print(f"bench_docs: not written: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
