#!/usr/bin/env bash
# The whole test suite (what CI runs).
set -euo pipefail
cd "$(dirname "$0")/.."
# Chromium renders the HTML reports in the headless-browser tests; chromedriver drives the player.
bash scripts/setup.sh chromium chromium-driver
# One build for everything: the release profile of the binary that setup.sh built (the Python
# tests run it too), every crate compiled once (crates/hack pins the shared features).
# cargo nextest runs every test binary at once on both cores, the slowest first
# (.config/nextest.toml); plain cargo test where nextest is not installed.
# The pose cache of this run only: every pose test computes from the runtime at least once, and
# nothing of a run, or of the user's own cache, is read by the next.
VIEWSYNC_CACHE_DIR="$(mktemp -d)"
export VIEWSYNC_CACHE_DIR
trap 'rm -rf "$VIEWSYNC_CACHE_DIR"' EXIT
TESTS=(--release --workspace --exclude viewsync-python --all-targets)
if cargo nextest --version >/dev/null 2>&1; then
  cargo nextest run "${TESTS[@]}"
else
  cargo test "${TESTS[@]}"
fi
cargo test --release --workspace --exclude viewsync-python --doc
# The Python package, installed as the README installs it (`pip install ./python`: maturin builds
# the abi3 wheel, reusing target/), into a fresh virtual environment; then its pytest suite
# (numpy/pandas in and out, the CLI's results, exceptions, pickling, threads, a two-process Dask
# cluster).
PYENV_DIR="$(mktemp -d)/venv"
python3 -m venv "$PYENV_DIR"
"$PYENV_DIR/bin/python" -m pip install -q --disable-pip-version-check pytest numpy pandas "dask[distributed]"
"$PYENV_DIR/bin/python" -m pip install -q --disable-pip-version-check ./python
(cd python && "$PYENV_DIR/bin/python" -m pytest -q tests)
