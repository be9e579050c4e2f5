#!/usr/bin/env bash
# CPI Table 4 analogue (issue 15): ATE (posyaw) of the direct VINS with and without loop closures,
# for the three preintegration models, next to the sliding-window VIO, on rendered recordings of
# real paths that revisit places. Usage: scripts/direct_loop_closures.sh OUTDIR [SECONDS]
# (renders DIR/v101 and DIR/gore unless they exist; results in OUTDIR/*.json and the table on stdout).
set -euo pipefail
out=${1:?usage: $0 OUTDIR [SECONDS]}
dur=${2:-60}
vk=.venv/bin/vinkit
mkdir -p "$out"
[ -d "$out/v101" ] || $vk render --trajectory euroc_V1_01_easy --duration "$dur" --out "$out/v101" --threads 1 --json > /dev/null
[ -d "$out/gore" ] || $vk render --trajectory udel_gore --duration "$dur" --t-offset 20 --out "$out/gore" --threads 1 --json > /dev/null
for seq in v101 gore; do
  gt="$out/$seq/mav0/state_groundtruth_estimate0/data.csv"
  for model in cpi1 cpi2 discrete; do
    for lc in on off; do
      flag=$([ $lc = off ] && echo --no-loop-closure || true)
      $vk run "$out/$seq" --direct --init auto --model $model $flag --out "$out/${seq}_${model}_lc$lc.txt" --json --quiet \
        > "$out/${seq}_${model}_lc$lc.json"
    done
  done
  $vk run "$out/$seq" --out "$out/${seq}_vio.txt" --json --quiet > "$out/${seq}_vio.json" || true
  $vk eval "$out"/${seq}_*.txt "$gt" --align posyaw
done
