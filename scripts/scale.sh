#!/usr/bin/env bash
# The index tree at scale: synthetic libraries of growing size (mocap-synth,
# 8 classes) and the real sets, each parsed, key-framed and indexed with the
# defaults (the bounded tree; distances computed on demand, from a sample of
# 2000 above that size), then evaluated leave-one-out against brute force.
# Writes OUT/scale.md (the table) and OUT/scale.svg (distance evaluations per
# query against library size, log–log) and prints the table.
#
# Usage: scripts/scale.sh [OUT]        (default out/scale)
# Environment:
#   SIZES        synthetic library sizes (default "1000 3000 10000 30000";
#                each is rounded down to a multiple of 8 clips)
#   QUERIES      leave-one-out queries per library; above this many, a fixed
#                sample (every ⌈Q/QUERIES⌉-th) is evaluated, brute force
#                included (default 300)
#   REAL         real data folder with bandai-namco-1, hdm05-train,
#                cmu-asf-amc (default $MOCAP_DATA; empty: skip them)
#   KEYFRAME_OPTS  key-framing, as scripts/Makefile's default configuration
#                (default "--method uniform --rate 10")
#   INDEX_OPTS   options for `indextree build` (default "--weights 1,1,1,1,1",
#                the Makefile's WEIGHTS)
#   EVAL_OPTS    extra options for `retrieve eval`
#
# Build time is parse → index.json wall seconds (mocap-synth excluded), with
# the CPU seconds beside it, and peak memory the largest of the three
# stages, all from /usr/bin/time -v. ms per query is the median of the
# timed top-10 queries with one thread (RAYON_NUM_THREADS=1): the "one
# core" of the targets; the eval's CPU share (CPU seconds / wall seconds)
# says how much of that core it got on a shared machine. A one-shot query
# is one `retrieve query --id` run (the library's first motion, top 10,
# all threads), timed whole: reading the index, the motions it measures
# and answering. Incremental: a
# stage whose output exists is not run again (delete OUT/<set> to redo).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/scale}
sizes=${SIZES:-1000 3000 10000 30000}
queries=${QUERIES:-300}
real=${REAL-${MOCAP_DATA:-}}
kf_opts=${KEYFRAME_OPTS---method uniform --rate 10}
index_opts=${INDEX_OPTS---weights 1,1,1,1,1}
mkdir -p "$out"
cargo build --release --bins
bin=$PWD/target/release
[ -x /usr/bin/time ] || { echo "scale.sh: needs /usr/bin/time (GNU time, for -v)" >&2; exit 2; }

# $(timed LOG cmd…): runs cmd under /usr/bin/time -v, the report in LOG.
timed() {
  local log=$1
  shift
  /usr/bin/time -v -o "$log" "$@"
}

# One library: DATA_DIR LABELS DIR NAME
run_set() {
  local data=$1 labels=$2 dir=$3 name=$4
  mkdir -p "$dir"
  [ -s "$dir/motions.jsonl" ] || timed "$dir/parse.time" "$bin/mocap-parse" --labels "$labels" -o "$dir/motions.jsonl" "$data"
  # shellcheck disable=SC2086
  [ -s "$dir/keyframes.jsonl" ] || timed "$dir/keyframe.time" "$bin/keyframe" $kf_opts \
    -o "$dir/keyframes.jsonl" "$dir/motions.jsonl"
  # shellcheck disable=SC2086
  [ -s "$dir/index.json" ] || timed "$dir/index.time" "$bin/indextree" build $index_opts \
    --motions "$dir/motions.jsonl" --keyframes "$dir/keyframes.jsonl" -o "$dir/index.json"
  # shellcheck disable=SC2086
  [ -s "$dir/metrics.json" ] || RAYON_NUM_THREADS=1 timed "$dir/eval.time" "$bin/retrieve" eval ${EVAL_OPTS:-} \
    --index "$dir/index.json" --max-queries "$queries" -o "$dir/metrics.json"
  if [ ! -s "$dir/query.csv" ]; then
    local first
    first=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["ids"][0])' "$dir/index.json")
    timed "$dir/query.time" "$bin/retrieve" query --index "$dir/index.json" --id "$first" -o "$dir/query.csv"
  fi
  echo "$name $dir" >> "$out/sets.txt"
}

