#!/usr/bin/env bash
# Reruns every measurement behind docs/results.md (about 10 minutes on lavapipe, 2 cores, once the
# ground truths are cached in target/mspp-truth-cache). The prose in docs/results.md quotes these
# files: read the new numbers before keeping it.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
mspp=target/release/mspp
out=docs/results
# Run A: the paper's tables, the speed-vs-accuracy, time and memory charts (128x128).
$mspp bench --frames 12 --warmup 3 --rounds 4 --accuracy --csv $out/bench-128.csv \
    --chart $out/speed-vs-accuracy.png --tables $out/tables-128.md
# Run B: the configurations issue 5's target names, more frames, both timers.
for t in gpu wall; do
    $mspp bench --slices 256,512 --spp 4,5,6,7 --methods half-angle,mspp,floor \
        --mspp-variant prefix --shadows on --frames 20 --warmup 3 --rounds 5 --timer $t \
        --csv $out/focus-128-$t.csv
done
# Shadow estimators as chart lines of their own.
$mspp bench --methods half-angle,mspp --mspp-variant prefix --spp 6 --shadows on \
    --shadow-estimator midpoint,plain --slices 32,64,128,256,512 --frames 6 --warmup 2 \
    --rounds 3 --accuracy --csv $out/estimators.csv --chart $out/estimators.png
# 800x600, where fill dominates: accuracy and memory for all methods, then timing with more frames.
$mspp bench --size 800x600 --slices 128,256,512 --spp 4,6,8 --frames 3 --warmup 1 --accuracy \
    --csv $out/bench-800x600.csv --chart $out/speed-vs-accuracy-800x600.png \
    --tables $out/tables-800x600.md
$mspp bench --size 800x600 --slices 256,512 --spp 4,8 --methods half-angle,mspp,floor \
    --mspp-variant prefix --shadows on --frames 8 --warmup 1 --rounds 4 \
    --csv $out/focus-800x600.csv
# The half-angle flip sweep and the image grid.
$mspp bench --slices 256 --methods half-angle --frames 1 --csv /tmp/mspp-flip.csv \
    --flip-sweep $out/flip-sweep.csv
$mspp bench --size 256x256 --camera 30,20,2.3 --methods view-aligned --slices 16 --shadows off \
    --frames 1 --warmup 0 --csv /tmp/mspp-grid.csv --grid $out/grid.png
