#!/usr/bin/env bash
# Runs scripts/eval.sh on every labelled set of the real data and on the
# synthetic demo library, then prints the README's results table and its
# "what each choice buys" table (Markdown; scripts/choices.sh per set).
# Usage: scripts/results-table.sh [DATA_DIR]   (default: $MOCAP_DATA or ../shared/data)
# Outputs go to out/results/<set>/ and out/choices/<set>/.
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:-${MOCAP_DATA:-../shared/data}}"
[ -d "$data" ] || { echo "results-table: no data folder at '$data'" >&2; exit 2; }
PROFILE=release scripts/demo.sh >/dev/null
sets=(bandai-namco-1 hdm05-train cmu-asf-amc)
for s in "${sets[@]}"; do
  scripts/eval.sh "$data/$s" "$data/$s/labels.csv" "out/results/$s" >/dev/null
done
# The choices table covers the sets with enough clips per class to tell.
choice_sets=(bandai-namco-1 hdm05-train)
for s in "${choice_sets[@]}"; do
  scripts/choices.sh "$data/$s" "$data/$s/labels.csv" "out/choices/$s" >/dev/null
done
scripts/choices.sh out/demo/library out/demo/library/labels.csv out/choices/synthetic >/dev/null
python3 scripts/results-table.py out/demo "${sets[@]/#/out/results/}" -- "${choice_sets[@]/#/out/choices/}" out/choices/synthetic
