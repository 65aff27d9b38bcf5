#!/usr/bin/env bash
# What each step of the floor issue bought on its frame (head CT, bone TF, 800x600, 256 slices,
# shadowed MSPP with 8 slices per pass), timed side by side: the build before the issue (commit
# BASE, built in a worktree) and this build with each step switched off, alternating, ROUNDS
# rounds, medians of their GPU-timestamp medians. Writes docs/results/floor-ct.csv.
#   scripts/floor.sh [BASE] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
base="${1:-0d87967}" rounds="${2:-5}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
cargo build --release -q
old=target/floor-base/release/mspp
if [ ! -x "$old" ]; then
  tree=target/floor-base-tree
  git worktree remove --force "$tree" 2>/dev/null || true
  git worktree add --detach "$tree" "$base" >/dev/null
  (cd "$tree" && CARGO_TARGET_DIR="$PWD/../floor-base" cargo build --release -q)
  git worktree remove --force "$tree"
fi
new=target/release/mspp
ct=../shared/data/cranium_ct_256x256x108_uint16.raw
scene=(--spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40 --size 800x600
  --slices 256 --spp 8 --methods mspp --mspp-variant prefix --shadows on --frames 3 --warmup 1
  --rounds 1)
variants=(
  "before|$old|"
  "now|$new|"
  "now, no early termination|$new|--early-termination off"
  "now, one box (no bricks)|$new|--empty-space bounds"
  "now, neither (specialised shaders only)|$new|--early-termination off --empty-space bounds"
)
tmp="$(mktemp -d)"
for r in $(seq "$rounds"); do
  for i in "${!variants[@]}"; do
    IFS='|' read -r name bin flags <<< "${variants[$i]}"
    # shellcheck disable=SC2086
    "$bin" bench "$ct" "${scene[@]}" $flags --csv "$tmp/run.csv" >/dev/null 2>&1
    tail -n +2 "$tmp/run.csv" | cut -d, -f8 >> "$tmp/$i.txt"
  done
done
median() { sort -g "$1" | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
out=docs/results/floor-ct.csv
echo "variant,median_ms,speed_up" > "$out"
before=$(median "$tmp/0.txt")
for i in "${!variants[@]}"; do
  IFS='|' read -r name _ _ <<< "${variants[$i]}"
  m=$(median "$tmp/$i.txt")
  echo "$name,$m,$(awk "BEGIN {printf \"%.2f\", $before/$m}")" >> "$out"
done
cat "$out"
