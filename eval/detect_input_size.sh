#!/bin/sh
# AP50 / AP75 of a model at network input long sides 384-960 on the held-out
# sets (synthetic val, Inria BR quadrant, EPFL rooftop test): the curve the model's default input
# size is chosen from (docs/detector.md). Run from the repository root after `make build`.
#   eval/detect_input_size.sh [MODEL] [SYNTH_VAL_DIR]
set -e
B=${B:-build/bin/skysweep}
M=${1:-models/building_mobilenetv3.skym}
V=${2:-build-detect/data/synth3/val}
O=${OUT:-build-detect/input_size}
for L in 384 512 640 768 960; do
  $B eval-detect --model $M --coco $V/annotations.json --images $V/images --long-side $L \
    --out $O/synth_val_$L --title "synth val, long side $L" >/dev/null
  $B eval-detect --model $M --dataset models/inria_val_br.json --long-side $L \
    --out $O/inria_br_$L --title "Inria BR, long side $L" >/dev/null
  $B eval-detect --model $M --dataset models/epfl_test.json --long-side $L \
    --out $O/epfl_test_$L --title "EPFL test, long side $L" >/dev/null
done
/usr/bin/python3 - "$O" <<'PY'
import json, sys
o = sys.argv[1]
print("| input long side | synth val AP50 / AP75 | Inria BR AP50 / AP75 | EPFL test AP50 / AP75 |")
print("| --- | --- | --- | --- |")
for L in (384, 512, 640, 768, 960):
    m = {s: json.load(open(f"{o}/{s}_{L}/metrics.json")) for s in ("synth_val", "inria_br", "epfl_test")}
    cells = [f"{m[s]['ap50']:.3f} / {m[s]['ap75']:.3f}" for s in ("synth_val", "inria_br", "epfl_test")]
    print(f"| {L} | " + " | ".join(cells) + " |")
PY
