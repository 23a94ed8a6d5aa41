#!/usr/bin/env bash
# Prints the project's speed figures (never asserted in tests):
#   - mocap-parse throughput in MB/s over the real data, 1 thread and all;
#   - elastic / DTW cells per second on real key-frame features, 1 thread
#     and all, and the ratio to dtaidistance when it is installed.
# Usage: scripts/bench.sh [DATA_DIR]   (default: $MOCAP_DATA or ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:-${MOCAP_DATA:-../shared/data}}"
[ -d "$data" ] || { echo "bench: no data folder at '$data'" >&2; exit 2; }

echo "== mocap-parse: parse throughput =="
cargo run --quiet --release -p mocap-parse --example parse_bench -- \
  "$data/bandai-namco-1" "$data/hdm05-train" "$data/cmu-asf-amc" "$data/bvh-zoo"

echo
echo "== elastic: cells per second =="
cargo run --quiet --release -p elastic --example cells_bench -- "$data/bandai-namco-1"

echo
echo "== keyframe: frames per second (ACE, CE) =="
cargo run --quiet --release -p keyframe --example bench -- "$data/bandai-namco-1" "$data/cmu-asf-amc"

echo
echo "== retrieve: ms and distance evaluations per query, tree vs brute force =="
cargo run --quiet --release -p retrieve --example query_bench -- "$data/bandai-namco-1"
