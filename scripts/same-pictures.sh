#!/usr/bin/env bash
# Checks that a change leaves every picture as it was: renders the scenes of
# tests/pictures/scenes.txt with the commit BASE (default: HEAD) and with the working tree, on this
# machine's driver one after the other, and compares them: exactly (fingerprints), or within
# LEVELS 8-bit levels per channel with --within LEVELS. --old renders both with the settings of
# builds before brick skipping and early termination (for a BASE that predates them).
#   scripts/same-pictures.sh [BASE] [--within LEVELS] [--old]
# The working tree renders through `mspp pictures` (the scenes as `render`'s flags), and so does a
# BASE that has it, on this tree's list: only the command line need hold still between the two,
# not the library's modules or API, which a refactor moves. A BASE from before the command runs
# its own tests/pictures.rs as it stands, whose scenes and keys the list was made from.
# MSPP_FEATURES=mpi builds both with that feature (to reuse a target/ built with it).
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
features=(${MSPP_FEATURES:+--features "$MSPP_FEATURES"})
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
out="$(mktemp -d)"
scenes="$out/scenes.txt"
cp tests/pictures/scenes.txt "$scenes"
# The old settings as two more flags on every scene line (comments and blank lines kept).
[ ${#old[@]} -eq 0 ] || sed -i '/^#/b; /^$/b; s/$/ --empty-space bounds --early-termination off/' "$scenes"
tree="target/same-pictures-base"
git worktree remove --force "$tree" 2>/dev/null || true
git worktree add --detach "$tree" "$base" >/dev/null
trap 'git worktree remove --force "$tree" 2>/dev/null || true' EXIT
base_target="$PWD/target/same-pictures-target"
(cd "$tree" && CARGO_TARGET_DIR="$base_target" cargo build --release -q "${features[@]}" --bin mspp)
if "$base_target/release/mspp" pictures --help >/dev/null 2>&1; then
  "$base_target/release/mspp" pictures "$scenes" --out "$out/base.txt" --dir "$out/base"
elif [ -e "$tree/tests/pictures.rs" ]; then
  (cd "$tree" && env "${old[@]}" CARGO_TARGET_DIR="$base_target" \
    MSPP_PICTURES_OUT="$out/base.txt" MSPP_PICTURES_DIR="$out/base" \
    cargo test --release -q "${features[@]}" --test pictures fingerprints -- --ignored >/dev/null)
else
  echo "error: $base has neither \`mspp pictures\` nor tests/pictures.rs" >&2
  exit 1
fi
cargo build --release -q "${features[@]}" --bin mspp
target/release/mspp pictures "$scenes" --out "$out/new.txt" --dir "$out/new"
n=$(wc -l < "$out/new.txt")
if diff "$out/base.txt" "$out/new.txt" > "$out/diff.txt"; then
  echo "same pictures: $n scenes identical to $base ($out)"
  exit 0
fi
echo "pictures differ from $base in $(grep -c '^>' "$out/diff.txt") of $n scenes:"
MSPP_PICTURES_A="$out/base" MSPP_PICTURES_B="$out/new" MSPP_PICTURES_WITHIN="$within" \
  cargo test --release -q "${features[@]}" --test pictures compare -- --ignored --nocapture |
  grep -v '^$\|^running\|^test '
