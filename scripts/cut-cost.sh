#!/usr/bin/env bash
# What a cut saves (issue 20): the floor issue's frame uncut and under cuts keeping part of it
# (scripts/frame-cost.sh: rotating rounds, each cut's frame over the uncut one's of the same
# round). Writes docs/results/cut-cost.csv.
#   scripts/cut-cost.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
six="--clip 0.1568,0.4314,0.5000,1,0.2,0 --clip 0.8432,0.5000,0.4314,-1,0,0.2 --clip 0.5000,0.1568,0.4314,0,1,0.2 --clip 0.4314,0.8432,0.5000,0.2,-1,0 --clip 0.5000,0.4314,0.1568,0,0.2,1 --clip 0.5000,0.5000,0.8500,0,0,-1"
bash scripts/frame-cost.sh docs/results/cut-cost.csv "${1:-5}" \
  "uncut|" \
  "half (crop x 0..0.5)|--crop 0,0.5,0,1,0,1" \
  "quarter (crop x 0..0.5, z 0.5..1)|--crop 0,0.5,0,1,0.5,1" \
  "half (oblique plane)|--clip 0.5,0.5,0.5,1,0,0.3" \
  "half (oblique plane, fragments)|--clip 0.5,0.5,0.5,1,0,0.3 --cut-by fragments" \
  "six planes around the centre (geometry)|$six" \
  "six planes around the centre (fragments)|$six --cut-by fragments"
