#!/usr/bin/env python3
"""Scale-out benchmark of skysweep.distributed on one machine: the same batch of synthetic flights
on a LocalCluster of 1 worker x 1 thread and of 2 workers x 1 thread (one library thread per
task in both), key-frames per second of each and their ratio, and the per-task overhead of the
1-worker run from Dask's task stream: the worker's idle time between consecutive tasks plus
argument deserialisation (scheduling + serialisation), relative to the tasks' compute time.

    PYTHONPATH=build/python python3 bench/distributed_bench.py [--flights 4 --frames 9]

Clusters are started before the clock starts; each configuration writes a fresh output folder.
"""

import argparse
import os
import shutil
import statistics
import tempfile

import distributed

import skysweep
from skysweep.distributed import run_flights


def make_flights(root, n, frames, width, height):
    for i in range(n):
        d = os.path.join(root, f"flight{i:02d}")
        if not os.path.isdir(d):
            skysweep.synth.write_flight(d, seed=100 + i, frames=frames, width=width, height=height)
    return root


def run_config(flights, out, workers, options, repeats):
    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    try:
        client.run(lambda: __import__("skysweep"))  # import the module on every worker first
        reports, streams = [], []
        for r in range(repeats):
            shutil.rmtree(out, ignore_errors=True)
            with distributed.get_task_stream(client) as ts:
                reports.append(run_flights([flights], out, client=client, progress=False,
                                           num_threads=1, **options))
            streams.append(ts.data)
        return reports, streams
    finally:
        client.close()
        cluster.close()


def overhead_per_task(stream):
    """From the task stream of a 1-worker, 1-thread run: the worker's idle time between
    consecutive tasks (the result going back, the scheduler choosing and sending the next task,
    its arguments deserialised) and the deserialisation time, per key-frame task; and the mean
    compute time of the key-frame tasks."""
    busy, compute, deser = [], [], 0.0
    for t in stream:
        for ss in t["startstops"]:
            if ss["action"] == "compute":
                busy.append((ss["start"], ss["stop"]))
                if "run_key_frame" in t["key"] or t["key"].startswith("skysweep-kf-"):
                    compute.append(ss["stop"] - ss["start"])
            elif ss["action"] == "deserialize":
                deser += ss["stop"] - ss["start"]
    busy.sort()
    gaps = sum(max(0.0, b[0] - a[1]) for a, b in zip(busy, busy[1:]))
    n = len(compute)
    return (gaps + deser) / n, sum(compute) / n, n


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--flights", type=int, default=4)
    p.add_argument("--frames", type=int, default=9, help="frames per flight (frames - 4 key-frames)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--repeats", type=int, default=2, help="runs per configuration (median)")
    p.add_argument("--detector", action="store_true",
                   help="detect buildings with the shipped model (LibTorch build) instead of "
                   "full-image depth")
    p.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "skysweep-bench"))
    a = p.parse_args()

    flights = make_flights(os.path.join(a.workdir, "flights"), a.flights, a.frames, a.width,
                           a.height)
    options = {} if a.detector else {"full": True}
    if a.detector and not skysweep.HAVE_TORCH:
        raise SystemExit("--detector needs a skysweep built with LibTorch")
    n_kf = a.flights * (a.frames - 4)
    print(f"{a.flights} flights x {a.frames - 4} key-frames ({a.width}x{a.height}, "
          f"{'detector + selective' if a.detector else 'full-image'} depth), "
          f"{os.cpu_count()} cores, SIMD {skysweep.simd_level()}, load average "
          f"{os.getloadavg()[0]:.1f} at the start")
    results = {}
    for workers in (1, 2):
        reps, streams = run_config(flights, os.path.join(a.workdir, f"out-{workers}"), workers, options,
                          a.repeats)
        rate = statistics.median(r.key_frames_per_s for r in reps)
        results[workers] = (rate, reps, streams)
        best = max(reps, key=lambda r: r.key_frames_per_s)
        print(f"  {workers} worker(s) x 1 thread: {rate:.3f} key-frames/s "
              f"(wall {', '.join(f'{r.wall_s:.1f}' for r in reps)} s for {n_kf} key-frames; "
              f"planning {best.plan_s:.2f} s, after the last key-frame {best.finish_s:.2f} s)")
        # With one library thread per task, CPU time / wall time inside the library is the share
        # of a core each task got: below 1 when other processes compete for the cores.
        share = statistics.median(r.cpu_s / r.compute_s for r in reps)
        print(f"    per task: {1e3 * best.compute_s / n_kf:.0f} ms in the library, of which "
              f"{100 * share:.0f} % on a core")
    ratio = results[2][0] / results[1][0]
    print(f"  ratio 2 workers / 1 worker: {ratio:.2f}x")
    share = {w: statistics.median(r.cpu_s / r.compute_s for r in results[w][1]) for w in (1, 2)}
    print(f"  the same ratio at equal core shares (x {share[2]:.2f} / {share[1]:.2f} core per "
          f"task): {ratio * share[1] / share[2]:.2f}x")
    # 1 worker with 1 thread: tasks run one after the other, so the worker's idle time between
    # them is what scheduling and serialisation cost per task.
    per = [overhead_per_task(st) for st in results[1][2]]
    sched, compute, n = min(per, key=lambda o: o[0] / o[1])
    print(f"  per key-frame task (1 worker, {n} tasks): compute {1e3 * compute:.0f} ms, scheduling "
          f"+ serialisation {1e3 * sched:.1f} ms = {100 * sched / compute:.1f} % of compute")
    print(f"load average {os.getloadavg()[0]:.1f} at the end (other processes share the cores)")


if __name__ == "__main__":
    main()
