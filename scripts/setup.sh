#!/usr/bin/env bash
# Installs what viewsync needs on a fresh Debian machine that has the Rust toolchain: ffmpeg
# (video decoding and encoding, run as a program), the pose runtime (MediaPipe Pose in its own
# Python environment; its models ship inside the mediapipe wheel, nothing is downloaded when it
# runs), plus any Debian packages named as arguments (the test suite adds chromium). Plots use a
# bundled font: no system library is linked.
set -euo pipefail
cd "$(dirname "$0")/.."
need=()
python3 -m venv --help >/dev/null 2>&1 && python3 -c "import ensurepip" 2>/dev/null || need+=(python3-venv)
for pkg in ffmpeg "$@"; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq "${need[@]}"
fi
# The pose runtime (where viewsync looks for it; VIEWSYNC_POSE_PYTHON overrides).
POSE_ENV="${XDG_DATA_HOME:-$HOME/.local/share}/viewsync/pose"
if ! "$POSE_ENV/bin/python" -c "import mediapipe, cv2" >/dev/null 2>&1; then
  echo "setup: installing the pose runtime (mediapipe 0.10.21) in $POSE_ENV" >&2
  python3 -m venv "$POSE_ENV"
  "$POSE_ENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps mediapipe==0.10.21
  "$POSE_ENV/bin/python" -m pip install -q --disable-pip-version-check --no-warn-conflicts -r scripts/pose-requirements.txt
  "$POSE_ENV/bin/python" -c "import mediapipe, cv2" || { echo "setup: the pose runtime does not import" >&2; exit 1; }
fi
command -v cargo >/dev/null || { echo "setup: cargo not found: install the Rust toolchain (rustup) first" >&2; exit 1; }
# The binary: built in the repository's target/ (the tests and the demo run target/release/viewsync)
# and installed where cargo installs programs (~/.cargo/bin, on the PATH of a shell that rustup set
# up), so that `viewsync …` works as the README writes it. One build: the install reuses target/.
cargo install -q --locked --force --path crates/cli --target-dir target
BIN_DIR="${CARGO_INSTALL_ROOT:-${CARGO_HOME:-$HOME/.cargo}}/bin"
case ":$PATH:" in
  *":$BIN_DIR:"*) ;;
  *) echo "setup: viewsync is installed in $BIN_DIR, which is not on this shell's PATH: add it (rustup's \$HOME/.cargo/env does)" >&2 ;;
esac
