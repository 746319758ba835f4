#!/usr/bin/env bash
# Per-key-frame latency of the end-to-end job at 960x540: ResNet-18 detection + selective
# depth with the stage breakdown, and the full-image depth time of the same key-frames in the same
# run (--compare-full). Target: <= 1 s per key-frame on a 2-core machine.
#   bench/run_pipeline_benchmark.sh BUILD_DIR [extra skysweep run args]
set -euo pipefail
build=${1:-build}
shift || true
bin="$build/bin/skysweep"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" synth flight --seed 3 --frames 11 --width 960 --height 540 --out "$work/flight" >/dev/null 2>&1
"$bin" run --sparse "$work/flight/sparse" --images "$work/flight/images" --out "$work/run" \
  --compare-full --no-report --threads 2 "$@" >/dev/null
python3 - "$work/run/summary.json" <<'PY'
import json, statistics, sys
s = json.load(open(sys.argv[1]))
ks = s["key_frames"]
def med(key):
    return statistics.median(k[key] for k in ks)
stages = sorted({n for k in ks for n in k["timings_ms"]})
print(f"skysweep run, 960x540, {len(ks)} key-frames, threads {s['options']['num_threads']}, "
      f"SIMD {s['options']['simd']}, planes {s['options']['depth']['plane_sets'][0]['num_planes']}, "
      f"scale {s['options']['depth']['scale']}")
print("median per key-frame (ms):")
for n in stages:
    print(f"  {n:22s} {statistics.median(k['timings_ms'].get(n, 0.0) for k in ks):8.1f}")
lat, full, share = med("latency_ms"), med("full_depth_ms"), med("roi_area_share")
sel = statistics.median(k["timings_ms"]["depth"] for k in ks)
print(f"latency (detection + selective depth): {lat:.0f} ms   (target <= 1000 ms: "
      f"{'met' if lat <= 1000 else 'NOT met'})")
print(f"full-image depth in the same run:      {full:.0f} ms")
print(f"selective depth / full depth:          {sel / full:.2f}  at RoI share {share:.2f} "
      f"(target <= share + 0.1 = {share + 0.1:.2f}: {'met' if sel / full <= share + 0.1 else 'NOT met'})")
print(f"agreement inside RoIs (within 1 plane): {statistics.median(k['agreement_within_one_plane'] for k in ks):.3f}")
PY
