#!/usr/bin/env bash
# Prints the project's speed figures (never asserted in tests):
#   - mocap-parse throughput in MB/s over the real data, 1 thread and all;
#   - elastic / DTW on real features: the CPU, the kernel path chosen, the
#     CPU's distance bound, cells per second for each feature shape (1
#     thread, all threads, per CPU-second), the ratio to dtaidistance's C
#     DTW timed in the same run when it is installed, the per-pair cost,
#     every kernel path side by side, and the hand-written kernel against
#     the compiler-vectorised one (docs/elastic.md explains each figure).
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
echo "== elastic: hand-written kernel against the compiler-vectorised one =="
cargo run --quiet --release -p elastic --example simd_choice

echo
echo "== keyframe: frames per second (ACE, CE) =="
cargo run --quiet --release -p keyframe --example bench -- "$data/bandai-namco-1" "$data/cmu-asf-amc"

echo
echo "== retrieve: ms and distance evaluations per query, tree vs brute force =="
cargo run --quiet --release -p retrieve --example query_bench -- "$data/bandai-namco-1"
