#!/usr/bin/env python3
"""Prints a metrics.json of `retrieve eval` as a compact table (tree vs brute
force, the Fig. 7 baselines, the §6.1 key-frame counts).

Usage: scripts/print-metrics.py OUT/metrics.json
"""
import json, sys
m = json.load(open(sys.argv[1]))
if m.get("format_version", 1) > 1:
    print(f"{sys.argv[1]}: format_version {m['format_version']} is newer than this script reads (1)", file=sys.stderr)
    sys.exit(2)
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
