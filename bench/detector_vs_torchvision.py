#!/usr/bin/python3
"""Detector speed against the peer: torchvision's fasterrcnn_mobilenet_v3_large_fpn (and the same
network as a Mask R-CNN, for the rows with masks; random weights) and skysweep's MobileNetV3-FPN
detector on the same 960x540 frame, the same thread count, in one run; prints the median times and
their ratio under both allocator settings, each applied to both sides:

  glibc defaults     skysweep with SKYSWEEP_MALLOC=system, torchvision as it is;
  raised thresholds  skysweep's own policy (core/allocator.h), torchvision with the same
                     thresholds through GLIBC_TUNABLES.

    bench/detector_vs_torchvision.py [BUILD_DIR] [--threads 2] [--repeats 5]

Input sizes: "model size" resizes the frame to the model's input (long side 768; torchvision with
min_size=432, max_size=768), "full size" keeps 960x540. Masks: at most 100 boxes, score >= 0, on
both sides. skysweep's times come from BUILD_DIR/src/detect/detector_benchmark (Google Benchmark
JSON); SKYSWEEP_DETECT_MODEL selects a trained model (the shipped one has a mask head).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

# core/allocator.h's policy as glibc tunables: thresholds, top pad, one arena, huge-page heap.
TUNABLES = ("glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=1073741824:"
            "glibc.malloc.top_pad=268435456:glibc.malloc.arena_max=1:glibc.malloc.hugetlb=1")
SIZES = {"model_size": (432, 768), "full_size": (540, 960)}


def torchvision_ms(proposals, threads, repeats, size, masks):
    import torch
    import torchvision
    from torchvision.models.detection import MaskRCNN

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    min_size, max_size = SIZES[size]
    kwargs = dict(min_size=min_size, max_size=max_size, rpn_pre_nms_top_n_test=1000,
                  rpn_post_nms_top_n_test=proposals, box_score_thresh=0.0,
                  box_detections_per_img=100)
    model = torchvision.models.detection.fasterrcnn_mobilenet_v3_large_fpn(
        weights=None, weights_backbone=None, num_classes=2, **kwargs)
    if masks:  # the same backbone, anchors and heads, plus torchvision's mask branch
        model = MaskRCNN(model.backbone, num_classes=2,
                         rpn_anchor_generator=model.rpn.anchor_generator,
                         rpn_score_thresh=0.05, **kwargs)
    model.eval()
    image = torch.rand(3, 540, 960)
    times = []
    with torch.no_grad():
        model([image])  # warm-up
        for _ in range(repeats):
            t = time.perf_counter()
            model([image])
            times.append((time.perf_counter() - t) * 1000)
    return statistics.median(times)


def skysweep_ms(build_dir, repeats, env):
    binary = os.path.join(build_dir, "src", "detect", "detector_benchmark")
    out = subprocess.run(
        [binary, "--benchmark_filter=mobilenet_v3_fpn", "--benchmark_format=json",
         f"--benchmark_repetitions={repeats}", "--benchmark_report_aggregates_only=true"],
        check=True, capture_output=True, text=True, env=env).stdout
    result = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            result[b["run_name"].split("/")[1]] = b["real_time"]  # BM_Detect/<name>/iterations:5
    return result


def peer_in_subprocess(args, env, proposals, size, masks):
    out = subprocess.run(
        [sys.executable, __file__, "--peer", f"{proposals},{size},{int(masks)}",
         "--threads", str(args.threads), "--repeats", str(args.repeats)],
        check=True, capture_output=True, text=True, env=env).stdout
    return float(out.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build_dir", nargs="?", default="build")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--peer", help=argparse.SUPPRESS)  # internal: one torchvision timing
    args = parser.parse_args()
    if args.peer:
        proposals, size, masks = args.peer.split(",")
        print(torchvision_ms(int(proposals), args.threads, args.repeats, size, masks == "1"))
        return 0
    base = {k: v for k, v in os.environ.items() if k not in ("GLIBC_TUNABLES", "SKYSWEEP_MALLOC")}
    settings = [("glibc defaults", dict(base, SKYSWEEP_MALLOC="system"), base),
                ("raised thresholds", base, dict(base, GLIBC_TUNABLES=TUNABLES))]
    print(f"960x540 frame, {args.threads} threads, median of {args.repeats}")
    rows = [(p, s, m) for p in (300, 1000) for s in SIZES for m in (False, True)]
    for label, ours_env, peer_env in settings:
        ours = skysweep_ms(args.build_dir, args.repeats, ours_env)
        print(f"\n{label}:")
        print(f"  {'input':10s} {'proposals':>9s} {'masks':>5s} {'torchvision ms':>14s} "
              f"{'skysweep ms':>11s} {'ratio':>6s}")
        for proposals, size, masks in rows:
            name = f"mobilenet_v3_fpn_960x540_{size}_{proposals}" + ("_masks" if masks else "")
            if name not in ours:
                continue
            peer = peer_in_subprocess(args, peer_env, proposals, size, masks)
            print(f"  {size:10s} {proposals:9d} {'yes' if masks else 'no':>5s} {peer:14.0f} "
                  f"{ours[name]:11.0f} {ours[name] / peer:6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
