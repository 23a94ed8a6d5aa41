#!/usr/bin/env bash
# The byte-identity check: runs the whole pipeline (scripts/Makefile) on
# the synthetic library (mocap-synth's defaults) and, when MOCAP_DATA is
# set, on the labelled real sets, and compares the SHA-256 of every file it
# writes with the manifest committed in scripts/golden/<set>.sha256.
#
# Usage: scripts/golden.sh [--update] [SET…]
#   SET: synthetic, bandai-namco-1, hdm05-train, cmu-asf-amc (default:
#   synthetic, plus the real sets when MOCAP_DATA is set).
#   --update rewrites the manifests of the sets it runs.
# Environment: BIN (the stage binaries; default: the dev profile's, built
# here as scripts/test.sh builds them), JOBS (parallel make jobs).
#
# What is compared: the generated library (BVH files, labels.csv), then
# every stage output: motions.jsonl, the key-frames, every dist-*.csv and
# its sidecar, clusters.json, index.json, metrics.json, pr.csv and the SVGs.
# Wall-clock figures (metrics.json's ms_per_query…, build_s, and the
# Makefile's timing files) differ from run to run: their values are blanked
# before hashing. Input paths are given relative to the run's folder, so
# the outputs do not depend on where the clone or the data lie.
#
# When a manifest may change: only in a commit that intends to change
# outputs (a new format_version, a changed default, a bug fix that moves a
# figure), whose message says which files change and why. A refactoring
# commit never runs --update: a mismatch there is a change of behaviour.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"

update=0
sets=()
for a in "$@"; do
  case "$a" in
    --update) update=1 ;;
    synthetic | bandai-namco-1 | hdm05-train | cmu-asf-amc) sets+=("$a") ;;
    *) echo "golden.sh: unknown argument '$a' (usage: scripts/golden.sh [--update] [SET…])" >&2; exit 2 ;;
  esac
done
if [ ${#sets[@]} -eq 0 ]; then
  sets=(synthetic)
  [ -n "${MOCAP_DATA:-}" ] && sets+=(bandai-namco-1 hdm05-train cmu-asf-amc)
fi

if [ -z "${BIN:-}" ]; then
  cargo build --workspace --bins
  BIN=$repo/target/debug
fi

# Prints "<sha256>  <path>" for every file under the current folder, in
# name order, wall-clock values blanked.
hashes() {
  find . -type f ! -path './out/.options/*' ! -path './out/times/*' ! -name build_s.txt -print0 |
    LC_ALL=C sort -z |
    while IFS= read -r -d '' f; do
      case "$f" in
        */metrics.json)
          h=$(sed -E 's/("(ms_per_query[a-z_]*|build_s)": *)[-+0-9.eE]+/\1null/g' "$f" | sha256sum) ;;
        *) h=$(sha256sum < "$f") ;;
      esac
      echo "${h%% *}  ${f#./}"
    done
}

status=0
for set in "${sets[@]}"; do
  work=$repo/out/golden/$set
  rm -rf "$work"
  mkdir -p "$work"
  if [ "$set" = synthetic ]; then
    "$BIN/mocap-synth" -o "$work/library" > "$work.log" 2>&1
    data=library
  else
    [ -n "${MOCAP_DATA:-}" ] || { echo "golden.sh: $set needs MOCAP_DATA" >&2; exit 2; }
    [ -d "$MOCAP_DATA/$set" ] || { echo "golden.sh: $MOCAP_DATA/$set is missing" >&2; exit 2; }
    # A link, so the paths the outputs record are relative ('data/…').
    ln -s "$(cd "$MOCAP_DATA/$set" && pwd)" "$work/data"
    data=data/
  fi
  if ! (cd "$work" && make -s -f "$repo/scripts/Makefile" -j"${JOBS:-$(nproc)}" \
    DATA_DIR="$data" LABELS="${data%/}/labels.csv" OUT=out BIN="$BIN") > "$work.log" 2>&1; then
    cat "$work.log" >&2
    echo "golden: $set: the pipeline failed (log above, ${work#"$repo"/}.log)" >&2
    exit 1
  fi
  manifest=$repo/scripts/golden/$set.sha256
  if [ "$update" = 1 ]; then
    mkdir -p "$(dirname "$manifest")"
    (cd "$work" && hashes) > "$manifest"
    echo "golden: $set: wrote $(wc -l < "$manifest") hashes to ${manifest#"$repo"/}"
  elif [ ! -f "$manifest" ]; then
    echo "golden: $set: no manifest ${manifest#"$repo"/} (scripts/golden.sh --update $set writes it)" >&2
    status=1
  elif diff -u "$manifest" <(cd "$work" && hashes) > "$work.diff"; then
    echo "golden: $set: $(wc -l < "$manifest") files identical"
    rm -f "$work.diff"
  else
    echo "golden: $set: outputs differ from ${manifest#"$repo"/} (outputs in ${work#"$repo"/}):" >&2
    grep '^[-+][^-+]' "$work.diff" >&2 || true
    status=1
  fi
done
exit $status
