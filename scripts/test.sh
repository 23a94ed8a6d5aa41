#!/usr/bin/env bash
# The project's test command (README, .ci/run): builds every stage binary
# first, because the end-to-end tests in tests/ drive the built binaries,
# then runs every test of the workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --workspace --bins
cargo test --workspace "$@"
