#!/usr/bin/env bash
# Reproduce CLIER's shipped checkpoints (baselines/clier/checkpoints/) and their figures (docs/baselines.md).
# Usage: scripts/train_clier.sh [DATA_DIR] [SCENES]   (defaults: /tmp/clier-data, 1200)
# The dataset is generated with demonstrations (train 10 : val 1 : test 1); keyframe images are not used
# by the state track, so a small resolution keeps generation quick. Every step resumes when rerun.
set -euo pipefail
DATA=${1:-/tmp/clier-data}
SCENES=${2:-1200}
OUT=baselines/clier/checkpoints
export MUJOCO_GL=${MUJOCO_GL:-egl}
shopvrb2 generate --scenes "$SCENES" --resolution 160x120 --out "$DATA"
shopvrb2 train clier --data "$DATA" --out "$OUT" --seed 0
rm -f "$OUT"/*/train-state.pt   # the resumable training state is not shipped
python bench/clier.py --data "$DATA" --episodes 100 --workers 2
