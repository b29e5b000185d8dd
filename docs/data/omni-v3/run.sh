#!/bin/bash
# #43's pipeline, resumable: a step that finished is skipped (its marker in runs/omni-v3-pipeline/), and
# training resumes from its last checkpoint, so the same command goes on after a machine restart (run it
# with nohup; one job at a time; commit each policy folder as its steps finish).
#   ALGO=mppo bash docs/data/omni-v3/run.sh            # ALGO: the winner of docs/comparison.md (#42)
#   TRAIN_FLAGS="--async-update" ALGO=mppo bash ...     # options for a fresh training (a resume keeps its own)
# Steps: train omni-v3 on the #43 task from scratch (first, so that a run that does not learn shows early);
# ship it, analyze (100 robots x 1,800 steps of `omni`), stress (50 episodes x 1,800 steps per condition);
# the old policies' stress and analysis again on the current code, in place (the baselines of the v2 -> v3
# table: the shipped ones predate the envelope's command range and the 8 deg, 4 cm and 200 N conditions);
# kid-omni-v2 trained and measured last. Logs: runs/omni-v3-pipeline/.
set -euo pipefail
: "${ALGO:?set ALGO to the winner of the comparison: ppo, mppo, clppo or ours}"
# samples for omni-v3: what one session trains (a run folder does not outlive its machine; 20 M take ~2.1 h
# at ~2,600 samples/s on a 2-core AMD EPYC), omni-v2 cost 48.3 M in all, from omni-v1
STEPS=${STEPS:-20000000}
KID_STEPS=${KID_STEPS:-20000000}  # samples for kid-omni-v2, one session's too (kid-omni-v1 cost 25 M)
# omni-v3's learner options (docs/task.md), the default for every fresh training here, so that kid-omni-v2,
# started by a later resume of this script, trains like omni-v3 did
TRAIN_FLAGS=${TRAIN_FLAGS-'--learner {"symmetry_coef":0.5}'}
cd "$(git rev-parse --show-toplevel)"
LOG=${LOG:-runs/omni-v3-pipeline}
mkdir -p "$LOG"
P=${POLICIES:-models/policies}

done_if() {  # done_if NAME PATH: NAME's marker when PATH, its committed output, exists (runs/ dies with a machine)
  if [ -e "$2" ]; then touch "$LOG/$1.done"; fi
}

remeasured() {  # remeasured POLICY: its stress has the conditions added since it shipped (the baselines' re-run)
  python -c 'import json, sys; rows = json.load(open(sys.argv[1]))["conditions"]
sys.exit(not any(r["name"] == "push_200" for r in rows))' "$1/stress/metrics.json" 2>/dev/null
}

step() {  # step NAME COMMAND...: run COMMAND unless it finished before (its marker in $LOG)
  local name=$1; shift
  if [ -e "$LOG/$name.done" ]; then echo "$name: done"; return; fi
  echo "$name: $(date -u +%FT%TZ) $*" | tee -a "$LOG/steps.log"
  "$@" > "$LOG/$name.log" 2>&1
  echo "$name: finished $(date -u +%FT%TZ)" | tee -a "$LOG/steps.log"
  touch "$LOG/$name.done"
}

train() {  # train RUN ROBOT TASK SAMPLES: a fresh run, or the resume of one
  local run=$1 robot=$2 task=$3 samples=$4
  if [ -e "$run/checkpoints" ]; then
    biped train --resume "$run" --steps "$samples" --no-progress
  else
    # shellcheck disable=SC2086  # TRAIN_FLAGS: more `biped train` options, e.g. "--async-update", word-split
    biped train --algo "$ALGO" --robot "$robot" --task "$task" --steps "$samples" --out "$run" --no-progress \
      ${TRAIN_FLAGS:-}
  fi
  # a training stopped by a signal exits 0 too: only its summary says whether it spent its steps
  python -c 'import json, sys; sys.exit(json.load(open(sys.argv[1]))["reason"] != "done")' "$run/summary.json" ||
    { echo "$run: stopped before its $samples samples; the same command resumes it" >&2; return 1; }
}

into() {  # into DIR COMMAND...: COMMAND --out DIR.tmp, then DIR replaced by it (a failed run leaves DIR as it was)
  local dir=$1; shift
  "$@" --out "$dir.tmp"
  rm -rf "$dir" && mv "$dir.tmp" "$dir"
}

stress() {  # stress POLICY ROBOT: 50 episodes x 1,800 steps per condition into POLICY/stress
  into "$1/stress" biped stress --policy "$1" --robot "$2" --episodes 50 --steps 1800
}

analyze() {  # analyze POLICY ROBOT: 100 robots x 1,800 steps of `omni` into POLICY/analysis-omni
  into "$1/analysis-omni" biped analyze --policy "$1" --robot "$2" --scenario omni --episodes 100 --steps 1800
}

for name in omni-v3 kid-omni-v2; do  # what is committed is done, on any machine
  done_if "train-$name" "$P/$name/summary.json"
  done_if "ship-$name" "$P/$name/summary.json"
  done_if "analyze-$name" "$P/$name/analysis-omni/metrics.json"
  done_if "stress-$name" "$P/$name/stress/metrics.json"
done
for name in omni-v2 kid-omni-v1; do
  if remeasured "$P/$name"; then touch "$LOG/stress-$name.done"; fi
done

step train-omni-v3 train runs/omni-v3 mou_biped configs/omni-v3-task.json "$STEPS"

step ship-omni-v3 biped ship runs/omni-v3 --out "$P/omni-v3"
step analyze-omni-v3 analyze "$P/omni-v3" mou_biped
step stress-omni-v3 stress "$P/omni-v3" mou_biped

for old in omni-v2:mou_biped kid-omni-v1:kid_biped; do
  policy=${old%%:*} robot=${old##*:}
  step "stress-$policy" stress "$P/$policy" "$robot"
  step "analyze-$policy" analyze "$P/$policy" "$robot"
done

step train-kid-omni-v2 train runs/kid-omni-v2 kid_biped configs/kid-v2-task.json "$KID_STEPS"
step ship-kid-omni-v2 biped ship runs/kid-omni-v2 --robot kid_biped --out "$P/kid-omni-v2"
step analyze-kid-omni-v2 analyze "$P/kid-omni-v2" kid_biped
step stress-kid-omni-v2 stress "$P/kid-omni-v2" kid_biped

python docs/data/omni-v3/targets.py "$P/omni-v2/stress" "$P/omni-v3/stress" | tee "$LOG/targets.md"
