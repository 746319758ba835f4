#!/usr/bin/env python3
"""Throughput and memory of `skysweep run` on a camera-resolution JPEG sequence.

Makes (once) a 25-frame 4000x3000 JPEG flight with `skysweep synth flight --format jpg`, runs
`skysweep run --full --scale 0.25 --key-every 5` on it and prints per key-frame: the wall time
(summary.json totals.wall_s / key-frames: from the first frame read to the report written), the
depth time and their ratio (target <= 1.5), the first key-frame's depth time against the later
ones' (cold start, target <= 1.3), the main thread's stages, and the peak RSS of the run
(getrusage RUSAGE_CHILDREN, target <= 512 MB).

  bench/run_sequence_benchmark.py --skysweep build/bin/skysweep [--sequence DIR] [-- run args]
"""
import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time


def make_sequence(skysweep, out):
    subprocess.run([skysweep, "synth", "flight", "--seed", "3", "--frames", "25", "--width",
                    "4000", "--height", "3000", "--supersampling", "1", "--format", "jpg",
                    "--jpeg-quality", "95", "--out", out], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skysweep", default="build/bin/skysweep")
    parser.add_argument("--sequence", default="",
                        help="folder of a synth flight (made when missing; default: a temporary one)")
    parser.add_argument("--threads", default="2")
    parser.add_argument("run_args", nargs="*", help="extra `skysweep run` arguments (after --)")
    args = parser.parse_args()

    work = tempfile.mkdtemp(prefix="skysweep_seq_")
    try:
        sequence = args.sequence or os.path.join(work, "flight")
        if not os.path.isdir(os.path.join(sequence, "sparse")):
            make_sequence(args.skysweep, sequence)
        out = os.path.join(work, "run")
        cmd = [args.skysweep, "run", "--sparse", os.path.join(sequence, "sparse"), "--images",
               os.path.join(sequence, "images"), "--out", out, "--full", "--scale", "0.25",
               "--key-every", "5", "--threads", args.threads] + args.run_args
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        process_s = time.perf_counter() - start
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        s = json.load(open(os.path.join(out, "summary.json")))
        ks = s["key_frames"]
        n = len(ks)
        wall_ms = 1000.0 * s["totals"]["wall_s"] / n
        depth_ms = statistics.mean(k["timings_ms"]["depth"] for k in ks)
        print(" ".join(cmd))
        print(f"{n} key-frames of {s['frames_seen']} frames, threads {s['options']['num_threads']}, "
              f"SIMD {s['options']['simd']}, load average {os.getloadavg()[0]:.1f}")
        print(f"process wall time:        {process_s:8.2f} s (includes reading the sparse model)")
        print(f"wall per key-frame:       {wall_ms:8.0f} ms")
        print(f"depth per key-frame:      {depth_ms:8.0f} ms (mean)")
        ratio = wall_ms / depth_ms
        print(f"wall / depth:             {ratio:8.2f}   (target <= 1.5: "
              f"{'met' if ratio <= 1.5 else 'NOT met'})")
        if n > 1:
            # Cold start: the first key-frame fills the engine's buffers for the first time.
            first = ks[0]["timings_ms"]["depth"]
            later = statistics.median(k["timings_ms"]["depth"] for k in ks[1:])
            cold = first / later
            print(f"first key-frame's depth:  {first:8.0f} ms = {cold:.2f} x the later ones' median "
                  f"(target <= 1.3: {'met' if cold <= 1.3 else 'NOT met'})")
        print(f"peak RSS:                 {peak_mb:8.0f} MB (target <= 512: "
              f"{'met' if peak_mb <= 512 else 'NOT met'})")
        stages = [st for st in ks[0]["timings_ms"] if not st.startswith("depth.") and st != "depth"]
        for st in stages:
            print(f"  {st + ' (mean ms)':24s}{statistics.mean(k['timings_ms'].get(st, 0) for k in ks):8.0f}")
        report = os.path.join(out, "report.html")
        if os.path.exists(report):
            print(f"report.html:              {os.path.getsize(report) / 1024:8.0f} KB")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
