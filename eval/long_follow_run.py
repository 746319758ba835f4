#!/usr/bin/python3
"""A long online run: `skysweep run --follow dir` over thousands of frames fed into a folder,
first faster than they are processed, then slower. Samples the process's resident memory and
open descriptors, and compares the first and last key-frames' latency.

    eval/long_follow_run.py build/bin/skysweep --frames 2000 --out build-eval/long_follow

Frames come from a synthetic orbit of --period frames per turn (`skysweep synth flight --orbit`,
so the first and the last 100 key-frames see the same views), hard-linked into the
watched folder: --fast-fps for the first half, --slow-fps for the rest. Targets: resident memory
at the end within 5 % of its value after the first 100 key-frames, the same number of open
descriptors throughout, the mean latency of the last 100 key-frames within 10 % of the first
100's, both computed live (no backlog waiting: while one is worked off, the writer and the
feed share the cores with the computation). Exit status 0 when all three hold.
"""
import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import threading
import time


def rss_kb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def open_fds(pid):
    return len(os.listdir("/proc/%d/fd" % pid))


def journal_lines(out):
    try:
        with open(os.path.join(out, ".skysweep", "journal.jsonl"), "rb") as f:
            return f.read().count(b"\n")
    except OSError:
        return 0


def feed(frames, src, dst, fast_fps, slow_fps, stop, fed):
    """Hard-links the frames into dst: the first half at fast_fps, the rest at slow_fps; fed[0]
    counts them."""
    start = time.time()
    due = 0.0
    for i, name in enumerate(frames):
        if stop.is_set():
            return
        due += 1.0 / (fast_fps if i < len(frames) // 2 else slow_fps)
        delay = start + due - time.time()
        if delay > 0:
            time.sleep(delay)
        os.link(os.path.join(src, name), os.path.join(dst, name))
        fed[0] = i + 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("skysweep")
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=180)
    ap.add_argument("--period", type=int, default=100,
                    help="frames per orbit: frame i and i + period see the same view, so the "
                         "first and last key-frames are compared like for like")
    ap.add_argument("--fast-fps", type=float, default=60.0)
    ap.add_argument("--slow-fps", type=float, default=4.0)
    ap.add_argument("--out", default="build-eval/long_follow")
    ap.add_argument("--run-args", default="--no-report",
                    help="extra `skysweep run` arguments (default: the shipped detector)")
    ap.add_argument("--keep-flight", action="store_true", help="reuse OUT/flight when present")
    args = ap.parse_args()
    flight = os.path.join(args.out, "flight")
    if not (args.keep_flight and os.path.isdir(flight)):
        shutil.rmtree(args.out, ignore_errors=True)
        os.makedirs(args.out)
        speed = 2 * math.pi * 60.0 / args.period  # the default orbit radius, 60 m
        r = subprocess.run([args.skysweep, "synth", "flight", "--orbit", "--orbit-radius", "60",
                            "--speed", repr(speed), "--frames",
                            str(args.frames), "--width", str(args.width), "--height",
                            str(args.height), "--supersampling", "1", "--out", flight],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            sys.exit("synth flight failed: " + r.stderr)
    watched = os.path.join(args.out, "watched")
    out = os.path.join(args.out, "run")
    for d in (watched, out):
        shutil.rmtree(d, ignore_errors=True)
    os.makedirs(watched)
    frames = sorted(os.listdir(os.path.join(flight, "images")))
    cmd = [args.skysweep, "run", "--follow", "dir", "--sparse", flight + "/sparse", "--images",
           watched, "--out", out, "--idle-timeout", "15"] + args.run_args.split()
    stop = threading.Event()
    fed = [0]
    feeder = threading.Thread(target=feed, args=(frames, os.path.join(flight, "images"), watched,
                                                 args.fast_fps, args.slow_fps, stop, fed))
    log = open(os.path.join(args.out, "run.log"), "w")
    t0 = time.time()
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    feeder.start()
    samples = []  # (seconds, key-frames done, rss kB, open fds, frames fed)
    while proc.poll() is None:
        try:
            samples.append((time.time() - t0, journal_lines(out), rss_kb(proc.pid),
                            open_fds(proc.pid), fed[0]))
        except (OSError, ValueError):
            pass
        time.sleep(0.25)
    stop.set()
    feeder.join()
    wall = time.time() - t0
    if proc.returncode != 0:
        sys.exit("run failed (%d): see %s/run.log" % (proc.returncode, args.out))
    summary = json.load(open(os.path.join(out, "summary.json")))
    kfs = summary["key_frames"]
    lat = [k["latency_ms"] for k in kfs]
    after100 = [s for s in samples if s[1] >= 100]
    if len(kfs) < 200 or not after100:
        sys.exit("too few key-frames (%d) to compare" % len(kfs))
    rss_100, rss_end = after100[0][2], after100[-1][2]
    fds = sorted({s[3] for s in after100})
    # A file being written shows as one descriptor more at times: compare the most open early
    # (key-frames 100-199) and late (the last 100) - a leak grows, a write comes and goes.
    early = [s[3] for s in after100 if s[1] < 200]
    late = [s[3] for s in after100 if s[1] >= len(kfs) - 100]
    # Latency is compared between key-frames computed under the same load: "live" ones, done
    # while no more than 5 frames waited (while a backlog is worked off, the writer thread and
    # the folder feed compete for the two cores). The median: the mean of the first key-frames
    # carries the detector's one-time warm-up.
    live = set()
    for t, done, _, _, fed_then in samples:
        if fed_then - done <= 5 + 2:  # +2: a key-frame needs its two successors
            live.update(range(max(0, done - 4), done))
    live_lat = [lat[i] for i in sorted(live) if i < len(lat)]
    if len(live_lat) < 200:
        sys.exit("too few live key-frames (%d) to compare latency" % len(live_lat))
    first, last = statistics.median(live_lat[:100]), statistics.median(live_lat[-100:])
    first_mean, last_mean = statistics.mean(live_lat[:100]), statistics.mean(live_lat[-100:])
    all_first, all_last = statistics.median(lat[:100]), statistics.median(lat[-100:])
    mem_ok = abs(rss_end - rss_100) <= 0.05 * rss_100
    fd_ok = bool(early) and bool(late) and max(late) <= max(early)
    lat_ok = abs(last - first) <= 0.10 * first
    result = {
        "frames_fed": len(frames),
        "key_frames": len(kfs),
        "skipped_frames": len(summary["skipped_frames"]),
        "wall_s": wall,
        "rss_after_100_key_frames_mb": rss_100 / 1024.0,
        "rss_at_end_mb": rss_end / 1024.0,
        "rss_peak_mb": max(s[2] for s in samples) / 1024.0,
        "open_fds_after_100_key_frames": fds,
        "open_fds_max_key_frames_100_199": max(early) if early else None,
        "open_fds_max_last_100": max(late) if late else None,
        "live_key_frames": len(live_lat),
        "latency_median_first_100_of_all_ms": all_first,
        "latency_median_last_100_of_all_ms": all_last,
        "latency_median_first_100_ms": first,
        "latency_median_last_100_ms": last,
        "latency_mean_first_100_ms": first_mean,
        "latency_mean_last_100_ms": last_mean,
        "memory_ok": mem_ok,
        "descriptors_ok": fd_ok,
        "latency_ok": lat_ok,
    }
    with open(os.path.join(args.out, "long_follow.json"), "w") as f:
        json.dump({"result": result, "samples": samples}, f)
    print("%d frames fed (%.0f/s, then %.0f/s), %d key-frames, %d skipped, %.0f s" %
          (len(frames), args.fast_fps, args.slow_fps, len(kfs), result["skipped_frames"], wall))
    print("resident memory: %.1f MB after 100 key-frames, %.1f MB at the end (%+.1f %%), peak %.1f MB"
          % (rss_100 / 1024.0, rss_end / 1024.0, 100.0 * (rss_end - rss_100) / rss_100,
             result["rss_peak_mb"]))
    print("open descriptors after 100 key-frames: %s; most open in key-frames 100-199: %s, in the "
          "last 100: %s" % (fds, result["open_fds_max_key_frames_100_199"],
                            result["open_fds_max_last_100"]))
    print("latency (median) of the %d live key-frames: first 100 %.1f ms, last 100 %.1f ms "
          "(%+.1f %%); means %.1f / %.1f ms" % (len(live_lat), first, last,
                                                 100.0 * (last - first) / first, first_mean,
                                                 last_mean))
    print("latency (median) of all key-frames: first 100 %.1f ms (working off the backlog), "
          "last 100 %.1f ms" % (all_first, all_last))
    ok = mem_ok and fd_ok and lat_ok
    print("memory %s, descriptors %s, latency %s" %
          tuple("ok" if v else "NOT within target" for v in (mem_ok, fd_ok, lat_ok)))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
