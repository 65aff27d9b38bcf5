#!/usr/bin/env bash
# Checks that a change leaves every picture as it was: renders the fixed scenes of
# tests/pictures.rs with the commit BASE (default: HEAD) and with the working tree, and diffs the
# fingerprints. Both builds run on this machine's driver, one after the other.
#   scripts/same-pictures.sh [BASE]
set -euo pipefail
cd "$(dirname "$0")/.."
base="${1:-HEAD}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
out="$(mktemp -d)"
tree="target/same-pictures-base"
git worktree remove --force "$tree" 2>/dev/null || true
git worktree add --detach "$tree" "$base" >/dev/null
trap 'git worktree remove --force "$tree" 2>/dev/null || true' EXIT
# The base may predate the fingerprint test: give it this one.
cp tests/pictures.rs "$tree/tests/pictures.rs"
(cd "$tree" && CARGO_TARGET_DIR="$PWD/../same-pictures-target" MSPP_PICTURES_OUT="$out/base.txt" \
  cargo test --release -q --test pictures -- --ignored >/dev/null)
MSPP_PICTURES_OUT="$out/new.txt" cargo test --release -q --test pictures -- --ignored >/dev/null
n=$(wc -l < "$out/new.txt")
if diff "$out/base.txt" "$out/new.txt" > "$out/diff.txt"; then
  echo "same pictures: $n scenes identical to $base ($out)"
else
  echo "pictures differ from $base in $(grep -c '^>' "$out/diff.txt") of $n scenes:"
  cat "$out/diff.txt"
  exit 1
fi
