#!/usr/bin/env bash
# Time (experiments/temporal.md): the shipped sequence model `workspace_seq` beside the Bayes bound from
# the same samples, `workspace` (its posteriors summed over a window) and `ls`, on held-out random motions
# at 125 Hz, 0.1 deg, per pose-noise level; then the detection delay after a mid-motion onset; then the
# table, regenerated from the saved runs.
#   bash experiments/temporal.sh                  # evaluate the shipped model, write the table
#   TRAIN=1 bash experiments/temporal.sh          # retrain it first (experiment=workspace_seq) and evaluate that run
# Runs land in $RUNS (default experiments/runs_temporal); a previous $RUNS/eval is moved aside.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-experiments/runs_temporal}
TRAIN=${TRAIN:-0}
MOTIONS=${MOTIONS:-20}
LAUNCH=${LAUNCH:-hydra/launcher=joblib}
start=$(date +%s)
SEQ=workspace_seq
if [ "$TRAIN" = 1 ]; then
  if [ -e "$RUNS/train" ]; then mv "$RUNS/train" "$RUNS/train.$(date +%Y%m%d-%H%M%S)"; fi
  "$PY" -m ur10fd.train experiment=workspace_seq trainer.progress=none hydra.run.dir="$RUNS/train/experiment=workspace_seq"
  SEQ="'$RUNS/train/experiment=workspace_seq/checkpoints/best.pt'"
fi
if [ -e "$RUNS/eval" ]; then mv "$RUNS/eval" "$RUNS/eval.$(date +%Y%m%d-%H%M%S)"; fi
ev() { "$PY" -m ur10fd.evaluate -m $LAUNCH figures=false freq=125 test_set=heldout_random test_motions=$MOTIONS \
  fault=range fault.per=motion fault.sign=both 'fault.size_deg=[0.1,0.1]' 'hydra.sweep.subdir=job${hydra.job.num}' "$@"; }
i=0
for noise in "0.1 0.01" "0.5 0.05" "1.0 0.1"; do
  set -- $noise
  nz=(measurement=noisy measurement.position_mm=$1 measurement.orientation_deg=$2)
  ev "checkpoint=$SEQ" "${nz[@]}" hydra.sweep.dir="$RUNS/eval/noise$i/seq"
  ev checkpoint=bayes "${nz[@]}" window=1,2,3,5,10,20,50 hydra.sweep.dir="$RUNS/eval/noise$i/bayes"
  ev checkpoint=workspace,ls "${nz[@]}" window=10 hydra.sweep.dir="$RUNS/eval/noise$i/window10"
  i=$((i + 1))
done
# a mid-motion onset (5 s into each motion) at the issue's noise
nz=(measurement=noisy measurement.position_mm=0.5 measurement.orientation_deg=0.05)
ev "checkpoint=$SEQ" "${nz[@]}" onset_s=5 hydra.sweep.dir="$RUNS/eval/onset/seq"
ev checkpoint=bayes,workspace "${nz[@]}" onset_s=5 window=10,20,50 hydra.sweep.dir="$RUNS/eval/onset/windowed"
"$PY" -m ur10fd.report "$RUNS" --out experiments --only temporal
echo "temporal: $(( $(date +%s) - start )) s wall time"
