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
# The floor issue's CT frame: what each step bought (side by side with the build before it), the
# peer (VTK), accuracy before and after at the same slice counts, auto against nyquist.
bash scripts/floor.sh 0d87967 7
bash scripts/peer.sh 5
# Issue 11: point sampling against pre-integrated slabs, and the wood-grain grid for both.
bash scripts/integration.sh
$mspp bench --size 256x256 --camera 30,20,2.3 --methods view-aligned --slices 16 --shadows off \
    --frames 1 --warmup 0 --integration point,preintegrated --csv /tmp/mspp-grid.csv \
    --grid $out/grid-integration.png
ct=../shared/data/cranium_ct_256x256x108_uint16.raw
s=(--spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40 --size 400x300)
for b in now before; do
  bin=$mspp; [ $b = before ] && bin=target/floor-base/release/mspp
  $bin bench $ct "${s[@]}" --slices 128,256 --spp 8 --methods view-aligned,half-angle,mspp \
      --mspp-variant prefix --shadows on,off --frames 1 --warmup 0 --rounds 1 --accuracy \
      --csv $out/floor-accuracy-ct-$b.csv
done
a=(--slices auto,nyquist --spp 8 --methods view-aligned,half-angle,mspp --mspp-variant prefix
   --shadows on,off --frames 3 --warmup 1 --rounds 2 --accuracy)
$mspp bench $ct "${s[@]}" "${a[@]}" --csv $out/auto-ct.csv
$mspp bench "${a[@]}" --csv $out/auto-mri.csv
$mspp bench synth:blobs "${a[@]}" --csv $out/auto-blobs.csv
# Issue 20: the cut's cost and accuracy. Issue 21: what the new referee moved (against a build
# before it, when one is given as OLD_MSPP), local shading's and soft shadows' cost and accuracy.
bash scripts/cut-cost.sh
bash scripts/cut-accuracy.sh
[ -n "${OLD_MSPP:-}" ] && bash scripts/referee-moved.sh "$OLD_MSPP"
bash scripts/light-cost.sh
bash scripts/light-accuracy.sh
