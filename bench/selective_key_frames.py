#!/usr/bin/python3
"""Selective against full-image depth on every key-frame of a `skysweep run`, steady state.

For each key-frame of RUN_DIR (a `skysweep run` output: summary.json and NNNNNN/rois.json with
each box's depth sweep) it rebuilds the key-frame's five-view bundle from FLIGHT (sparse/ and
images/), and runs one DepthEngine alternately on the full image and on the run's boxes with
their own depth ranges (as `skysweep run` passes them), REPS times each. It prints per key-frame
the box share, the fastest run of each and their ratio, whether the engine matched the whole
image (the cheaper plan), and the stage sums over the key-frames. The depth range of each
key-frame comes from the sparse points, as in `skysweep run`.

    bench/selective_key_frames.py RUN_DIR FLIGHT [--scale 0.5] [--reps 5] [--options JSON]
                                  [--build build]
"""
import argparse
import json
import os
import sys


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("flight")
    p.add_argument("--scale", type=float, default=0.5)
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--options", default="{}", help="extra DepthOptions fields (JSON)")
    p.add_argument("--build", default="build")
    a = p.parse_args()
    sys.path.insert(0, os.path.join(a.build, "python"))
    import numpy as np
    from PIL import Image
    import skysweep as ss

    model = ss.read_model(os.path.join(a.flight, "sparse"))
    names = model.image_names()
    summary = json.load(open(os.path.join(a.run_dir, "summary.json")))
    totals = {"selective": 0.0, "full": 0.0}
    stages = {"selective": {}, "full": {}}
    print(f"{'key-frame':10s} {'boxes':>5s} {'share':>5s} {'selective ms':>12s} {'full ms':>8s} "
          f"{'ratio':>5s}  plan")
    for k in summary["key_frames"]:
        i = names.index(k["name"])
        if i < 2 or i + 2 >= len(names):
            continue
        views = names[i - 2:i + 3]
        images = [np.array(Image.open(os.path.join(a.flight, "images", n)).convert("RGB"))
                  for n in views]
        cameras = [model.camera(n) for n in views]
        lo, hi = ss.depth_range_from_points(model.camera(k["name"]), model.points3d)
        engine = ss.DepthEngine(ss.DepthOptions(scale=a.scale, min_depth=lo, max_depth=hi,
                                                **json.loads(a.options)))
        stem = os.path.splitext(k["name"])[0]
        boxes = json.load(open(os.path.join(a.run_dir, stem, "rois.json")))["rois"]
        rois = [(r["x0"], r["y0"], r["x1"], r["y1"]) for r in boxes]
        ranges = [tuple(r["depth_sweep"]["range"]) if r["depth_sweep"]["own_range"] else (0, 0)
                  for r in boxes]
        runs = {"full": [], "selective": []}
        for _ in range(a.reps):  # alternating, so both see the same machine
            runs["full"].append(engine.run(images, cameras))
            runs["selective"].append(engine.run(images, cameras, rois=rois, roi_ranges=ranges))
        best = {}
        for label, results in runs.items():
            r = min(results, key=lambda x: sum(x.timings.values()))
            best[label] = r
            totals[label] += sum(r.timings.values())
            for s, ms in r.timings.items():
                stages[label][s] = stages[label].get(s, 0.0) + ms
        sel, full = (sum(best[x].timings.values()) for x in ("selective", "full"))
        whole = getattr(best["selective"], "matched_whole_image", None)  # None: an older build
        plan = "-" if whole is None else "whole image" if whole else "boxes"
        print(f"{stem:10s} {len(rois):5d} {best['selective'].roi_area_share:5.2f} {sel:12.1f} "
              f"{full:8.1f} {sel / full:5.2f}  {plan}")
    print(f"all key-frames: selective {totals['selective']:.0f} ms, full {totals['full']:.0f} ms, "
          f"ratio {totals['selective'] / totals['full']:.2f}")
    for s in stages["full"]:
        print(f"  {s:12s} selective {stages['selective'].get(s, 0):7.1f}  full "
              f"{stages['full'][s]:7.1f}")


if __name__ == "__main__":
    sys.exit(main())
