#!/usr/bin/env bash
# The layers' picture grid (issue 30) in docs/layers.png: the MRI with its AAL atlas (hard
# shadows, soft shadows, cut open with local shading) and the head CT with the dose fixture (whole,
# cut open), MSPP m = 8, 256 slices, each labelled. Needs montage (ImageMagick).
#   scripts/layers-pictures.sh [SIZE]
set -euo pipefail
cd "$(dirname "$0")/.."
size="${1:-400x300}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
bin=target/release/mspp
[ -x "$bin" ] || cargo build --release -q --bin mspp
L=../shared/data/layers ct=../shared/data/formats/cranium_ct_dicom
atlas="$L/aal.nii.gz,labels=$L/aal.nii.txt,opacity=0.5" dose=tests/fixtures/dose/ct_dose.dcm,range=0:60
out="$(mktemp -d)"
common=(--size "$size" --method mspp --spp 8 --slices 256)
mri=("$L/ch2.nii.gz" --orient anatomical --layer "$atlas" --camera 20,45,3.2)
"$bin" render "${mri[@]}" "${common[@]}" --out "$out/1.png"
"$bin" render "${mri[@]}" "${common[@]}" --soft-shadows 0.1 --out "$out/2.png"
"$bin" render "${mri[@]}" "${common[@]}" --crop 0,1,0,1,0,0.55 --shading 1 --out "$out/3.png"
ctv=("$ct" --orient anatomical --tf ct-bone --layer "$dose" --camera 30,55,2.6)
"$bin" render "${ctv[@]}" "${common[@]}" --out "$out/4.png"
"$bin" render "${ctv[@]}" "${common[@]}" --crop 0,1,0,1,0,0.6 --out "$out/5.png"
"$bin" render "${ctv[@]}" "${common[@]}" --crop 0,1,0,1,0,0.6 --soft-shadows 0.1 --out "$out/6.png"
montage -label 'MRI + AAL atlas, hard shadows' "$out/1.png" -label 'soft shadows R 0.1' "$out/2.png" \
  -label 'cut open, local shading' "$out/3.png" -label 'head CT + dose (wash, 0-60 Gy)' "$out/4.png" \
  -label 'cut open' "$out/5.png" -label 'cut open, soft shadows R 0.1' "$out/6.png" \
  -tile 3x2 -geometry +2+2 -background black -fill white \
  -font /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf docs/layers.png
echo "wrote docs/layers.png" >&2
