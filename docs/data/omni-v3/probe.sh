#!/bin/bash
# A look at omni-v3 while it trains (its run folder is locked): the newest checkpoint shipped from a copy,
# then 16 robots x 1,800 steps of `omni` and 10 stress episodes per condition, into
# docs/data/omni-v3/probe-<samples>M/ (metrics.json and report.md of each). Runs beside the training, so
# it slows it; not a substitute for the 50-episode stress of the shipped policy.
#   bash docs/data/omni-v3/probe.sh [RUN] [CONDITIONS]
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
RUN=${1:-runs/omni-v3}
CONDITIONS=${2:-nominal,push_150,push_150_side,push_200,slope_up_8deg,steps_4cm}
ckpt=$(ls "$RUN"/checkpoints/ckpt_*.pt | sort | tail -1)
samples=$(basename "$ckpt" .pt | cut -d_ -f3)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/run/checkpoints"
cp "$RUN"/config.json "$RUN"/metrics.csv "$tmp/run/"
[ -e "$RUN/summary.json" ] && cp "$RUN/summary.json" "$tmp/run/"
cp "$ckpt" "$tmp/run/checkpoints/"
biped ship "$tmp/run" --out "$tmp/policy" > /dev/null
out=docs/data/omni-v3/probe-$((10#$samples / 1000000))M
biped analyze --policy "$tmp/policy" --scenario omni --episodes 16 --steps 1800 --out "$tmp/analysis" | tail -3
biped stress --policy "$tmp/policy" --conditions "$CONDITIONS" --episodes 10 --no-figures --out "$tmp/stress" |
  tail -1
mkdir -p "$out/analysis-omni-16" "$out/stress-10"
cp "$tmp"/analysis/{metrics.json,report.md} "$out/analysis-omni-16/"
cp "$tmp"/stress/{metrics.json,report.md} "$out/stress-10/"
echo "$out: from $ckpt"
