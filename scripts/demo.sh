#!/usr/bin/env bash
# The main job: build, generate the synthetic labelled library, run every
# stage and leave outputs and pictures in out/demo/.
#
# Usage: scripts/demo.sh [MAKEVAR=VALUE…]
# Environment: SEED (library seed, default: mocap-synth's), PER_CLASS (clips per class,
# default: mocap-synth's), JOBS (parallel make jobs, default: CPUs),
# FRESH=1 to regenerate the library (otherwise it is kept and a re-run
# only redoes what changed), PROFILE=release for release binaries
# (scripts/results-table.sh uses them for its timings).
#
# By default the demo runs the binaries scripts/test.sh builds (the dev
# profile: optimised, debug assertions on), so the README's two commands
# share one build.
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/demo
lib=$out/library

case "${PROFILE:-dev}" in
  dev) cargo build --workspace --bins; bin=$PWD/target/debug ;;
  release) cargo build --release --workspace --bins; bin=$PWD/target/release ;;
  *) echo "demo.sh: PROFILE must be dev or release, not '${PROFILE}'" >&2; exit 2 ;;
esac

if [ "${FRESH:-0}" = 1 ] || [ ! -f "$lib/labels.csv" ]; then
  rm -rf "$lib.tmp"
  "$bin/mocap-synth" ${SEED:+--seed "$SEED"} ${PER_CLASS:+--per-class "$PER_CLASS"} -o "$lib.tmp"
  # Swap the library in whole, so an interrupted generation never leaves
  # half a library that make would take as up to date.
  rm -rf "$lib"
  mv "$lib.tmp" "$lib"
fi

# The pictures show a walk, as the paper's Fig. 8 does (QUERY=... on the
# command line overrides it).
query=$(find "$PWD/$lib" -name '*walk_000*.bvh' | sort | head -n 1)
make -f scripts/Makefile -j"${JOBS:-$(nproc)}" \
  DATA_DIR="$PWD/$lib" LABELS="$PWD/$lib/labels.csv" OUT="$PWD/$out" BIN="$bin" \
  ${query:+QUERY="$query"} "$@"

echo
echo "== metrics ($out/metrics.json) =="
if command -v python3 >/dev/null; then
  python3 scripts/print-metrics.py "$out/metrics.json"
else
  cat "$out/metrics.json"
fi
echo
echo "== pictures =="
echo "  $out/result.svg   query and its top results (Fig. 8)"
echo "  $out/strip.svg    the query's key-frame strip (Fig. 4)"
echo "  $out/pr.svg       precision-recall: elastic vs NC, NN, DTW; tree vs brute (Fig. 7)"
