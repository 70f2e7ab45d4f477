#!/usr/bin/env bash
# Installs what viewsync needs on a fresh Debian machine that has the Rust toolchain: ffmpeg
# (video decoding and encoding, run as a program), plus any Debian packages named as arguments
# (the test suite adds chromium). Plots use a bundled font: no system library is linked.
set -euo pipefail
need=()
for pkg in ffmpeg "$@"; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq "${need[@]}"
fi
command -v cargo >/dev/null || { echo "setup: cargo not found: install the Rust toolchain (rustup) first" >&2; exit 1; }
cargo build --release -q -p viewsync
