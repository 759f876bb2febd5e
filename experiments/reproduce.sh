#!/usr/bin/env bash
# Reproduce the study's Tables V and VI with three protocols (seed, adam, best), the seed-protocol
# variants at 0.1 deg, and regenerate experiments/*.md from the saved run outputs.
#   make reproduce                       # everything, through hydra/launcher=batched
#   CHAOTIC_SEEDS=0,1,2 make reproduce   # fewer seeds for the early-stopped protocols
#   LAUNCH=hydra/launcher=joblib make reproduce   # one process per job (the basic trainer loop)
# The early-stopped protocols (seed, seed_patternnet, seed_trainscg, seed_traingdx_matlab) turn a
# few ulps into another stopping epoch, so they run CHAOTIC_SEEDS (20) per cell and the tables show
# the median and the central 95 % interval; adam and best converge and run SEEDS (3).
# Runs land in $RUNS (default experiments/runs); a previous $RUNS is moved aside, never deleted.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-experiments/runs}
SEEDS=${SEEDS:-0,1,2}
CHAOTIC_SEEDS=${CHAOTIC_SEEDS:-$(seq -s, 0 19)}
LAUNCH=${LAUNCH:-hydra/launcher=batched hydra.launcher.n_jobs=2}
EXPORTED=${EXPORTED:-study}  # the study's exported network, shipped in the package
if [ -e "$RUNS" ]; then mv "$RUNS" "$RUNS.$(date +%Y%m%d-%H%M%S)"; fi
mkdir -p "$RUNS"
start=$(date +%s)
# figures and TensorBoard are written for the Table V runs the report copies figures from (seed 0)
train() { "$PY" -m ur10fd.train -m $LAUNCH "$@"; }

# Table V: every protocol at every rate and fault size
train experiment=table_v_seed freq=50,200,800 fault_deg=0.1,0.5,1 seed=$CHAOTIC_SEEDS hydra.sweep.dir="$RUNS/table_v/seed"
for p in adam best; do
  train experiment=table_v_$p freq=50,200,800 fault_deg=0.1,0.5,1 seed=$SEEDS hydra.sweep.dir="$RUNS/table_v/$p"
done
# Why the scratch `seed` protocol lands below the published 0.1 deg numbers: MATLAB-side variants
# at 0.1 deg, and patternnet's defaults (the closest) at every fault size
for v in seed_trainscg seed_traingdx_matlab; do
  train experiment=$v freq=50,200,800 fault_deg=0.1 seed=$CHAOTIC_SEEDS hydra.sweep.dir="$RUNS/variants/$v"
done
train experiment=seed_patternnet freq=50,200,800 fault_deg=0.1,0.5,1 seed=$CHAOTIC_SEEDS \
  hydra.sweep.dir="$RUNS/variants/seed_patternnet"
# Table VI: the 200 Hz / 0.5 deg models of every protocol (seeds 0-2), and the study's exported
# network, on the whole data set with A sin(2 pi f t) on the faulty joint
ckpts=$(find "$RUNS/table_v" -path '*fault_deg=0.5,freq=200,seed=[012]' -prune -print | sort \
  | sed "s|.*|'&/checkpoints/best.pt'|" | paste -sd, -)
"$PY" -m ur10fd.evaluate -m "checkpoint=$ckpts,'$EXPORTED'" disturbance.amplitude_deg=0,0.1,0.3 \
  disturbance.freq_hz=1,3,10 hydra.sweep.dir="$RUNS/table_vi"
"$PY" -m ur10fd.report "$RUNS" --out experiments
echo "reproduce: $(( $(date +%s) - start )) s wall time"
