#!/usr/bin/env bash
# Reproduce CLIER's shipped checkpoints (baselines/clier/checkpoints/) and their figures (docs/baselines.md).
# Usage: scripts/train_clier.sh [DATA_DIR] [SCENES] [YCB_DIR]   (defaults: /tmp/clier-data, 1200, DATA_DIR-ycb)
# The dataset is generated with demonstrations (train 10 : val 1 : test 1); keyframe images are not used
# by the state track, so a small resolution keeps generation quick. The stiffness extension is included, so
# CLIER learns to squeeze. Every step resumes when rerun.
set -euo pipefail
DATA=${1:-/tmp/clier-data}
SCENES=${2:-1200}
YCB=${3:-$DATA-ycb}
OUT=baselines/clier/checkpoints
export MUJOCO_GL=${MUJOCO_GL:-egl}
shopvrb2 generate --scenes "$SCENES" --resolution 160x120 --families +stiffness --out "$DATA"
shopvrb2 generate --dataset ycb-vrb --train-scenes 330 --no-sequences --resolution 160x120 --families +stiffness --out "$YCB"
shopvrb2 train clier --data "$DATA" --out "$OUT" --module planner --seed 0
shopvrb2 train clier --data "$DATA" --data "$YCB" --out "$OUT" --module program --seed 0   # reads YCB-VRB names too
rm -f "$OUT"/*/train-state.pt   # the resumable training state is not shipped
python bench/clier.py --data "$DATA" --episodes 100 --workers 2
