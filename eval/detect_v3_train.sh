#!/bin/sh
# Detector v3: the shipped MobileNetV3-FPN detector fine-tuned end to end (backbone blocks 5-16
# trainable on plain weights at 0.1x the head learning rate, boxes and masks jointly) on data that
# labels every building by what the frame shows: synthetic scenes plus synthetic flights at the
# heights and tilts `run` sees, and the real sets. Resumable: run it again to continue
# (checkpoint in build-detect/v3/). Run from the repository root after `make build`.
#   nice -n 19 eval/detect_v3_train.sh            # TIME_LIMIT (s) bounds one sitting
set -e
B=${B:-build/bin/skysweep}
D=build-detect/data
# 1. synthetic scenes (train / val of disjoint scene seeds), labelled by visible pixels
[ -d $D/synth3 ] || $B synth dataset --train 1200 --val 80 --width 768 --height 432 \
  --supersampling 1 --seed 7001 --threads 2 --out $D/synth3
# 2. synthetic flights (seeds 2001-2008; held-out flights use other seeds): low oblique strips
#    whose frames are cut by large buildings, 13 frames each
i=0
for alt in 50 70 90 60 80 100 55 75; do
  i=$((i + 1))
  tilt=$((35 + (i * 7) % 25))
  [ -d $D/flight3_$i ] || $B synth flight --seed $((2000 + i)) --frames 13 --width 768 --height 432 \
    --altitude $alt --off-nadir $tilt --speed 6 --heading $((i * 40)) --out $D/flight3_$i >/dev/null
done
# 3. fine-tuning from the v2 model (models/building_mobilenetv3_v3_train.json: init_model
#    models/building_mobilenetv3_v2.skym), resumable from build-detect/v3/checkpoint.pt
$B train --config models/building_mobilenetv3_v3_train.json --resume --time-limit "${TIME_LIMIT:-0}"
M=build-detect/v3/building_mobilenetv3.skym
grep -q "^trained 12000 iterations\|after 12000 iterations" build-detect/v3/train_log.txt 2>/dev/null || exit 0
# 4. evaluation against the v2 model, on the held-out sets (synthetic val of other scene seeds,
#    Inria BR quadrant, EPFL rooftop test split), and selective depth on two synthetic flights
for m in models/building_mobilenetv3_v2.skym $M; do
  t=$(basename $m .skym)
  $B eval-detect --model $m --coco $D/synth3/val/annotations.json --images $D/synth3/val/images \
    --out build-detect/eval/$t/synth --title "$t synth val"
  $B eval-detect --model $m --dataset models/inria_val_br.json --out build-detect/eval/$t/inria
  $B eval-detect --model $m --dataset models/epfl_test.json --out build-detect/eval/$t/epfl
  for seed in 11 12; do python3 bench/selective_pays.py --seed $seed build -- --model $m; done
done
# 5. shipping: cp $M models/building_mobilenetv3.skym (and its log to
#    models/building_mobilenetv3_v3_train_log.txt) when the figures above are better
