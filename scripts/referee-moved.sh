#!/usr/bin/env bash
# What the new referee moved (issue 21): the same GPU configurations scored by an older build's
# ground truth and by this one's, on the blobs, the MRI head and the head CT at 128x128
# (half-angle and MSPP m = 4, 8 at 64-512 slices, shadows on and off). OLD is an mspp binary built
# from a commit before the new referee (e.g. a018773). Writes docs/results/referee-moved.csv.
#   scripts/referee-moved.sh OLD_MSPP_BINARY
set -euo pipefail
cd "$(dirname "$0")/.."
old="${1:?usage: scripts/referee-moved.sh OLD_MSPP_BINARY}"
cargo build --release --quiet
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
ct=(../shared/data/cranium_ct_256x256x108_uint16.raw --spacing 0.957,0.957,1.5 --tf ct-bone)
for b in old new; do
  bin=target/release/mspp; [ "$b" = old ] && bin="$old"
  for sc in blobs mri ct; do
    case $sc in blobs) v=(synth:blobs) ;; mri) v=() ;; ct) v=("${ct[@]}") ;; esac
    "$bin" bench "${v[@]}" --size 128x128 --slices 64,128,256,512 --spp 4,8 \
      --methods half-angle,mspp --mspp-variant prefix --shadows on,off --frames 1 --warmup 0 \
      --rounds 1 --accuracy --csv "$tmp/$b-$sc.csv" >/dev/null
  done
done
python3 - "$tmp" docs/results/referee-moved.csv <<'PY'
import csv, sys
tmp, out = sys.argv[1], sys.argv[2]
with open(out, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["scene", "method", "spp", "shadows", "slices", "psnr_old_db", "psnr_new_db"])
    for sc in ["blobs", "mri", "ct"]:
        key = lambda r: (r["method"], r["spp"], r["shadows"], r["slices"])
        old = {key(r): r["psnr_db"] for r in csv.DictReader(open(f"{tmp}/old-{sc}.csv"))}
        for r in csv.DictReader(open(f"{tmp}/new-{sc}.csv")):
            w.writerow([sc, *key(r), old[key(r)], r["psnr_db"]])
PY
echo "wrote docs/results/referee-moved.csv"
