#!/usr/bin/env bash
# Several faulty joints (experiments/multifault.md): the shipped `workspace_multi` beside the all-joint
# least-squares fits (linear, Gauss-Newton) and the multi-fault Bayes decision, on held-out random
# motions, noise-free: exact match for 0, 1, 2 and 3 faulty joints at 0.5 deg, and the offset error on one
# faulty joint at 0.1 and 1 deg; then the table, regenerated from the saved runs.
#   bash experiments/multifault.sh                # evaluate the shipped model, write the table
#   TRAIN=1 bash experiments/multifault.sh        # retrain it first (experiment=workspace_multi) and evaluate that run
# Runs land in $RUNS (default experiments/runs_multifault); a previous $RUNS/eval is moved aside.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-experiments/runs_multifault}
TRAIN=${TRAIN:-0}
MOTIONS=${MOTIONS:-10}
FREQ=${FREQ:-25}
LAUNCH=${LAUNCH:-hydra/launcher=joblib}
start=$(date +%s)
MULTI=workspace_multi
if [ "$TRAIN" = 1 ]; then
  if [ -e "$RUNS/train" ]; then mv "$RUNS/train" "$RUNS/train.$(date +%Y%m%d-%H%M%S)"; fi
  "$PY" -m ur10fd.train experiment=workspace_multi trainer.progress=none hydra.run.dir="$RUNS/train/experiment=workspace_multi"
  MULTI="'$RUNS/train/experiment=workspace_multi/checkpoints/best.pt'"
fi
if [ -e "$RUNS/eval" ]; then mv "$RUNS/eval" "$RUNS/eval.$(date +%Y%m%d-%H%M%S)"; fi
ev() { "$PY" -m ur10fd.evaluate -m $LAUNCH figures=false freq=$FREQ test_set=heldout_random test_motions=$MOTIONS \
  fault=multi fault.per=motion fault.sign=both measurement=exact 'hydra.sweep.subdir=job${hydra.job.num}' "$@"; }
every=('fault.n_faulty_probs=[0.25,0.25,0.25,0.25]' 'fault.size_deg=[0.5,0.5]')
one=('fault.n_faulty_probs=[0,1]' 'fault.size_deg=[0.1,0.1],[1.0,1.0]')
# exact match by the number of faulty joints, 0.5 deg
ev "checkpoint=$MULTI" "${every[@]}" hydra.sweep.dir="$RUNS/eval/exact/model"
ev checkpoint=ls baseline.joints=all baseline.gauss_newton_iters=0,2 baseline.task=fault_heads "${every[@]}" \
  hydra.sweep.dir="$RUNS/eval/exact/ls"
ev checkpoint=bayes baseline.max_faulty=3 baseline.task=fault_multilabel "${every[@]}" test_motions=2 \
  hydra.sweep.dir="$RUNS/eval/exact/bayes"
# the offset of one faulty joint, 0.1 and 1 deg
ev "checkpoint=$MULTI" "${one[@]}" hydra.sweep.dir="$RUNS/eval/offset/model"
ev checkpoint=ls baseline.task=fault_size baseline.joints=all baseline.gauss_newton_iters=0,2 "${one[@]}" \
  hydra.sweep.dir="$RUNS/eval/offset/ls_all"
ev checkpoint=ls baseline.task=fault_size baseline.joints=one baseline.gauss_newton_iters=2 "${one[@]}" \
  hydra.sweep.dir="$RUNS/eval/offset/ls_one"
"$PY" -m ur10fd.report "$RUNS" --out experiments --only multifault
echo "multifault: $(( $(date +%s) - start )) s wall time"
