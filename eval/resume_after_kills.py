#!/usr/bin/python3
"""Kills `skysweep run` at random instants and resumes it: every key-frame file must equal the
uninterrupted run's byte for byte, and summary.json must list the same key-frames.

    eval/resume_after_kills.py build/bin/skysweep --kills 20 --frames 29 --out build-eval/resume

A synthetic flight (`skysweep synth flight`) of --frames frames gives 25 key-frames for 29. Each
trial starts a run into a fresh folder, SIGKILLs it after a random delay (uniform in the
uninterrupted run's wall time), then runs `--resume` until it finishes (a resume may itself be
killed: --kills-per-trial). Exit status 0 when every trial matches.
"""
import argparse
import filecmp
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time


def run(cmd, **kw):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def key_frame_files(out):
    """{relative path: absolute path} of every file in the key-frame folders."""
    files = {}
    for entry in sorted(os.listdir(out)):
        folder = os.path.join(out, entry)
        if entry.startswith(".") or not os.path.isdir(folder):
            continue
        for name in sorted(os.listdir(folder)):
            files[os.path.join(entry, name)] = os.path.join(folder, name)
    return files


def compare(reference, out):
    """List of differences between two finished run folders (empty when identical)."""
    problems = []
    a, b = key_frame_files(reference), key_frame_files(out)
    if sorted(a) != sorted(b):
        problems.append("file sets differ: only in reference %s, only in resumed %s" %
                        (sorted(set(a) - set(b))[:5], sorted(set(b) - set(a))[:5]))
    for rel in sorted(set(a) & set(b)):
        if not filecmp.cmp(a[rel], b[rel], shallow=False):
            problems.append(rel + " differs")
    sa = json.load(open(os.path.join(reference, "summary.json")))
    sb = json.load(open(os.path.join(out, "summary.json")))
    names = lambda s: [(k["name"], k["index"], k["num_rois"], k["building_ids"]) for k in s["key_frames"]]
    if names(sa) != names(sb):
        problems.append("summary.json key-frames differ")
    if sb["interrupted"]:
        problems.append("summary.json says interrupted")
    for f in ("report.html",):
        if os.path.exists(os.path.join(reference, f)) != os.path.exists(os.path.join(out, f)):
            problems.append(f + " missing")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("skysweep")
    ap.add_argument("--kills", type=int, default=20, help="trials (one kill each, plus extra)")
    ap.add_argument("--kills-per-trial", type=int, default=1,
                    help="kills per trial: the resumed runs are killed too, all but the last")
    ap.add_argument("--frames", type=int, default=29)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--seed", type=int, default=1, help="random kill instants")
    ap.add_argument("--out", default="build-eval/resume")
    ap.add_argument("--run-args", default="", help="extra `skysweep run` arguments")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    shutil.rmtree(args.out, ignore_errors=True)
    os.makedirs(args.out)
    flight = os.path.join(args.out, "flight")
    r = run([args.skysweep, "synth", "flight", "--seed", "5", "--frames", str(args.frames),
             "--width", str(args.width), "--height", str(args.height), "--out", flight])
    if r.returncode != 0:
        sys.exit("synth flight failed: " + r.stderr)
    base = [args.skysweep, "run", "--sparse", flight + "/sparse", "--images", flight + "/images"]
    base += args.run_args.split()
    reference = os.path.join(args.out, "reference")
    t0 = time.time()
    r = run(base + ["--out", reference])
    wall = time.time() - t0
    if r.returncode != 0:
        sys.exit("uninterrupted run failed: " + r.stderr)
    n_key = len(json.load(open(os.path.join(reference, "summary.json")))["key_frames"])
    print("uninterrupted run: %d key-frames in %.1f s" % (n_key, wall))
    failures = 0
    for trial in range(args.kills):
        out = os.path.join(args.out, "trial%02d" % trial)
        taken = []
        for k in range(args.kills_per_trial):
            cmd = base + ["--out", out] + (["--resume"] if k > 0 else [])
            p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            delay = rng.uniform(0.05, wall)
            try:
                p.wait(timeout=delay)
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGKILL)
                p.wait()
            taken.append(delay)
        r = run(base + ["--out", out, "--resume"])
        if r.returncode != 0:
            print("trial %d: resume failed: %s" % (trial, r.stderr.strip()))
            failures += 1
            continue
        resumed = json.load(open(os.path.join(out, "summary.json")))["totals"]["resumed_key_frames"]
        problems = compare(reference, out)
        status = "identical" if not problems else "; ".join(problems[:3])
        print("trial %2d: killed after %s s, %2d of %d key-frames kept: %s" %
              (trial, "/".join("%.2f" % d for d in taken), resumed, n_key, status))
        failures += bool(problems)
        if not problems:
            shutil.rmtree(out)
    print("%d of %d trials identical to the uninterrupted run" % (args.kills - failures, args.kills))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
