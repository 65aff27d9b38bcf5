#!/usr/bin/env bash
# What local shading and soft shadows cost (issue 21): the floor issue's frame (MSPP m = 8) plain,
# shaded with gradients taken on the fly and from the gradient texture, and with soft shadows of
# two spreads; then half-angle plain and soft (scripts/frame-cost.sh: rotating rounds, each
# variant's frame over the plain one's of the same round). Writes docs/results/light-cost*.csv.
#   scripts/light-cost.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
r="${1:-5}"
bash scripts/frame-cost.sh docs/results/light-cost.csv "$r" \
  "plain|" \
  "shading 1, gradients on the fly|--shading 1 --gradient fly" \
  "shading 1, gradient texture|--shading 1 --gradient texture" \
  "soft shadows R 0.05|--soft-shadows 0.05" \
  "soft shadows R 0.2|--soft-shadows 0.2" \
  "shading 1 and soft shadows R 0.05|--shading 1 --soft-shadows 0.05"
BASE_FLAGS="--slices 256 --methods half-angle" bash scripts/frame-cost.sh \
  docs/results/light-cost-half-angle.csv "$r" \
  "half-angle plain|" \
  "half-angle, soft shadows R 0.05|--soft-shadows 0.05"
