#!/usr/bin/env bash
# What each choice buys: runs the pipeline on one labelled library in
# several configurations (feature families × frames × weights) and prints a
# Markdown table of brute-force and tree mAP, the peer's, and the cost.
#
# Usage: scripts/choices.sh DATA_DIR LABELS_CSV OUT_ROOT
#   e.g. scripts/choices.sh ../shared/data/hdm05-train ../shared/data/hdm05-train/labels.csv out/choices/hdm05
# Each configuration's outputs go to OUT_ROOT/<name>/ (incremental: a re-run
# only redoes what changed). The `tuned` row runs `tune` on the default
# configuration's motions: its mAP is in-sample, so its validation mAP (groups
# held out, from tune's report) is printed beside it.
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: scripts/choices.sh DATA_DIR LABELS_CSV OUT_ROOT" >&2
  exit 2
fi
data=$1 labels=$2 root=$3
cd "$(dirname "$0")/.."
mkdir -p "$root"
root=$(cd "$root" && pwd)
bin=$PWD/target/release

# name|make variables
configs=(
  "paper (rotation, ACE, Eq. 7 weights)|PAPER=1"
  "rotation, every frame at 10/s|FEATURES=rotation"
  "position, 10/s|FEATURES=position"
  "position+trajectory, 10/s|FEATURES=position,trajectory"
  "position+trajectory+shape, ACE key-frames|FRAMES=ace FEATURES=position,trajectory,shape"
  "position+trajectory+shape, denser ACE (relative 1)|FRAMES=ace KEYFRAME_OPTS=--relative=1 FEATURES=position,trajectory,shape"
  "position+trajectory+shape, 5/s|RATE=5 FEATURES=position,trajectory,shape"
  "position+trajectory+shape, 10/s|FEATURES=position,trajectory,shape"
  "position+trajectory+shape, 20/s|RATE=20 FEATURES=position,trajectory,shape"
  "position+trajectory+shape, 10/s, Eq. 7 default weights|WEIGHTS=1,0.8,0.6,0.4,0.2 FEATURES=position,trajectory,shape"
  "position+trajectory+shape+velocity, 10/s|FEATURES=position,trajectory,shape,velocity"
  "direction+trajectory+shape, 10/s|FEATURES=direction,trajectory,shape"
  "position+trajectory+shape+support, 10/s, no density scaling|INDEX_OPTS=--density=0"
  "position+trajectory+shape+support, 10/s, no diffusion|INDEX_OPTS=--diffusion=0"
  "position+trajectory+shape+support, 10/s (default)|"
)
names=()
for c in "${configs[@]}"; do
  name=${c%%|*} vars=${c#*|}
  dir=$root/$(echo "$name" | tr -c 'a-zA-Z0-9\n' '-' | tr -s '-')
  # Only the default configuration computes the Fig. 7 baselines and the peer.
  extra="PEER= BASELINES="
  case $name in *"(default)"*) extra= ;; esac
  # shellcheck disable=SC2086
  scripts/eval.sh "$data" "$labels" "$dir" $vars $extra >"$dir.log" 2>&1 || { cat "$dir.log" >&2; exit 1; }
  names+=("$name|$dir")
done
default=$root/position-trajectory-shape-support-10-s-default-
"$bin/tune" --labels "$labels" -o "$root/params.json" "$default/motions.jsonl" 2> "$root/tune.txt"
scripts/eval.sh "$data" "$labels" "$root/tuned" PARAMS="$root/params.json" PEER= BASELINES= >"$root/tuned.log" 2>&1 || { cat "$root/tuned.log" >&2; exit 1; }
names+=("tuned (tune, in-sample)|$root/tuned")

printf '%s\n' "${names[@]}" | python3 scripts/choices-table.py "$default" "$root/params.json" "$root/choices.json"