: > "$out/sets.txt"
for n in $sizes; do
  per=$((n / 8))
  dir="$out/synth-$((per * 8))"
  lib="$dir/library"
  if [ ! -s "$lib/labels.csv" ]; then
    "$bin/mocap-synth" --per-class "$per" -o "$lib"
  fi
  run_set "$lib" "$lib/labels.csv" "$dir" "synthetic"
done
if [ -n "$real" ]; then
  for s in bandai-namco-1 hdm05-train cmu-asf-amc; do
    [ -d "$real/$s" ] && run_set "$real/$s" "$real/$s/labels.csv" "$out/$s" "$s"
  done
fi

python3 - "$out" <<'PY'
import json, math, os, re, sys
out = sys.argv[1]

def gnu_time(path):
    """(wall seconds, peak kB, CPU seconds) from a /usr/bin/time -v report, or None."""
    if not os.path.exists(path):
        return None
    text = open(path).read()
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", text).group(1)
    parts = [float(p) for p in wall.split(":")]
    secs = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
    peak = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", text).group(1))
    cpu = sum(float(re.search(rf"{k} time \(seconds\): (\S+)", text).group(1)) for k in ("User", "System"))
    return secs, peak, cpu

rows = []
for line in open(os.path.join(out, "sets.txt")):
    name, d = line.split()
    m = json.load(open(os.path.join(d, "metrics.json")))
    idx = json.load(open(os.path.join(d, "index.json")))
    stages = [gnu_time(os.path.join(d, f"{s}.time")) for s in ("parse", "keyframe", "index")]
    known = [s for s in stages if s]
    build = sum(s[0] for s in known) if len(known) == 3 else None
    build_cpu = sum(s[2] for s in known) if len(known) == 3 else None
    peak = max(s[1] for s in known) if known else None
    ev = gnu_time(os.path.join(d, "eval.time"))
    share = ev[2] / ev[0] if ev and ev[0] > 0 else None
    one = gnu_time(os.path.join(d, "query.time"))
    t, b = m["tree"], m["brute"]
    rows.append(dict(name=name, n=t["motions"], q=t["queries"], search=m["settings"].get("search", "?"),
                     dist=idx["settings"].get("distances", "matrices"), t=t, b=b, ov=m["top10_overlap"],
                     build=build, build_cpu=build_cpu, peak=peak, share=share, one=one))

head = ("| library | motions | queries | tree search | distances of the build | evals / query, tree / brute | ratio "
        "| top-10 overlap | mAP tree / brute | ms / query (median, 1 thread) tree / brute | CPU share of the eval "
        "| build s (CPU s) | peak GB | one-shot query s (MB) |")
