"""python3 -m skysweep.distributed (--scheduler tcp://HOST:8786 | --local N) FLIGHTS... --out DIR

Runs every key-frame of the flights as Dask tasks; outputs as `skysweep run` writes them, under
DIR/<flight>/. A re-run skips the key-frames that are done.
"""

import argparse
import os
import sys

import skysweep
from skysweep.distributed import run_flights


def main(argv=None):
    p = argparse.ArgumentParser(
        prog="python3 -m skysweep.distributed",
        description="Building-aware selective depth for many flights on a Dask cluster: one "
        "task per key-frame, outputs identical to `skysweep run` under OUT/<flight>/.",
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:8786)")
    where.add_argument("--local", type=int, metavar="N", help="a LocalCluster of N worker processes")
    p.add_argument("flights", nargs="+", help="flight folders (sparse/ + images/) or folders of them")
    p.add_argument("--out", required=True, help="output folder; each flight goes to OUT/<flight>/")
    p.add_argument("--threads-per-worker", type=int, default=1, help="--local: Dask threads per worker")
    p.add_argument("--start-method", choices=("fork", "spawn", "forkserver"), default=None,
                   help="--local: how worker processes start "
                        "(default: forkserver on Linux, else spawn)")
    p.add_argument("--threads-per-task", type=int, default=0,
                   help="library threads per key-frame; 0 = the host's cores / its Dask threads")
    p.add_argument("--model", default="", help="detector model (default: the shipped model)")
    p.add_argument("--rois-subdir", default="",
                   help="use RoI files FLIGHT/SUBDIR/<frame>.json instead of the detector")
    p.add_argument("--full", action="store_true", help="depth for the whole image, no detection")
    p.add_argument("--compare-full", action="store_true", help="also compute full-image depth")
    p.add_argument("--key-every", type=int, default=1, help="every N-th frame is a key-frame")
    p.add_argument("--score-threshold", type=float, default=0.5, help="minimum detection score")
    p.add_argument("--detect-scale", type=float, default=0.0,
                   help="detector input scale; 0 = the model's input size")
    p.add_argument("--min-depth", type=float, default=0.0, help="fixed depth range (metres)")
    p.add_argument("--max-depth", type=float, default=0.0, help="fixed depth range (metres)")
    p.add_argument("--depth-options", default="", help="DepthOptions JSON file")
    p.add_argument("--scale", type=float, default=None, help="depth processing scale (0, 1]")
    p.add_argument("--no-report", action="store_true", help="do not write report.html")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = p.parse_args(argv)

    depth = None
    if a.depth_options:
        with open(a.depth_options) as f:
            depth = skysweep.DepthOptions.from_json(f.read())
    if a.scale is not None:
        depth = depth or skysweep.DepthOptions()
        depth.scale = a.scale
    options = dict(
        model_path=a.model,
        full=a.full,
        compare_full=a.compare_full,
        key_every=a.key_every,
        score_threshold=a.score_threshold,
        detect_scale=a.detect_scale,
        min_depth=a.min_depth,
        max_depth=a.max_depth,
        write_report=not a.no_report,
    )
    if a.threads_per_task > 0:
        options["num_threads"] = a.threads_per_task
    try:
        r = run_flights(
            a.flights, a.out, scheduler=a.scheduler, local=a.local,
            threads_per_worker=a.threads_per_worker, rois_subdir=a.rois_subdir, depth=depth,
            progress=not a.no_progress, start_method=a.start_method, **options,
        )
    except (ValueError, OSError, RuntimeError) as e:
        print(f"skysweep.distributed: {e}", file=sys.stderr)
        return 1
    print(
        f"skysweep.distributed: {len(r.flights)} flights, {r.key_frames_total} key-frames "
        f"({r.key_frames_run} run, {r.key_frames_skipped} already done) in {r.wall_s:.1f} s"
        + (f", {r.key_frames_per_s:.2f} key-frames/s" if r.key_frames_run else "")
    )
    print(f"outputs: {a.out}/<flight>/ (summary.json, report.html, one folder per key-frame)")
    return 0


if __name__ == "__main__":
    code = main()
    # Everything is written and the cluster is closed: leave without the interpreter's teardown
    # of the Dask and skysweep modules, which alone takes longer than starting the workers.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
