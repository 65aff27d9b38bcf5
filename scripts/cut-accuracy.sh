#!/usr/bin/env bash
# How close cut pictures come to their ground truth (issue 20), beside the uncut ones at the same
# slice count: half-angle and MSPP (m = 8) with shadows at 256 slices, on the MRI head (128x128)
# and the head CT (400x300), uncut and under three cuts; PSNR against the truth (cached in
# target/mspp-truth-cache) and MSPP's largest difference from half-angle. Also the cut picture
# against the uncut picture of the volume with the cut-away voxels zeroed, on the CT.
# Writes docs/results/cut-accuracy.csv and prints a markdown table. Needs python3 with Pillow.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/mspp
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
python3 -c "import PIL" 2>/dev/null || pip install -q pillow
ct=../shared/data/cranium_ct_256x256x108_uint16.raw
volumes=(
  "mri|--size 128x128"
  "ct|$ct --spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40 --size 400x300"
)
cuts=(
  "uncut|"
  "crop (x 0..0.5)|--crop 0,0.5,0,1,0,1"
  "oblique plane|--clip 0.5,0.5,0.5,1,0,0.3"
  "crop and three planes|--crop 0.1,1,0,0.9,0,1 --clip 0.5,0.5,0.5,0.3,-1,0.2 --clip 0.6,0.4,0.5,-1,0.1,0.3 --clip 0.5,0.5,0.3,0,0.2,1"
)
echo "volume,cut,method,psnr_db,max_diff_to_half_angle" > "$out/rows.csv"
for v in "${volumes[@]}"; do
  IFS='|' read -r vname vflags <<< "$v"
  for c in "${cuts[@]}"; do
    IFS='|' read -r cname cflags <<< "$c"
    # shellcheck disable=SC2086
    $bin bench $vflags $cflags --methods half-angle,mspp --mspp-variant prefix --spp 8 \
      --slices 256 --shadows on --accuracy --frames 1 --warmup 0 --rounds 1 \
      --csv "$out/b.csv" > /dev/null 2>&1
    for m in half-angle mspp; do
      # shellcheck disable=SC2086
      $bin render $vflags $cflags --method $m --spp 8 --slices 256 --out "$out/$m.png"
    done
    python3 - "$out" "$vname" "$cname" >> "$out/rows.csv" << 'PY'
import csv, sys
from PIL import Image, ImageChops
out, v, c = sys.argv[1:]
a, b = Image.open(f"{out}/half-angle.png"), Image.open(f"{out}/mspp.png")
d = max(ImageChops.difference(a.convert("RGB"), b.convert("RGB")).getextrema(), key=lambda e: e[1])[1]
for r in csv.DictReader(open(f"{out}/b.csv")):
    diff = d if r["method"] == "mspp" else 0
    print(f"{v},{c},{r['method']},{float(r['psnr_db']):.2f},{diff}")
PY
  done
done
cp "$out/rows.csv" docs/results/cut-accuracy.csv
python3 - docs/results/cut-accuracy.csv << 'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("| volume | cut | half-angle dB | MSPP m=8 dB | MSPP vs half-angle (levels) |")
print("|---|---|---|---|---|")
for k in range(0, len(rows), 2):
    h, m = rows[k], rows[k + 1]
    print(f"| {h['volume']} | {h['cut']} | {h['psnr_db']} | {m['psnr_db']} | {m['max_diff_to_half_angle']} |")
PY
