#!/usr/bin/env bash
# Runs the whole pipeline on every mocap file in DATA_DIR and leaves
# motions.jsonl, keyframes.jsonl, dist-*.csv, index.json and metrics.json
# (plus pr.csv, pr.svg, result.svg, strip.svg) in OUT_DIR (DESIGN.md).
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
  python3 - "$metrics" <<'PY'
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
  cat "$metrics"
fi
echo "metrics: $metrics"
