#!/usr/bin/env bash
# Checks that a change leaves every picture as it was: renders the fixed scenes of
# tests/pictures.rs with the commit BASE (default: HEAD) and with the working tree, on this
# machine's driver one after the other, and compares them: exactly (fingerprints), or within
# LEVELS 8-bit levels per channel with --within LEVELS. --old renders both with the settings of
# builds before brick skipping and early termination (for a BASE that predates them).
#   scripts/same-pictures.sh [BASE] [--within LEVELS] [--old]
set -euo pipefail
cd "$(dirname "$0")/.."
base=HEAD within=0 old=()
while [ $# -gt 0 ]; do
  case "$1" in
    --within) within="$2"; shift 2 ;;
    --old) old=(MSPP_PICTURES_OLD=1); shift ;;
    *) base="$1"; shift ;;
  esac
done
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
out="$(mktemp -d)"
tree="target/same-pictures-base"
git worktree remove --force "$tree" 2>/dev/null || true
git worktree add --detach "$tree" "$base" >/dev/null
trap 'git worktree remove --force "$tree" 2>/dev/null || true' EXIT
# The base may predate the fingerprint test: give it this one (less the settings it predates,
# when they are not in its RenderSettings).
cp tests/pictures.rs "$tree/tests/pictures.rs"
settings="$tree/src/settings.rs"; [ -e "$settings" ] || settings="$tree/src/methods/mod.rs"
grep -q "pub terminate" "$settings" || sed -i '/newer-only/d' "$tree/tests/pictures.rs"
# Before the readers moved into formats/, the embedded volume was volume::raw's.
[ -e "$tree/src/volume/formats/raw.rs" ] || sed -i 's/volume::formats::raw::/volume::raw::/g' "$tree/tests/pictures.rs"
(cd "$tree" && env "${old[@]}" CARGO_TARGET_DIR="$PWD/../same-pictures-target" \
  MSPP_PICTURES_OUT="$out/base.txt" MSPP_PICTURES_DIR="$out/base" \
  cargo test --release -q --test pictures fingerprints -- --ignored >/dev/null)
env "${old[@]}" MSPP_PICTURES_OUT="$out/new.txt" MSPP_PICTURES_DIR="$out/new" \
  cargo test --release -q --test pictures fingerprints -- --ignored >/dev/null
n=$(wc -l < "$out/new.txt")
if diff "$out/base.txt" "$out/new.txt" > "$out/diff.txt"; then
  echo "same pictures: $n scenes identical to $base ($out)"
  exit 0
fi
echo "pictures differ from $base in $(grep -c '^>' "$out/diff.txt") of $n scenes:"
MSPP_PICTURES_A="$out/base" MSPP_PICTURES_B="$out/new" MSPP_PICTURES_WITHIN="$within" \
  cargo test --release -q --test pictures compare -- --ignored --nocapture | grep -v '^$\|^running\|^test '