lines = [head, "|---|--:|--:|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]
for r in rows:
    t, b = r["t"], r["b"]
    ratio = b["distance_evals_per_query"] / max(t["distance_evals_per_query"], 1e-9)
    build = f"{r['build']:.1f} ({r['build_cpu']:.1f})" if r["build"] is not None else "–"
    share = f"{r['share']:.2f}" if r["share"] is not None else "–"
    peak = f"{r['peak'] / 1e6:.2f}" if r["peak"] is not None else "–"
    search = "brute force" if r["search"].startswith("brute") else r["search"]
    one = f"{r['one'][0]:.2f} ({r['one'][1] / 1e3:.0f})" if r["one"] else "–"
    lines.append(f"| {r['name']} | {r['n']} | {r['q']} | {search} | {r['dist']} | "
                 f"{t['distance_evals_per_query']:.1f} / {b['distance_evals_per_query']:.0f} | {ratio:.1f}× | "
                 f"{r['ov']:.3f} | {t['map']:.3f} / {b['map']:.3f} | "
                 f"{t['ms_per_query_median']:.3f} / {b['ms_per_query_median']:.3f} | {share} | {build} | {peak} | {one} |")
table = "\n".join(lines) + "\n"
open(os.path.join(out, "scale.md"), "w").write(table)
print(table)

# Log–log plot: evaluations per query against library size.
synth = sorted((r for r in rows if r["name"] == "synthetic"), key=lambda r: r["n"])
real = [r for r in rows if r["name"] != "synthetic"]
pts = [(r["n"], r["t"]["distance_evals_per_query"], r["b"]["distance_evals_per_query"]) for r in synth + real]
W, H, L, T, S = 560, 420, 70, 40, 340
if pts:
    xs = [p[0] for p in pts]
    ys = [v for p in pts for v in p[1:]]
    x0, x1 = math.floor(math.log10(min(xs))), math.ceil(math.log10(max(xs)))
    y0, y1 = math.floor(math.log10(max(min(ys), 1))), math.ceil(math.log10(max(ys)))
    x1, y1 = max(x1, x0 + 1), max(y1, y0 + 1)
    X = lambda v: L + (math.log10(v) - x0) / (x1 - x0) * S
    Y = lambda v: T + S - (math.log10(max(v, 1)) - y0) / (y1 - y0) * S
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">',
           f'<rect x="0" y="0" width="{W}" height="{H}" fill="#ffffff"/>',
           f'<text x="{L + S / 2:.1f}" y="24" text-anchor="middle" font-size="14" font-weight="bold">Distance evaluations per query</text>']
    for e in range(x0, x1 + 1):
        svg.append(f'<line x1="{X(10**e):.1f}" y1="{T}" x2="{X(10**e):.1f}" y2="{T + S}" stroke="#e0e0e0"/>')
        svg.append(f'<text x="{X(10**e):.1f}" y="{T + S + 18}" text-anchor="middle">{10**e:g}</text>')
    for e in range(y0, y1 + 1):
        svg.append(f'<line x1="{L}" y1="{Y(10**e):.1f}" x2="{L + S}" y2="{Y(10**e):.1f}" stroke="#e0e0e0"/>')
        svg.append(f'<text x="{L - 6}" y="{Y(10**e) + 4:.1f}" text-anchor="end">{10**e:g}</text>')
    svg.append(f'<rect x="{L}" y="{T}" width="{S}" height="{S}" fill="none" stroke="#000000"/>')
    svg.append(f'<text x="{L + S / 2:.1f}" y="{T + S + 38}" text-anchor="middle">motions in the library</text>')
    for k, (label, col, colour) in enumerate([("index tree", 1, "#1f77b4"), ("brute force", 2, "#d62728")]):
        line = " ".join(f"{X(r['n']):.1f},{Y(r['t' if col == 1 else 'b']['distance_evals_per_query']):.1f}" for r in synth)
        if line:
            svg.append(f'<polyline points="{line}" fill="none" stroke="{colour}" stroke-width="2"/>')
        for r in synth + real:
            v = r["t" if col == 1 else "b"]["distance_evals_per_query"]
            shape = "circle" if r["name"] == "synthetic" else "rect"
            if shape == "circle":
                svg.append(f'<circle cx="{X(r["n"]):.1f}" cy="{Y(v):.1f}" r="3.5" fill="{colour}"/>')
            else:
                svg.append(f'<rect x="{X(r["n"]) - 3.5:.1f}" y="{Y(v) - 3.5:.1f}" width="7" height="7" fill="none" stroke="{colour}"/>')
        svg.append(f'<line x1="{L + S + 14}" y1="{T + 14 + 20 * k}" x2="{L + S + 34}" y2="{T + 14 + 20 * k}" stroke="{colour}" stroke-width="2"/>')
        svg.append(f'<text x="{L + S + 40}" y="{T + 18 + 20 * k}">{label}</text>')
    svg.append(f'<text x="{L + S + 14}" y="{T + 68}">● synthetic, □ real</text>')
    svg.append("</svg>")
    open(os.path.join(out, "scale.svg"), "w").write("\n".join(svg) + "\n")
PY
echo "table: $out/scale.md, plot: $out/scale.svg"
