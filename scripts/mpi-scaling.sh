#!/usr/bin/env bash
# Strong scaling of the distributed renderer (issue 13): one volume and scene rendered by
# `mpirun -n K mspp bench --distributed` for K in $RANKS (default 1 2 4), LP_NUM_THREADS=1 per
# rank so lavapipe's ranks do not fight over cores; each run appends its medians (frame, light
# maps, scan, render, composite; bytes per rank and sent) to $CSV, and the chart beside it is
# redrawn from every row.
#   scripts/mpi-scaling.sh [extra mspp bench flags]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --mpi
cargo build --release --features mpi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
csv="${CSV:-target/scaling.csv}"
rm -f "$csv"
volume="${VOLUME:-../shared/data/cranium_ct_256x256x108_uint16.raw}"
for k in ${RANKS:-1 2 4}; do
  mpirun -n "$k" --oversubscribe --mca btl_vader_single_copy_mechanism none \
    -x LP_NUM_THREADS=1 target/release/mspp bench "$volume" --distributed \
    --methods mspp --mspp-variant prefix --slices 256 --spp 4 --shadows on --tf ct-bone \
    --size 800x600 --frames "${FRAMES:-5}" --warmup 1 --csv "$csv" --chart "${csv%.csv}.png" "$@"
done
echo "rows in $csv, chart in ${csv%.csv}.png"
