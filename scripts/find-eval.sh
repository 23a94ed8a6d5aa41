#!/usr/bin/env bash
# `retrieve find` evaluated against ground truth: labelled clips joined into
# takes (crates/subseq/examples/find_eval.rs; nothing is copied into the
# repo, the takes live in memory), printed as Markdown tables.
#
# Usage: scripts/find-eval.sh [OUT_DIR]   (MOCAP_DATA=… adds the real sets)
# Speed figures are one core (RAYON_NUM_THREADS=1); name the CPU beside them.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/find-eval}
mkdir -p "$out"
cargo build --release --bins
cargo build --release -p subseq --example find_eval
bin=$PWD/target/release
ev=$bin/examples/find_eval

"$bin/mocap-synth" -o "$out/synth" >/dev/null
"$bin/mocap-parse" --labels "$out/synth/labels.csv" -o "$out/synth.jsonl" "$out/synth"
sets=(synth)
if [ -n "${MOCAP_DATA:-}" ]; then
  "$bin/mocap-parse" --labels "$MOCAP_DATA/hdm05-train/labels.csv" -o "$out/hdm05-train.jsonl" "$MOCAP_DATA/hdm05-train"
  "$bin/mocap-parse" --labels "$MOCAP_DATA/bandai-namco-1/labels.csv" -o "$out/bandai-namco-1.jsonl" "$MOCAP_DATA/bandai-namco-1"
  sets+=(hdm05-train bandai-namco-1)
fi

echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), one core"
echo
echo "| library | clips | takes | queries | segment mAP | whole-clip DTW mAP | P@R | recall@3R | take-s / s | pruned Kim / Keogh-q / Keogh-w / abandoned / full DTW % |"
echo "|---|--:|--:|--:|--:|--:|--:|--:|--:|---|"
for s in "${sets[@]}"; do
  printf '| %s ' "$s"
  RAYON_NUM_THREADS=1 "$ev" quality "$out/$s.jsonl" 10 "${QUERY_STEP:-1}" | sed 's/^| //'
done
echo
echo "| take | rate | windows | seconds | pruned Kim / Keogh-q / Keogh-w / abandoned / full DTW % | best distance |"
echo "|---|--:|--:|--:|---|--:|"
RAYON_NUM_THREADS=1 "$ev" speed "$out/synth.jsonl" 3600 120
echo
for s in "${sets[@]}"; do
  echo "== sketches on $s (class, then the labels of the top 10) =="
  [ "$s" = synth ] && "$bin/examples/sketch_scan" "$out/$s.jsonl" sketches/*.json 2>/dev/null | grep -v '^   '
done
