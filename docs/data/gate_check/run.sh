#!/bin/bash
# #42: does the curriculum gate on mean-action episodes change the curriculum methods' tuning result?
# The tuning (configs/tune/compare.toml) ran every method with mean_action_envs = 0, so CLPPO's and ours's
# curriculum read sampled-action episodes. This trains each one's best tuned parameters so far again on the
# tuning seed, the same 5 M samples, task and evaluation, with 8 of the 64 robots acting with the mean action
# and gating the curriculum, then scores it with the tuning's objective (falls per robot + 0.1 x tracking).
# Run from the tuning's frozen worktree (the same code as its trials):
#   cd /work/tune-src && bash /work/main/docs/data/gate_check/run.sh /work/main/runs/gate-check
set -e
OUT=${1:?usage: run.sh OUT}
TASK='{"nthread": 2, "command_resample_steps": 150}'
# ours: trial 0's parameters (best so far, 1.072); clppo: trial 2's (best so far, 0.066)
OURS='{"target_entropy": -4.5118649607267525, "alpha_learning_rate": 0.001138731709216906, "learning_rate": 0.00040064836619643974, "init_std": 0.5903948646972071, "mean_action_envs": 8}'
CLPPO='{"update_threads": 2, "learning_rate": 0.000395546017426381, "entropy_coef": 0.008153254265591256, "clip": 0.2586630758180102, "epochs": 7, "mean_action_envs": 8}'
for pair in "ours:$OURS" "clppo:$CLPPO"; do
  algo=${pair%%:*}; learner=${pair#*:}; run=$OUT/$algo-gate-s10
  python -m biped train --algo $algo --seed 10 --steps 5000000 --envs 64 --out $run --no-progress \
    --task "$TASK" --learner "$learner" --parts '{}'
  python -m biped analyze --policy $run --scenario omni --episodes 32 --steps 1800 --seed 0 \
    --out $run/eval-omni --no-figures
  python -c "import sys; from pathlib import Path; from biped.apps.tune import score_run; \
from biped.apps.tune_plan import read_tune; print('$algo objective', score_run(read_tune('configs/tune/compare.toml'), Path('$run')))"
done
