#!/usr/bin/env bash
# Installs what mspp needs to run on a machine with no GPU: a Vulkan driver (Mesa's lavapipe, a
# software rasteriser) when none is present, Xvfb/xdotool for the window tests when asked
# (`--window`), and Open MPI with libclang (for the `mpi` crate's bindings) for the
# distributed renderer (`--mpi`, `cargo build --features mpi`), and Chromium for the web page's
# browser tests (`--web`; tests/web.rs). Safe to run again: it installs only what is missing.
set -euo pipefail
want_window=0 want_mpi=0 want_web=0
for a in "$@"; do
  case "$a" in
    --window) want_window=1 ;;
    --mpi) want_mpi=1 ;;
    --web) want_web=1 ;;
    *) echo "usage: scripts/setup.sh [--window] [--mpi] [--web]" >&2; exit 2 ;;
  esac
done

sudo_() { if [ "$(id -u)" = 0 ]; then "$@"; elif command -v sudo >/dev/null; then sudo "$@"; else
  echo "error: need root (or sudo) to install $*" >&2; exit 1; fi; }

pkgs=()
have_icd=0
for f in /usr/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json; do
  [ -e "$f" ] && have_icd=1
done
if [ "$have_icd" = 0 ] || ! ldconfig -p 2>/dev/null | grep libvulkan.so.1 >/dev/null; then
  pkgs+=(mesa-vulkan-drivers libvulkan1)
fi
# Debian packages not yet installed, from a list.
missing() { for p in "$@"; do dpkg -s "$p" >/dev/null 2>&1 || echo "$p"; done; }
if [ "$want_window" = 1 ]; then
  command -v Xvfb >/dev/null || pkgs+=(xvfb)
  command -v xdotool >/dev/null || pkgs+=(xdotool)
  command -v import >/dev/null || pkgs+=(imagemagick)
  # winit loads these at run time.
  if command -v dpkg >/dev/null; then
    pkgs+=($(missing libxkbcommon-x11-0 libx11-xcb1 libxcursor1 libxi6 libxrandr2))
  fi
fi
if [ "$want_mpi" = 1 ] && command -v dpkg >/dev/null; then
  pkgs+=($(missing libopenmpi-dev openmpi-bin libclang-dev))
fi
if [ "$want_web" = 1 ]; then
  command -v chromium >/dev/null || pkgs+=(chromium)
fi
if [ "${#pkgs[@]}" -gt 0 ]; then
  if ! command -v apt-get >/dev/null; then
    echo "error: no Vulkan driver found; install Mesa's Vulkan drivers (lavapipe) with your package manager" >&2
    exit 1
  fi
  echo "setup: installing ${pkgs[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  sudo_ apt-get update -qq
  sudo_ apt-get install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null
fi
