"""The README's tables from the outputs of scripts/results-table.sh.
Usage: results-table.py EVAL_DIR… -- CHOICES_DIR…"""
import json
import os
import sys

args = sys.argv[1:]
evals, choices = args[: args.index("--")], args[args.index("--") + 1 :]
f = lambda x: f"{x:.3f}"


def name_of(d):
    return "synthetic (demo)" if d.endswith("demo") or d.endswith("synthetic") else os.path.basename(d)


print("| library | motions | brute mAP | tree mAP | peer mAP | brute P@10 | 1-NN tree / brute | top-10 overlap "
      "| distance evals / query, tree / brute | ms / query, tree / brute | elastic / NC / NN / DTW mAP (Fig. 7) | ACE / CE key-frames | build s |")
print("|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
for d in evals:
    m = json.load(open(os.path.join(d, "metrics.json")))
    if m.get("format_version", 1) > 1:
        sys.exit(f"{d}/metrics.json: format_version {m['format_version']} is newer than this script reads (1)")
    t, b, c, k = m["tree"], m["brute"], m.get("compare", {}), m.get("keyframes") or {}
    cmp = " / ".join(f(c[n]["map"]) if n in c else "–" for n in ("elastic", "nc", "nn", "dtw"))
    peer = f(c["posdtw"]["map"]) if "posdtw" in c else "–"
    kf = f"{k['ace']['body']:.1f} / {k['ce']['body']:.1f}" if k.get("ace") and k.get("ce") else "–"
    print(f"| {name_of(d)} | {t['motions']} | **{f(b['map'])}** | {f(t['map'])} | {peer} | {f(b['p_at_10'])} | "
          f"{f(t['nn1_accuracy'])} / {f(b['nn1_accuracy'])} | {f(m['top10_overlap'])} | "
          f"{t['distance_evals_per_query']:.1f} / {b['distance_evals_per_query']:.0f} | "
          f"{t['ms_per_query']:.2f} / {b['ms_per_query']:.2f} | {cmp} | {kf} | {m['build_s']:.1f} |")

tables = [(name_of(d), json.load(open(os.path.join(d, "choices.json")))) for d in choices]
print()
print("| configuration | " + " | ".join(f"{n} brute / tree" for n, _ in tables) + " |")
print("|---|" + "--:|" * len(tables))
for i, row in enumerate(tables[0][1]["rows"]):
    cells = [f"{f(t['rows'][i]['brute_map'])} / {f(t['rows'][i]['tree_map'])}" for _, t in tables]
    print(f"| {row['name']} | " + " | ".join(cells) + " |")
print("| peer: DTW on root-relative world positions, 10/s | " + " | ".join(f(t["peer_map"]) for _, t in tables) + " |")
print("| tune, validation mAP (groups held out) vs equal weights | "
      + " | ".join(f"{f(t['validation_map'])} vs {f(t['equal_weights_validation_map'])} ({t['group_by']})" for _, t in tables)
      + " |")
