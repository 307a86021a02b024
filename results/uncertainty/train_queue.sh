#!/usr/bin/env bash
# Issue 5: Sarsa 5x4y and DQN-128 populations (seeds 0,1,2) trained in each condition, one run
# at a time (the CPU is shared), in priority order, for the vanilla-vs-retrained comparisons.
# Sarsa: 4000 episodes per seed, 4 sub-envs per seed (the paper: 10,000 episodes, 1 env).
# DQN: as the clean population of results/dqn/hidden-128 (the vanilla DQN agents): the `fast`
# preset, hidden 128-128, 200k env steps per seed, no early stop on solving.
# A run whose evaluation.json exists is skipped, so the queue can be restarted.
# Usage: bash results/uncertainty/train_queue.sh [PID to wait for first]
set -u
cd "$(dirname "$0")/../.."
if [ -n "${1:-}" ]; then while kill -0 "$1" 2>/dev/null; do sleep 10; done; fi
PY=.venv/bin/python
T=results/uncertainty/train
sarsa() {  # name, then env flags
  name=$1; shift
  if [ -f "$T/sarsa-$name/evaluation.json" ]; then echo "skip sarsa $name (done)"; return; fi
  echo "$(date -Is) start sarsa $name"
  $PY -m jaxlander train sarsa --scheme 5x4y --episodes 4000 --seeds 0,1,2 --envs-per-seed 4 \
      --bench-steps 0 --no-progress --out "$T/sarsa-$name" "$@" > "$T/sarsa-$name.log" 2>&1
  echo "$(date -Is) end sarsa $name rc=$?"
}
dqn() {
  name=$1; shift
  if [ -f "$T/dqn-$name/evaluation.json" ]; then echo "skip dqn $name (done)"; return; fi
  echo "$(date -Is) start dqn $name"
  $PY -m jaxlander train dqn --preset fast --hidden 128 --seeds 0,1,2 --no-stop-on-solve \
      --total-steps 200000 --no-progress --out "$T/dqn-$name" "$@" \
      > "$T/dqn-$name.log" 2>&1
  echo "$(date -Is) end dqn $name rc=$?"
}
sarsa clean
sarsa noise0.05 --noise 0.05
sarsa failure0.2 --failure 0.2
dqn failure0.2 --failure 0.2
sarsa combined --noise 0.05 --failure 0.2 --force regular_11
dqn noise0.05 --noise 0.05
dqn combined --noise 0.05 --failure 0.2 --force regular_11
sarsa noise0.1 --noise 0.1
sarsa medium --force medium
sarsa large --force large
dqn noise0.1 --noise 0.1
sarsa regular_11 --force regular_11
sarsa regular_00 --force regular_00
sarsa regular_01 --force regular_01
sarsa regular_10 --force regular_10
