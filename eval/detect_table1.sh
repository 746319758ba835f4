#!/bin/sh
# The structure of the paper's Table 1 (Ruf et al. 2018): the same detector and schedule trained on
# the source domain only (Conf1: synthetic), the target domain only (Conf2: the Inria crop's
# TL/TR/BL quadrants) and both (Conf3), each evaluated on the synthetic val split (unseen scene
# seeds) and the real val quadrant (Inria BR). Results: eval/table1/, docs/detector_table1_*.png.
# Run from the repository root after the build of eval/detect_run_all.sh and its step 1 (data).
# Times: ~25 min per training on one thread of the 2-core machine (the three ran one after the
# other, on one core, beside the shipped model's training on the other; in that session Conf1 hit
# a 1850 s time limit at 1345 and was resumed to 1600 with --resume, which continues exactly).
set -e
B=build-detect/bin/skysweep
V=build-detect/data/synth/val
for c in conf1_synth conf2_real conf3_both; do
  if [ "${SKIP_TRAIN:-0}" != 1 ]; then
    $B train --config models/table1/$c.json --threads 1
  fi
  $B eval-detect --model build-detect/table1/$c.skym --coco $V/annotations.json --images $V/images \
    --out eval/table1/${c}_synth_val --title "$c, synth val"
  $B eval-detect --model build-detect/table1/$c.skym --dataset models/inria_val_br.json \
    --out eval/table1/${c}_inria_br --title "$c, Inria BR"
  cp build-detect/table1/$c/train_log.txt eval/table1/${c}_train_log.txt
done
for v in synth_val inria_br; do
  $B plot-pr --title "Table 1 configurations, $v (IoU 0.5)" \
    --curve "Conf1 synthetic only=eval/table1/conf1_synth_$v/pr_curve.csv" \
    --curve "Conf2 real only=eval/table1/conf2_real_$v/pr_curve.csv" \
    --curve "Conf3 both=eval/table1/conf3_both_$v/pr_curve.csv" \
    --out docs/detector_table1_$v.png
done
