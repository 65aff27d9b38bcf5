#!/usr/bin/env bash
# Issue 11's measurements: point sampling against pre-integrated slabs, every method, with and
# without shadows, on the MRI head and the blobs (128x128) and the head CT (400x300): speed against
# accuracy with a line per integration and the Pareto front over both, the table of which wins at
# each error level, fragments counted per frame (time per fragment), and CT at 800x600 where fill
# dominates. Ground truths are cached in target/mspp-truth-cache.
set -euo pipefail
cd "$(dirname "$0")/.."
mspp=target/release/mspp
out=docs/results
common=(--methods view-aligned,half-angle,mspp --mspp-variant prefix --spp 8 --shadows on,off
        --integration point,preintegrated --accuracy)
$mspp bench "${common[@]}" --slices 32,64,128,256,512 --frames 6 --warmup 2 --rounds 3 \
    --csv $out/integration-mri.csv --chart $out/integration-mri.png --tables $out/integration-mri.md
$mspp bench synth:blobs "${common[@]}" --slices 32,64,128,256,512 --frames 6 --warmup 2 --rounds 3 \
    --csv $out/integration-blobs.csv --chart $out/integration-blobs.png \
    --tables $out/integration-blobs.md
ct=../shared/data/cranium_ct_256x256x108_uint16.raw
s=(--spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40)
$mspp bench $ct "${s[@]}" "${common[@]}" --size 400x300 --slices 64,128,256,512 --frames 3 \
    --warmup 1 --rounds 3 --csv $out/integration-ct.csv --chart $out/integration-ct.png \
    --tables $out/integration-ct.md
$mspp bench $ct "${s[@]}" --methods mspp --mspp-variant prefix --spp 8 --shadows on \
    --integration point,preintegrated --size 800x600 --slices 128,256 --frames 5 --warmup 1 \
    --rounds 5 --csv $out/integration-ct-800x600.csv
