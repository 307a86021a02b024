#!/usr/bin/env bash
# Sarsa 5x4y populations (seeds 0,1,2) trained in each condition, one after another, for the
# vanilla-vs-retrained comparison of issue 5. Budget reduced from the paper's 10,000 episodes
# to fit the shared 2-core machine (see results/uncertainty/README.md).
# Usage: bash results/uncertainty/train_sarsa_queue.sh [EPISODES] [ENVS_PER_SEED]
set -u
cd "$(dirname "$0")/../.."
EP=${1:-4000}
E=${2:-4}
PY=.venv/bin/python
run() {  # name, then env flags
  name=$1; shift
  out=results/uncertainty/train/sarsa-$name
  if [ -f "$out/evaluation.json" ]; then echo "skip $name (done)"; return; fi
  echo "$(date -Is) start $name"
  $PY -m jaxlander train sarsa --scheme 5x4y --episodes "$EP" --seeds 0,1,2 --envs-per-seed "$E" \
      --bench-steps 0 --no-progress --out "$out" "$@" > "results/uncertainty/train/sarsa-$name.log" 2>&1
  echo "$(date -Is) end $name rc=$?"
}
run clean
run noise0.05 --noise 0.05
run failure0.2 --failure 0.2
run noise0.1 --noise 0.1
run combined --noise 0.05 --failure 0.2 --force regular_11
run regular_11 --force regular_11
run medium --force medium
run large --force large
run regular_00 --force regular_00
run regular_01 --force regular_01
run regular_10 --force regular_10
