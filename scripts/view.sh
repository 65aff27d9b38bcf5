#!/usr/bin/env bash
# The README's first command: opens the viewer on the embedded MRI head (or on the volume and
# flags given). Installs a software Vulkan driver when the machine has none.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then
  echo "error: no display (DISPLAY and WAYLAND_DISPLAY are unset); run this on a desktop, or try" >&2
  echo "       cargo run --release -- render --out head.png   for a picture without a window" >&2
  exit 1
fi
exec cargo run --release -- view "$@"
