#!/usr/bin/env bash
# The whole test suite (what CI runs).
set -euo pipefail
cd "$(dirname "$0")/.."
# Chromium renders the HTML reports in the headless-browser test.
bash scripts/setup.sh chromium
cargo test --workspace --all-targets
cargo test --workspace --doc
# The Python package: the wheel built with maturin (abi3) into a fresh virtual environment,
# then its pytest suite (numpy/pandas in and out, the CLI's results, exceptions, pickling,
# threads, a two-process Dask cluster).
PYENV_DIR="$(mktemp -d)/venv"
python3 -m venv "$PYENV_DIR"
"$PYENV_DIR/bin/python" -m pip install -q --disable-pip-version-check maturin pytest numpy pandas "dask[distributed]"
rm -rf target/wheels
(cd python && CARGO_TARGET_DIR="$PWD/../target" "$PYENV_DIR/bin/maturin" build --release -q -o ../target/wheels)
"$PYENV_DIR/bin/python" -m pip install -q --disable-pip-version-check target/wheels/viewsync-*.whl
(cd python && "$PYENV_DIR/bin/python" -m pytest -q tests)
