#!/usr/bin/env bash
# The main job: build, generate the synthetic labelled library, run every
# stage and leave outputs and pictures in out/demo/.
#
# Usage: scripts/demo.sh [MAKEVAR=VALUE…]
# Environment: SEED (library seed, default: mocap-synth's), PER_CLASS (clips per class,
# default: mocap-synth's), JOBS (parallel make jobs, default: CPUs),
# FRESH=1 to regenerate the library (otherwise it is kept and a re-run
# only redoes what changed).
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/demo
lib=$out/library

cargo build --release --bins
bin=$PWD/target/release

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
  python3 - "$out/metrics.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)
keys = ["motions", "queries", "map", "p_at_10", "nn1_accuracy", "ms_per_query", "distance_evals_per_query"]
modes = [k for k in ("tree", "brute") if isinstance(m.get(k), dict)]
print(f"{'':26}" + "".join(f"{k:>12}" for k in modes))
for k in keys:
    print(f"{k:26}" + "".join(f"{fmt(m[mode].get(k, '-')):>12}" for mode in modes))
for k in ("top10_overlap", "build_s"):
    if m.get(k) is not None:
        print(f"{k:26}{fmt(m[k]):>12}")
cmp = m.get("compare") or {}
if cmp:
    print("\nfull-body distance, brute force (Fig. 7):")
    rows = sorted(cmp.items())
    if "elastic" not in cmp:
        rows = [("elastic", m.get("brute", {}))] + rows
    print(f"{'':26}{'map':>12}{'p_at_10':>12}{'nn1_accuracy':>14}")
    for name, s in rows:
        print(f"{name:26}{fmt(s.get('map', '-')):>12}{fmt(s.get('p_at_10', '-')):>12}{fmt(s.get('nn1_accuracy', '-')):>14}")
kf = m.get("keyframes") or {}
if kf.get("ace") or kf.get("ce"):
    print(f"\nkey-frames per clip, full body, {kf.get('clips')} periodic clips of {fmt(kf.get('mean_frames'))} frames (§6.1):")
    for meth in ("ace", "ce"):
        if kf.get(meth):
            print(f"  {meth:24}{fmt(kf[meth]['body']):>12}")
PY
else
  cat "$out/metrics.json"
fi
echo
echo "== pictures =="
echo "  $out/result.svg   query and its top results (Fig. 8)"
echo "  $out/strip.svg    the query's key-frame strip (Fig. 4)"
echo "  $out/pr.svg       precision-recall: elastic vs NC, NN, DTW; tree vs brute (Fig. 7)"
