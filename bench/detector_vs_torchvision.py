#!/usr/bin/python3
"""Detector speed against the peer: torchvision's fasterrcnn_mobilenet_v3_large_fpn (random weights,
min_size=540, max_size=960) and skysweep's MobileNetV3-FPN detector on the same 960x540 frame, the
same thread count, in one run; prints the median times and their ratio.

    bench/detector_vs_torchvision.py [BUILD_DIR] [--threads 2] [--repeats 5]

skysweep's times come from BUILD_DIR/src/detect/detector_benchmark (Google Benchmark JSON); set
SKYSWEEP_DETECT_MODEL to time a trained model instead of random weights.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time


def torchvision_ms(proposals, threads, repeats):
    import torch
    import torchvision

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = torchvision.models.detection.fasterrcnn_mobilenet_v3_large_fpn(
        weights=None, weights_backbone=None, num_classes=2, min_size=540, max_size=960,
        rpn_pre_nms_top_n_test=1000, rpn_post_nms_top_n_test=proposals)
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


def skysweep_ms(build_dir, repeats):
    binary = os.path.join(build_dir, "src", "detect", "detector_benchmark")
    out = subprocess.run(
        [binary, "--benchmark_filter=mobilenet", "--benchmark_format=json",
         f"--benchmark_repetitions={repeats}", "--benchmark_report_aggregates_only=true"],
        check=True, capture_output=True, text=True).stdout
    result = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            result[b["run_name"].split("/")[0].replace("BM_Detect/", "")] = b["real_time"]
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build_dir", nargs="?", default="build")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    ours = skysweep_ms(args.build_dir, args.repeats)
    print(f"960x540 frame, {args.threads} threads, median of {args.repeats}")
    for proposals in (300, 1000):
        peer = torchvision_ms(proposals, args.threads, args.repeats)
        print(f"torchvision fasterrcnn_mobilenet_v3_large_fpn, {proposals} proposals: {peer:.0f} ms")
        for size in ("model_size", "full_size"):
            name = f"mobilenet_v3_fpn_960x540_{size}_{proposals}"
            if name in ours:
                print(f"  skysweep {name}: {ours[name]:.0f} ms  ratio {ours[name] / peer:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
