#!/usr/bin/env bash
# The whole test suite (what CI runs).
set -euo pipefail
cd "$(dirname "$0")/.."
# Chromium renders the HTML reports in the headless-browser test.
bash scripts/setup.sh chromium
cargo test --workspace --all-targets
cargo test --workspace --doc
