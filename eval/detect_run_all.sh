#!/bin/sh
# Reproduces the shipped detector and its figures (docs/detector.md). Run from the repository root
# after `cmake -S . -B build-detect -DCMAKE_BUILD_TYPE=Release && cmake --build build-detect -j2
# --target skysweep detector_benchmark`. Times are for the 2-core shared machine of the session.
set -e
B=build-detect/bin/skysweep
# 1. synthetic data: 400 train / 80 val images of disjoint scene seeds, 768x432
$B synth dataset --train 400 --val 80 --width 768 --height 432 --supersampling 1 --seed 2026 \
  --threads 1 --out build-detect/data/synth
# 2. training, stage 1: from scratch, 1 thread until a time limit, then resume on 2 threads (the
#    first session's schedule; its model is the one of commit 1c605e5)
$B train --config models/building_resnet18_train.json --threads 1 --time-limit 1865
$B train --config models/building_resnet18_train.json --resume --threads 2 --time-limit 1055
$B train --config models/building_resnet18_train.json --resume --threads 2 --time-limit 1320
# 2b. stage 2 (second session): continue from the stage-1 weights with a new schedule (init_model),
#    synthetic weight 0.7, synthetic scales {0.6, 0.8, 1.0, 1.2}; 1 thread (the other core trained
#    the Table 1 models, eval/detect_table1.sh), then the result becomes the shipped model
mkdir -p build-detect/continue
git show 1c605e5:models/building_resnet18.skym > build-detect/continue/init.skym
$B train --config models/building_resnet18_continue.json --threads 1
cp build-detect/continue/building_resnet18.skym models/building_resnet18.skym
# 3. evaluation: synthetic val split (unseen scene seeds) and the Inria bottom-right quadrant
$B eval-detect --model models/building_resnet18.skym --coco build-detect/data/synth/val/annotations.json \
  --images build-detect/data/synth/val/images --out eval/detect_synth_val --title "ResNet-18, synth val"
$B eval-detect --model models/building_resnet18.skym --dataset models/inria_val_br.json \
  --out eval/detect_inria_br --title "ResNet-18, Inria BR"
# 4. inference time at 960x540, 2 threads (ResNet-18 beside VGG-16)
SKYSWEEP_DETECT_MODEL=models/building_resnet18.skym build-detect/src/detect/detector_benchmark
