#!/usr/bin/env bash
# The main job: build, generate the synthetic labelled library, run every
# stage and leave outputs and pictures in out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "demo: the pipeline stages are not all built yet" >&2
exit 1
