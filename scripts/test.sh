#!/usr/bin/env bash
# The test command of snake-rs (README: "Run the tests"). Runs every suite:
# the Rust workspace (unit, integration, doc tests) in the release profile,
# then the Python and web suites when their scripts are present.
# Works on a fresh machine: each suite's script installs what it needs.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== Rust workspace (cargo test --workspace --release)"
cargo test --workspace --release

for suite in scripts/test-python.sh scripts/test-web.sh; do
  if [[ -x "$suite" || -f "$suite" ]]; then
    echo "== $suite"
    bash "$suite"
  fi
done
echo "== all suites passed"
