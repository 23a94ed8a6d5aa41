"""The table of scripts/choices.sh: one row per configuration (lines
"name|folder" on stdin), then the peer and tune's validation figures; the
same rows as JSON in OUT_JSON (for scripts/results-table.sh).
Usage: choices-table.py DEFAULT_DIR PARAMS_JSON OUT_JSON < rows"""
import json
import sys

default, params, out_json = sys.argv[1], sys.argv[2], sys.argv[3]
rows = []
peer = json.load(open(default + "/metrics.json")).get("compare", {}).get("posdtw")
tune = json.load(open(params))["tuned"]
print("| configuration | brute mAP | tree mAP | brute P@10 | frames compared / clip | build s |")
print("|---|--:|--:|--:|--:|--:|")
for line in sys.stdin:
    name, d = line.rstrip("\n").split("|")
    m = json.load(open(d + "/metrics.json"))
    kf = [json.loads(l)["keyframes"]["body"] for l in open(d + "/keyframes.jsonl")]
    frames = sum(map(len, kf)) / len(kf)
    t, b = m["tree"], m["brute"]
    rows.append({"name": name, "brute_map": b["map"], "tree_map": t["map"], "frames": frames})
    print(f"| {name} | {b['map']:.3f} | {t['map']:.3f} | {b['p_at_10']:.3f} | {frames:.1f} | {m['build_s']:.1f} |")
if peer:
    print(f"| peer: DTW on root-relative world positions, 10/s | {peer['map']:.3f} | – | {peer['p_at_10']:.3f} | | |")
print()
print(
    f"tune: validation mAP {tune['validation_map']:.3f} (groups by {tune['group_by']} held out) against "
    f"{tune['equal_weights_validation_map']:.3f} with equal weights; train {tune['train_map']:.3f}"
)
json.dump(
    {"rows": rows, "peer_map": peer["map"] if peer else None, "validation_map": tune["validation_map"],
     "equal_weights_validation_map": tune["equal_weights_validation_map"], "group_by": tune["group_by"]},
    open(out_json, "w"), indent=1)
