#!/bin/sh
# The paper's Table 1 with the pretrained MobileNetV3-FPN detector: the same schedule (2000
# iterations, configs in models/table1_v2/) on the source domain only (Conf1: synthetic), the
# target domain only (Conf2: the real training sets) and both (Conf3), plus Conf3 from random
# weights; each evaluated on the synthetic val split, the Inria BR quadrant and the EPFL test split
# (cross-city). Run from the repository root after steps 1-2 of eval/detect_v2_run_all.sh.
set -e
B=${B:-build/bin/skysweep}
V=build-detect/data/synth/val
for c in conf1_synth conf2_real conf3_both conf3_both_scratch; do
  [ "${SKIP_TRAIN:-0}" = 1 ] || $B train --config models/table1_v2/$c.json
  M=build-detect/table1_v2/$c.skym
  $B eval-detect --model $M --coco $V/annotations.json --images $V/images --out eval/table1_v2/${c}_synth_val
  $B eval-detect --model $M --dataset models/inria_val_br.json --out eval/table1_v2/${c}_inria_br
  $B eval-detect --model $M --dataset models/epfl_test.json --out eval/table1_v2/${c}_epfl_test
done
for v in synth_val inria_br epfl_test; do
  $B plot-pr --title "Table 1, MobileNetV3-FPN, $v (IoU 0.5)" \
    --curve "Conf1 synthetic only=eval/table1_v2/conf1_synth_$v/pr_curve.csv" \
    --curve "Conf2 real only=eval/table1_v2/conf2_real_$v/pr_curve.csv" \
    --curve "Conf3 both=eval/table1_v2/conf3_both_$v/pr_curve.csv" \
    --curve "Conf3 from scratch=eval/table1_v2/conf3_both_scratch_$v/pr_curve.csv" \
    --out docs/detector_v2_table1_$v.png
done
