#!/usr/bin/python3
"""Does selective depth pay for its detector? One synthetic flight, three runs of `skysweep run`:
the default (detector + RoIs carried between key-frames), --detect-every 1 (the detector on every
key-frame) and --full (whole-image depth, no detector). Prints wall times and their ratio, the
share of the key-frames' building pixels that got a depth, box recall against the ground truth,
and how often a building keeps its id.

    bench/selective_pays.py [BUILD_DIR] [--seed 11] [--frames 25] [--width 960 --height 540]
                            [--key-every 2] [--scale 0.5] [-- extra skysweep run args]

Ground truth comes from the flight: masks/NNNNNN.png (16-bit building instance ids) and
annotations.json (visible boxes, instance_id; ignore-flagged buildings excluded from recall).
A building pixel "gets a depth" when the depth map (at the depth resolution, pixel centres
sampled from the mask) is > 0 there.
"""
import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from PIL import Image


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    assert kind == b"Pf", path
    return np.flipud(data.reshape(h, w))


def run(cmd):
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def iou(a, b):
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def ground_truth(flight):
    coco = json.load(open(os.path.join(flight, "annotations.json")))
    names = {im["id"]: im["file_name"] for im in coco["images"]}
    boxes = collections.defaultdict(list)
    for a in coco["annotations"]:
        if a.get("iscrowd", 0) or a.get("ignore", 0):
            continue
        x, y, w, h = a["bbox"]
        boxes[os.path.splitext(names[a["image_id"]])[0]].append((a["instance_id"],
                                                                  (x, y, x + w, y + h)))
    return boxes


def evaluate(run_dir, flight, gt_boxes):
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    covered = total = found = gt_count = 0
    ids = collections.defaultdict(list)  # instance -> building ids of its matched boxes
    detector_runs = 0
    for k in summary["key_frames"]:
        stem = os.path.splitext(k["name"])[0]
        detector_runs += k.get("rois_from", "") not in ("", "carried")
        mask = np.array(Image.open(os.path.join(flight, "masks", stem + ".png"))).astype(np.int64)
        depth = read_pfm(os.path.join(run_dir, stem, "depth.pfm"))
        h, w = depth.shape
        ys = ((np.arange(h) + 0.5) * mask.shape[0] / h).astype(int)
        xs = ((np.arange(w) + 0.5) * mask.shape[1] / w).astype(int)
        m = mask[np.ix_(ys, xs)] > 0
        covered += int(np.count_nonzero(m & (depth > 0)))
        total += int(np.count_nonzero(m))
        rois_path = os.path.join(run_dir, stem, "rois.json")
        rois = json.load(open(rois_path))["rois"] if os.path.exists(rois_path) else []
        for inst, g in gt_boxes.get(stem, []):
            gt_count += 1
            best, best_iou = None, 0.5
            for r in rois:
                v = iou(g, (r["x0"], r["y0"], r["x1"], r["y1"]))
                if v >= best_iou:
                    best, best_iou = r, v
            if best is not None:
                found += 1
                ids[inst].append(best.get("building_id", 0))
    # Ids only exist when buildings are carried (detect_every > 1): None otherwise.
    with_ids = {k: v for k, v in ids.items() if any(v)}
    kept = sum(collections.Counter(v).most_common(1)[0][1] for v in with_ids.values())
    seen = sum(len(v) for v in with_ids.values())
    return {"wall_s": summary["totals"]["wall_s"], "coverage": covered / max(1, total),
            "recall": found / max(1, gt_count), "id_kept": kept / seen if seen else None,
            "key_frames": len(summary["key_frames"]), "detector_runs": detector_runs}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("build_dir", nargs="?", default="build")
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--frames", type=int, default=25)
    p.add_argument("--width", type=int, default=960)
    p.add_argument("--height", type=int, default=540)
    p.add_argument("--key-every", type=int, default=2)
    p.add_argument("--scale", type=float, default=0.5)
    p.add_argument("--keep", help="keep the runs in this folder")
    p.add_argument("extra", nargs="*", help="extra skysweep run arguments (after --)")
    a = p.parse_args()
    binary = os.path.join(a.build_dir, "bin", "skysweep")
    work = a.keep or tempfile.mkdtemp(prefix="selective_pays_")
    flight = os.path.join(work, "flight")
    if not os.path.isdir(flight):
        subprocess.run([binary, "synth", "flight", "--seed", str(a.seed), "--frames", str(a.frames),
                        "--width", str(a.width), "--height", str(a.height), "--out", flight],
                       check=True, stdout=subprocess.DEVNULL)
    base = [binary, "run", "--sparse", os.path.join(flight, "sparse"), "--images",
            os.path.join(flight, "images"), "--key-every", str(a.key_every), "--scale",
            str(a.scale), "--no-report"] + a.extra
    gt = ground_truth(flight)
    results = {}
    for label, extra in [("selective (default)", []), ("detect every key-frame",
                                                       ["--detect-every", "1"]),
                         ("full", ["--full"])]:
        out = os.path.join(work, label.split()[0] + ("1" if "every" in label else ""))
        wall = run(base + ["--out", out] + extra)
        results[label] = evaluate(out, flight, gt)
        results[label]["process_s"] = wall
    print(f"flight seed {a.seed}, {a.frames} frames {a.width}x{a.height}, key-every {a.key_every}, "
          f"scale {a.scale}")
    print(f"{'run':26s} {'wall s':>7s} {'key-frames':>10s} {'detector':>8s} {'building px':>11s} "
          f"{'recall':>6s} {'id kept':>7s}")
    for label, r in results.items():
        print(f"{label:26s} {r['process_s']:7.2f} {r['key_frames']:10d} {r['detector_runs']:8d} "
              f"{r['coverage']:11.3f} {r['recall']:6.3f} "
              f"{'-' if r['id_kept'] is None else format(r['id_kept'], '7.3f'):>7s}")
    full = results["full"]["process_s"]
    sel = results["selective (default)"]["process_s"]
    print(f"selective / full wall time: {sel / full:.2f} (target <= 0.5)")
    print(f"building pixels with depth, selective: {results['selective (default)']['coverage']:.3f} "
          "(target >= 0.90)")


if __name__ == "__main__":
    sys.exit(main())
