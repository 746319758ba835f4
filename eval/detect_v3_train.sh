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
# 3. fine-tuning (models/building_mobilenetv3_v3_train.json), resumable: the checkpoint committed in
#    models/v3_training/ (in 20 MB parts) continues when build-detect/v3 has none (a fresh clone)
C=models/v3_training/checkpoint.pt.part00
if [ ! -f build-detect/v3/checkpoint.pt ] && [ -f $C ]; then
  mkdir -p build-detect/v3 && cat models/v3_training/checkpoint.pt.part* > build-detect/v3/checkpoint.pt
  [ -f models/v3_training/train_log.txt ] && cp models/v3_training/train_log.txt build-detect/v3/
fi
$B train --config models/building_mobilenetv3_v3_train.json --resume --time-limit "${TIME_LIMIT:-0}"
