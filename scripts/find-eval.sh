#!/usr/bin/env bash
# `retrieve find` evaluated against ground truth, printed as the Markdown
# tables of docs/find.md: labelled clips joined into takes
# (crates/subseq/examples/find_eval.rs; the takes live in memory, nothing
# is copied into the repository), one-hour takes for the speed, and the
# example sketches on the synthetic library (P@10, and their pictures in
# OUT_DIR/sketch-*.svg, which docs/ holds copies of).
#
# Usage: scripts/find-eval.sh [OUT_DIR]   (default out/find-eval; MOCAP_DATA=… adds the real sets)
# Environment: QUERY_STEP (every n-th clip a query, default 1).
# Speed figures are CPU seconds of one thread (RAYON_NUM_THREADS=1): name
# the CPU beside them (printed first).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/find-eval}
mkdir -p "$out"
cargo build --release --bins
cargo build --release -p subseq --example find_eval --example sketch_scan
bin=$PWD/target/release
ev=$bin/examples/find_eval

"$bin/mocap-synth" -o "$out/synth" >/dev/null
"$bin/mocap-parse" --labels "$out/synth/labels.csv" -o "$out/synth.jsonl" "$out/synth"
sets=(synth)
if [ -n "${MOCAP_DATA:-}" ]; then
  for s in hdm05-train bandai-namco-1; do
    "$bin/mocap-parse" --labels "$MOCAP_DATA/$s/labels.csv" -o "$out/$s.jsonl" "$MOCAP_DATA/$s"
    sets+=("$s")
  done
fi

echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores"
echo
echo "| library | clips | takes | queries | segment mAP (IoU ≥ 0.5) | instance mAP | clip mAP by first segment | whole-clip elastic mAP | whole-clip DTW mAP | whole-clip elastic, clips cut to the query's length | P@R | recall | reachable | s | pruned Kim / Keogh / abandoned / full DTW % |"
echo "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|"
for s in "${sets[@]}"; do
  printf '| %s | ' "$s"
  "$ev" quality "$out/$s.jsonl" "step=${QUERY_STEP:-1}" | sed 's/^| //' | tee "$out/quality-$s.row"
done
speed_header() {
  echo "| take | query | rate | row values | windows | seed windows | CPU s | wall s | take-s / CPU-s | pruned Kim / Keogh / abandoned / full DTW % | best distance |"
  echo "|---|---|--:|--:|--:|--:|--:|--:|--:|---|--:|"
}
echo
speed_header
for s in "${sets[@]}"; do
  RAYON_NUM_THREADS=1 "$ev" speed "$out/$s.jsonl" 3600 120 | tee "$out/speed-$s.row"
done
echo
echo "The search alone (--diffuse 0):"
echo
speed_header
for s in "${sets[@]}"; do
  RAYON_NUM_THREADS=1 "$ev" speed "$out/$s.jsonl" 3600 120 diffuse=0
done
# The README's finder table, from the rows above: segment mAP, whole-clip
# elastic mAP, the hour's CPU seconds and the share of windows pruned
# before the full DTW (100 − the last prune figure).
echo
echo "README:"
echo
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
echo "| library | segment mAP (IoU ≥ 0.5) | whole-clip mAP, same clips | one hour of 120 fps, CPU s (one core of an $cpu) | windows pruned before the full DTW |"
echo "|---|--:|--:|--:|--:|"
for s in "${sets[@]}"; do
  [ "$s" = synth ] && name=synthetic || name=$s
  awk -F'|' -v name="$name" -v v="$(cat "$out/speed-$s.row")" '{
    split(v, f, "|"); n = split(f[11], p, "/")
    printf "| %s | %.3f | %.3f | %.2f | %.1f %% |\n", name, $4, $7, f[8], 100 - p[n]
  }' "$out/quality-$s.row"
done
echo
echo "| sketch | poses | class | P@10 | labels of the top 10 (one segment a clip) |"
echo "|---|--:|---|--:|---|"
"$bin/examples/sketch_scan" "$out/synth.jsonl" \
  sketches/arm-raise-lower.json=wave sketches/crouch-jump.json=jump sketches/front-kick.json=kick
for k in arm-raise-lower crouch-jump front-kick; do
  "$bin/retrieve" find --motions "$out/synth.jsonl" --sketch "sketches/$k.json" --top 5 --per-take 1 \
    --svg "$out/sketch-$k.svg" -o "$out/sketch-$k.csv"
done
echo
echo "pictures: $out/sketch-*.svg"
