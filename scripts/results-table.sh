#!/usr/bin/env bash
# Runs scripts/eval.sh on every labelled set of the real data and on the
# synthetic demo library, then prints the README's results table (Markdown).
# Usage: scripts/results-table.sh [DATA_DIR]   (default: $MOCAP_DATA or ../shared/data)
# Outputs go to out/results/<set>/.
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:-${MOCAP_DATA:-../shared/data}}"
[ -d "$data" ] || { echo "results-table: no data folder at '$data'" >&2; exit 2; }
scripts/demo.sh >/dev/null
sets=(bandai-namco-1 hdm05-train cmu-asf-amc)
for s in "${sets[@]}"; do
  scripts/eval.sh "$data/$s" "$data/$s/labels.csv" "out/results/$s" >/dev/null
done
python3 - out/demo "${sets[@]/#/out/results/}" <<'PY'
import json, sys, os
rows = []
print("| library | motions | tree mAP | brute mAP | tree P@10 | brute P@10 | 1-NN tree / brute | top-10 overlap | distance evals / query, tree / brute | ms / query, tree / brute | NC / NN / DTW mAP | ACE / CE key-frames | build s |")
print("|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
for d in sys.argv[1:]:
    m = json.load(open(os.path.join(d, "metrics.json")))
    t, b, c, k = m["tree"], m["brute"], m.get("compare", {}), m.get("keyframes") or {}
    name = "synthetic (demo)" if d.endswith("demo") else os.path.basename(d)
    f = lambda x: f"{x:.3f}"
    cmp = " / ".join(f(c[n]["map"]) if n in c else "–" for n in ("nc", "nn", "dtw"))
    kf = f"{k['ace']['body']:.1f} / {k['ce']['body']:.1f}" if k.get("ace") and k.get("ce") else "–"
    print(f"| {name} | {t['motions']} | {f(t['map'])} | {f(b['map'])} | {f(t['p_at_10'])} | {f(b['p_at_10'])} | "
          f"{f(t['nn1_accuracy'])} / {f(b['nn1_accuracy'])} | {f(m['top10_overlap'])} | "
          f"{t['distance_evals_per_query']:.1f} / {b['distance_evals_per_query']:.0f} | "
          f"{t['ms_per_query']:.2f} / {b['ms_per_query']:.2f} | {cmp} | {kf} | {m['build_s']:.1f} |")
PY
