#!/usr/bin/env bash
# Times one scene with two builds of mspp side by side, alternating, and prints each build's
# median frame time and their ratio: the way a speed-up is claimed here. Defaults to the head CT
# under the bone TF at 800x600, 256 slices, shadowed MSPP with 8 slices per pass (the floor issue's
# frame). Both builds run `mspp bench` with GPU timestamps.
#   scripts/speedup.sh OLD_MSPP NEW_MSPP [ROUNDS] [-- extra bench flags]
set -euo pipefail
old="$1" new="$2" rounds="${3:-5}"
shift $(( $# >= 3 ? 3 : 2 ))
[ "${1:-}" = "--" ] && shift
ct="$(dirname "$0")/../../shared/data/cranium_ct_256x256x108_uint16.raw"
scene=(--spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40 --size 800x600
  --slices 256 --spp 8 --methods mspp --mspp-variant prefix --shadows on --frames 3 --warmup 1
  --rounds 1 "$@")
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
tmp="$(mktemp -d)"
for r in $(seq "$rounds"); do
  for which in old new; do
    bin="${!which}"
    "$bin" bench "$ct" "${scene[@]}" --csv "$tmp/$which-$r.csv" >/dev/null 2>&1
    tail -n +2 "$tmp/$which-$r.csv" | cut -d, -f8 >> "$tmp/$which.txt"
  done
done
median() { sort -g "$1" | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
mo=$(median "$tmp/old.txt") mn=$(median "$tmp/new.txt")
echo "old: $mo ms, new: $mn ms (medians of $rounds alternating runs of 3 frames), speed-up $(awk "BEGIN {printf \"%.2f\", $mo/$mn}")x"
