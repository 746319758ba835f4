#!/usr/bin/env python3
"""End-to-end benchmark of `python3 -m skysweep.distributed --local N`, run as a user runs it (a
fresh process each time, so cluster start, imports and shutdown count):

1. Start-up: `--local 2` on one small flight with a single key-frame (5 frames of 320x180),
   after one untimed run that fills the page cache. The fixed part is the process's wall time
   minus the key-frame's time in the library; in-process runs split it into imports, cluster
   start, planning, the worker's job set-up (the detector load), scheduling and shutdown. Once
   per worker start method.
2. Scale-out: four synthetic flights of 9 frames of 640x360 with --key-every 2 (12 key-frames),
   with --local 1 and --local 2, one library thread per task in both (--threads-per-task 1),
   the default selective path with the shipped detector (--full where it is absent); wall times
   (min and median of the repeats) and the ratio 2 workers / 1 worker.
3. The outputs of one flight are compared byte for byte with `skysweep run` on it.

    PYTHONPATH=build/python python3 bench/distributed_startup_bench.py --skysweep build/bin/skysweep

Timings depend on what else runs on the machine: the load average is printed with each part.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

START_FLIGHT = ["--frames", "5", "--width", "320", "--height", "180", "--seed", "1"]
BATCH_SEEDS = (21, 22, 23, 24)
BATCH_FLIGHT = ["--frames", "9", "--width", "640", "--height", "360"]


def load():
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def synth(skysweep_bin, out, args):
    if not os.path.isdir(os.path.join(out, "sparse")):
        subprocess.run([skysweep_bin, "synth", "flight", *args, "--out", out], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


def records(out):
    """The key-frame records skysweep.distributed keeps (compute_s, task_s per key-frame)."""
    state = os.path.join(out, ".skysweep-distributed")
    recs = []
    for flight in sorted(os.listdir(state)):
        for f in sorted(os.listdir(os.path.join(state, flight))):
            if f != "finished.json":
                with open(os.path.join(state, flight, f)) as fh:
                    recs.append(json.load(fh))
    return recs


def run_cli(flights, out, workers, options):
    """Wall time of one `python3 -m skysweep.distributed` process on a fresh output folder."""
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "skysweep.distributed", "--local", str(workers), *flights,
           "--out", out, "--no-progress", *options]
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{p.stderr}")
    return wall


def phases(flight, out, workers, options, start_method):
    """In-process split of one run (printed as JSON): the same steps as the command line."""
    t0 = time.perf_counter()
    import skysweep  # noqa: F401
    t1 = time.perf_counter()
    from skysweep.distributed import local_cluster, run_flights, start_fork_server
    start_fork_server(start_method)  # as run_flights does before it imports Dask
    import distributed
    t2 = time.perf_counter()
    with local_cluster(workers, start_method=start_method) as cluster:
        client = distributed.Client(cluster)
        t3 = time.perf_counter()
        r = run_flights([flight], out, client=client, progress=False, **options)
        t4 = time.perf_counter()
        client.close()
    t5 = time.perf_counter()
    rec = records(out)
    setup = sum(x["task_s"] - x["compute_s"] for x in rec)
    compute = sum(x["compute_s"] for x in rec)
    print(json.dumps({
        "import skysweep": t1 - t0,
        "import distributed": t2 - t1,
        "cluster start (scheduler, workers)": t3 - t2,
        "planning": r.plan_s,
        "worker's job set-up (detector load)": setup,
        "key-frame in the library": compute,
        "scheduling, results, run files": (t4 - t3) - r.plan_s - setup - compute,
        "shutdown": t5 - t4,
    }), flush=True)


def run_phases(flight, out, workers, options, start_method):
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, os.path.abspath(__file__), "--phases", flight, out, str(workers),
           json.dumps(options), start_method]
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"phases run failed:\n{p.stderr}")
    split = json.loads(p.stdout.strip().splitlines()[-1])
    split["interpreter start and exit"] = wall - sum(split.values())
    return wall, split


def stats(xs):
    return f"min {min(xs):.2f} s, median {statistics.median(xs):.2f} s"


def compare(ref, out):
    """Files of ref/<frame>/ that differ from out/<frame>/ (or are missing there)."""
    bad = []
    frames = [d for d in sorted(os.listdir(ref)) if os.path.isdir(os.path.join(ref, d))
              and not d.startswith(".")]
    for d in frames:
        for f in sorted(os.listdir(os.path.join(ref, d))):
            a, b = os.path.join(ref, d, f), os.path.join(out, d, f)
            if not os.path.isfile(b) or open(a, "rb").read() != open(b, "rb").read():
                bad.append(f"{d}/{f}")
    return frames, bad


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--phases":
        flight, out, workers, options, method = sys.argv[2:7]
        phases(flight, out, int(workers), json.loads(options), method)
        os._exit(0)  # as the command line leaves, without the interpreter's teardown
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--skysweep", default=shutil.which("skysweep") or "build/bin/skysweep",
                   help="the skysweep binary (flights and the reference run)")
    p.add_argument("--repeats", type=int, default=3, help="runs of each measurement")
    p.add_argument("--start-methods", default="forkserver,spawn",
                   help="worker start methods whose start-up is measured (the first one also "
                   "runs the scale-out part)")
    p.add_argument("--full", action="store_true", help="full-image depth instead of the detector")
    p.add_argument("--parts", default="start-up,scale-out",
                   help="what to run: start-up, scale-out (with the byte comparison) or both")
    p.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "skysweep-startup"))
    a = p.parse_args()

    import skysweep

    selective = not a.full and skysweep.HAVE_TORCH and bool(skysweep.default_model_path())
    mode = "detector + selective depth" if selective else "full-image depth"
    if not a.full and not selective:
        print("no LibTorch or no shipped detector model: full-image depth")
    methods = a.start_methods.split(",")
    os.makedirs(a.workdir, exist_ok=True)
    small = synth(a.skysweep, os.path.join(a.workdir, "start", "small"), START_FLIGHT)
    batch = [synth(a.skysweep, os.path.join(a.workdir, "batch", f"flight{s}"),
                   BATCH_FLIGHT + ["--seed", str(s)]) for s in BATCH_SEEDS]
    mode_args = [] if selective else ["--full"]
    print(f"{os.cpu_count()} cores, SIMD {skysweep.simd_level()}, {mode}, {a.repeats} repeats")

    parts = a.parts.split(",")
    # 1. Start-up on one key-frame.
    for method in methods if "start-up" in parts else ():
        opts = mode_args + ["--start-method", method]
        print(f"start-up, --local 2 --start-method {method}, one 320x180 key-frame ({load()}):")
        run_cli([small], os.path.join(a.workdir, "start", "out"), 2, opts)  # warm the page cache
        fixed, walls = [], []
        for _ in range(a.repeats):
            out = os.path.join(a.workdir, "start", "out")
            wall = run_cli([small], out, 2, opts)
            fixed.append(wall - sum(r["compute_s"] for r in records(out)))
            walls.append(wall)
        print(f"  wall {stats(walls)}; fixed part (wall - the key-frame's library time) "
              f"{stats(fixed)}")
        splits = [run_phases(small, os.path.join(a.workdir, "start", "phases"), 2,
                             {} if selective else {"full": True}, method)
                  for _ in range(a.repeats)]
        wall, split = sorted(splits, key=lambda s: s[0])[len(splits) // 2]
        print(f"  split of the median in-process run ({wall:.2f} s):")
        for k, v in split.items():
            print(f"    {k:36s} {v:5.2f} s")

    if "scale-out" not in parts:
        return 0
    # 2. Scale-out: 1 vs 2 workers on the batch.
    opts = mode_args + ["--key-every", "2", "--threads-per-task", "1", "--start-method",
                        methods[0]]
    print(f"scale-out, 4 flights x 3 key-frames of 640x360, {' '.join(opts)} ({load()}):")
    walls, per_task = {1: [], 2: []}, {1: [], 2: []}
    for _ in range(a.repeats):  # interleaved, so that both see the same background load
        for workers in (1, 2):
            out = os.path.join(a.workdir, "batch-out", str(workers))
            walls[workers].append(run_cli(batch, out, workers, opts))
            per_task[workers] += [r["compute_s"] for r in records(out)]
    # A key-frame's library time grows when two run at once on two cores (shared caches and
    # memory bandwidth, and any other process on the machine): that bounds the ratio.
    for workers in (1, 2):
        print(f"  --local {workers}: wall {stats(walls[workers])} "
              f"({', '.join(f'{w:.2f}' for w in walls[workers])}); library time per key-frame "
              f"median {1e3 * statistics.median(per_task[workers]):.0f} ms")
    ratio = statistics.median(walls[1]) / statistics.median(walls[2])
    print(f"  ratio 2 workers / 1 worker: {ratio:.2f}x (medians), "
          f"{min(walls[1]) / min(walls[2]):.2f}x (minima) ({load()})")

    # 3. Same bytes as `skysweep run` (one library thread: the detector's boxes depend on it).
    ref = os.path.join(a.workdir, "reference")
    shutil.rmtree(ref, ignore_errors=True)
    run_args = [a.skysweep, "run", "--sparse", os.path.join(batch[0], "sparse"), "--images",
                os.path.join(batch[0], "images"), "--out", ref, "--key-every", "2", "--threads",
                "1", "--detect-every", "1"] + mode_args
    subprocess.run(run_args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ok = True
    for workers in (1, 2):
        out = os.path.join(a.workdir, "batch-out", str(workers), os.path.basename(batch[0]))
        frames, bad = compare(ref, out)
        ok = ok and not bad and len(frames) == 3
        print(f"  --local {workers} vs skysweep run on {os.path.basename(batch[0])}: "
              + (f"{len(frames)} key-frames byte-identical" if not bad and len(frames) == 3
                 else f"DIFFERENT: {', '.join(bad[:5]) or 'no key-frames'}"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
