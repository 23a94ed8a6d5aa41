#!/usr/bin/env bash
# Runs the whole pipeline on every mocap file in DATA_DIR and leaves
# motions.jsonl, keyframes.jsonl, dist-*.csv, index.json and metrics.json
# (plus pr.csv, pr.svg, result.svg, strip.svg) in OUT_DIR (docs/formats.md).
#
# Usage: scripts/eval.sh DATA_DIR LABELS_CSV OUT_DIR
#   e.g. scripts/eval.sh ../shared/data/bandai-namco-1 \
#          ../shared/data/bandai-namco-1/labels.csv out/bandai-namco-1
# Environment: JOBS (parallel make jobs, default: number of CPUs);
# extra make variables after the three arguments (e.g. TOP=10 QUERY=...).
# Incremental: a second run with nothing changed does no work.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: scripts/eval.sh DATA_DIR LABELS_CSV OUT_DIR [MAKEVAR=VALUE…]" >&2
  exit 2
fi
data=$1 labels=$2 out=$3
shift 3
[ -d "$data" ] || { echo "eval.sh: DATA_DIR '$data' is not a folder" >&2; exit 2; }
[ -f "$labels" ] || { echo "eval.sh: LABELS_CSV '$labels' is not a file" >&2; exit 2; }
mkdir -p "$out"
# make runs from the repository; the folders must not depend on where we are.
data=$(cd "$data" && pwd) labels=$(cd "$(dirname "$labels")" && pwd)/$(basename "$labels") out=$(cd "$out" && pwd)
cd "$(dirname "$0")/.."

cargo build --release --bins
make -f scripts/Makefile -j"${JOBS:-$(nproc)}" \
  DATA_DIR="$data" LABELS="$labels" OUT="$out" BIN="$PWD/target/release" "$@"

metrics="$out/metrics.json"
if command -v python3 >/dev/null; then
  python3 scripts/print-metrics.py "$metrics"
else
  cat "$metrics"
fi
echo "metrics: $metrics"
