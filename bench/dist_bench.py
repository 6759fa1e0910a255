#!/usr/bin/python3
"""What data-parallel training costs on this machine: one process with two
threads against two ranks with one thread each (`--nproc 2`, Gloo over
loopback), for a teacher and a student step of the small net (the cpu
preset) and of ResNet-50-GeM at 200 px.

  bench/dist_bench.py --stun BUILD/app/stun --work DIR [--steps N]

Per row: the seconds per optimizer step both ways and their ratio, and what
the two-rank job's distributed.json says its steps spent in collectives:
the gradients' all-reduce (megabytes per step, one bucketed call per 32 MiB)
and the BatchNorm statistics synchronised over the ranks (calls per step:
every BatchNorm layer of every forward and backward), each as a share of
the step. Then how far the two-rank job's loss (the epoch's mean step loss)
is from one process's, relative, beside the same for one process with one
thread against two: the difference rounding alone makes. Adam's first steps
move every weight by about the learning rate whatever its gradient's size,
so a rounding difference in a near-zero gradient becomes a difference of
one step in that weight; from a random start (ResNet-50 here) the runs
drift apart within a few steps either way. The steps are those of one epoch
after the cache refresh; the first step (the kernels' warm-up) is included. Two cores cannot
run two ranks faster than one process with two threads: the point is the
cost of the communication, from which a user estimates a cluster's.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

NETS = [
    ("small net, 64 px", ["--preset", "cpu"], ["--preset", "cpu"]),
    ("ResNet-50-GeM, 200 px",
     ["--preset", "cpu", "--set", "backbone=resnet50", "--set", "input_size=200",
      "--set", "batch_size=2"],
     ["--preset", "cpu", "--set", "backbone=resnet50", "--set", "input_size=200",
      "--set", "student_batch_size=8"]),
]


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"dist_bench: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")


def load(path):
    with open(path) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--stun", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--steps", type=int, default=4)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    city = os.path.join(a.work, "city")
    if not os.path.exists(os.path.join(city, "structure")):
        run([a.stun, "synth", "--preset", "tiny", "--out", city])
    print("net  trainer  s/step, 1 process x 2 threads  s/step, 2 ranks x 1 thread  ratio  "
          "gradients all-reduced, MB/step  all-reduce share  BatchNorm syncs/step  "
          "BatchNorm share  loss difference, 2 ranks  loss difference, 1 thread", flush=True)
    for net, teacher_opts, student_opts in NETS:
        tag = "r50" if "resnet50" in " ".join(teacher_opts) else "small"
        teacher = os.path.join(a.work, f"{tag}-teacher-1")
        for trainer in ("teacher", "student"):
            times = {}
            losses = {}
            job = None
            for way, extra in (("1", ["--threads", "2"]), ("2", ["--nproc", "2"]),
                               ("1t", ["--threads", "1"])):
                out = os.path.join(a.work, f"{tag}-{trainer}-{way}")
                shutil.rmtree(out, ignore_errors=True)
                if trainer == "teacher":
                    cmd = [a.stun, "train-teacher", *teacher_opts]
                else:
                    cmd = [a.stun, "train-student", *student_opts, "--teacher",
                           os.path.join(teacher, "last.pt")]
                run(cmd + ["--data", city, "--out", out, "--epochs", "1", "--max-steps",
                           str(a.steps), *extra])
                c = load(os.path.join(out, "curves.json"))
                losses[way] = c["loss"][0]
                if way == "1":
                    times[way] = c["seconds_steps"][0] / a.steps
                elif way == "2":
                    job = load(os.path.join(out, "distributed.json"))["epochs"][0]
                    times[way] = job["seconds_steps"] / job["steps"]
            step = times["2"]
            grads = job["collectives"].get("the gradients' all-reduce", {})
            bn = job["collectives"].get("BatchNorm statistics", {})
            steps = job["steps"]
            cells = [net, trainer, f"{times['1']:.3f}", f"{step:.3f}", f"{step / times['1']:.2f}",
                     f"{grads.get('bytes', 0) / steps / 1e6:.2f}",
                     f"{grads.get('seconds', 0) / steps / step:.1%}",
                     f"{bn.get('calls', 0) / steps:.0f}",
                     f"{bn.get('seconds', 0) / steps / step:.1%}",
                     f"{abs(losses['2'] - losses['1']) / abs(losses['1']):.1e}",
                     f"{abs(losses['1t'] - losses['1']) / abs(losses['1']):.1e}"]
            print("  ".join(cells), flush=True)


if __name__ == "__main__":
    main()
