#!/usr/bin/env bash
# Diagnosis on any motion (experiments/workspace.md): train the `workspace` diagnoser with SEEDS,
# evaluate it beside the study's pose-only network and the `ls` and `bayes` baselines on motions
# no model saw (held-out random motions, shifted study paths, the study's path) at every fault size
# x pose noise x window, redo Table VI with it, and regenerate the tables from the saved runs.
#   bash experiments/workspace.sh                 # everything
#   SEEDS=0 bash experiments/workspace.sh         # one training seed
#   TRAIN=0 bash experiments/workspace.sh         # evaluate the runs already in $RUNS/train
# Runs land in $RUNS (default experiments/runs_workspace); a previous $RUNS is moved aside (TRAIN=1).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-experiments/runs_workspace}
SEEDS=${SEEDS:-0,1,2}
TRAIN=${TRAIN:-1}
MOTIONS=${MOTIONS:-5}
LAUNCH=${LAUNCH:-hydra/launcher=joblib}
start=$(date +%s)
if [ "$TRAIN" = 1 ]; then
  if [ -e "$RUNS" ]; then mv "$RUNS" "$RUNS.$(date +%Y%m%d-%H%M%S)"; fi
  mkdir -p "$RUNS"
  "$PY" -m ur10fd.train -m $LAUNCH experiment=workspace seed=$SEEDS trainer.progress=none \
    hydra.sweep.dir="$RUNS/train"
fi
ckpts=$(find "$RUNS/train" -name best.pt | sort | sed "s/.*/'&'/" | paste -sd, -)
diags="$ckpts,study,ls,bayes"
ev() { "$PY" -m ur10fd.evaluate -m $LAUNCH figures=false freq=125 "$@"; }
sizes='fault.size_deg=[0.1,0.1],[0.5,0.5],[1.0,1.0]'
fixed=(fault=range fault.per=motion fault.sign=both)
# held-out random motions: fault size x noise x window
ev "checkpoint=$diags" test_set=heldout_random test_motions=$MOTIONS "${fixed[@]}" "$sizes" measurement=exact \
  window=1 hydra.sweep.dir="$RUNS/eval/heldout/none"
i=0
for noise in "0.01 0.001" "0.1 0.01" "0.5 0.05"; do
  set -- $noise
  ev "checkpoint=$diags" test_set=heldout_random test_motions=$MOTIONS "${fixed[@]}" "$sizes" measurement=noisy \
    measurement.position_mm=$1 measurement.orientation_deg=$2 window=1,10 hydra.sweep.dir="$RUNS/eval/heldout/noise$i"
  i=$((i + 1))
done
# shifted study paths and the study's own path
for set in shifted_study study_path; do
  ev "checkpoint=$diags" test_set=$set test_motions=10 "${fixed[@]}" "$sizes" measurement=exact window=1 \
    hydra.sweep.dir="$RUNS/eval/$set/none"
  ev "checkpoint=$diags" test_set=$set test_motions=10 "${fixed[@]}" "$sizes" measurement=noisy \
    measurement.position_mm=0.1 measurement.orientation_deg=0.01 window=1 hydra.sweep.dir="$RUNS/eval/$set/noise1"
done
# Table VI redone: the study's path at 200 Hz, 0.5 deg + A sin(2 pi f t) (no bayes: it knows constant faults only)
"$PY" -m ur10fd.evaluate -m $LAUNCH figures=false freq=200 "checkpoint=$ckpts,study,ls" test_set=study_path fault=offset \
  fault_deg=0.5 disturbance.amplitude_deg=0,0.1,0.3 disturbance.freq_hz=1,3,10 measurement=exact \
  hydra.sweep.dir="$RUNS/eval/table_vi"
"$PY" -m ur10fd.report "$RUNS" --out experiments --only workspace
echo "workspace: $(( $(date +%s) - start )) s wall time"
