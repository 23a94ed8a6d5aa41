#!/usr/bin/env bash
# The project's test command (README, .ci/run): builds every stage binary
# first, because the end-to-end tests in tests/ drive the built binaries,
# then runs every test of the workspace. The tests that need the real data
# are marked #[ignore = "needs MOCAP_DATA"] (cargo lists them as ignored);
# with MOCAP_DATA set (.ci/run sets it) they run too.
#
# The binaries are the dev profile's (optimised, debug assertions on), the
# same build scripts/demo.sh runs by default: a fresh machine builds once
# for both. Arguments go to `cargo test` (before its `--`).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --workspace --bins
if [ -n "${MOCAP_DATA:-}" ]; then
  cargo test --workspace "$@" -- --include-ignored
else
  cargo test --workspace "$@"
fi
