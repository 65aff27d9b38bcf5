#!/usr/bin/env bash
# Issue 21's accuracy: time against error with local shading and with soft shadows, a line per
# method and m, on the MRI head at 128x128 (docs/results/light-NAME.csv and .png); half-angle and
# MSPP m = 4 converging on the blobs and the head CT as well (light-NAME-SCENE.csv); the image
# grids with their light row on the MRI head and the CT (grid-light-mri.png, grid-light-ct.png);
# then what MSPP saves against half-angle at the same error (light-same-error.md).
#   scripts/light-accuracy.sh [FRAMES]   (LIGHTS="shaded soft-0.05 soft-0.2": which to run;
#   GRIDS=0: no grids)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
mspp=target/release/mspp out=docs/results frames="${1:-6}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
ct=(../shared/data/cranium_ct_256x256x108_uint16.raw --spacing 0.957,0.957,1.5 --tf ct-bone)
for light in "shaded|--shading 1" "soft-0.05|--soft-shadows 0.05" "soft-0.2|--soft-shadows 0.2"; do
  name=${light%%|*}
  [[ " ${LIGHTS:-shaded soft-0.05 soft-0.2} " == *" $name "* ]] || continue
  read -r -a flags <<< "${light#*|}"
  $mspp bench "${flags[@]}" --slices 32,64,128,256,512 --spp 2,4,8,16 --methods half-angle,mspp \
    --mspp-variant prefix --shadows on --frames "$frames" --warmup 2 --rounds 3 --accuracy \
    --csv $out/light-$name.csv --chart $out/light-$name.png
  for scene in blobs ct; do
    case $scene in blobs) v=(synth:blobs) ;; ct) v=("${ct[@]}") ;; esac
    $mspp bench "${v[@]}" "${flags[@]}" --slices 64,128,256,512 --spp 4 \
      --methods half-angle,mspp --mspp-variant prefix --shadows on --frames 1 --warmup 0 \
      --rounds 1 --accuracy --csv $out/light-$name-$scene.csv
  done
done
if [ "${GRIDS:-1}" = 1 ]; then
$mspp bench --size 256x256 --camera 30,20,2.3 --methods view-aligned --slices 16 --shadows off \
  --frames 1 --warmup 0 --csv /tmp/mspp-grid.csv --grid $out/grid-light-mri.png
$mspp bench "${ct[@]}" --camera 180,70,2.6 --light 220,40 --size 256x256 --methods view-aligned \
  --slices 16 --shadows off --frames 1 --warmup 0 --csv /tmp/mspp-grid.csv \
  --grid $out/grid-light-ct.png
fi
python3 - $out <<'PY'
# MSPP's time at 256 and 512 slices against half-angle's at the same error (half-angle's time on its
# front, interpolated in log time between the points bracketing MSPP's PSNR).
import csv, math, sys
out = sys.argv[1]
lines = ["| light | m | slices | MSPP dB | MSPP ms | half-angle ms at that dB | speed-up |", "|---|---|---|---|---|---|---|"]
import os
for name in ["shaded", "soft-0.05", "soft-0.2"]:
    if not os.path.exists(f"{out}/light-{name}.csv"):
        continue
    rows = list(csv.DictReader(open(f"{out}/light-{name}.csv")))
    # Half-angle's front: by time, each point more accurate than every faster one.
    ha = []
    for t, p in sorted((float(r["median_ms"]), float(r["psnr_db"])) for r in rows
                       if r["method"] == "half-angle"):
        if not ha or p > ha[-1][0]:
            ha.append((p, t))
    for r in rows:
        if r["method"] != "mspp" or r["slices"] not in ("256", "512"):
            continue
        p, t = float(r["psnr_db"]), float(r["median_ms"])
        at = None
        for (p0, t0), (p1, t1) in zip(ha, ha[1:]):
            if p0 <= p <= p1 and p1 > p0:
                f = (p - p0) / (p1 - p0)
                at = math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
        if at:
            sp, hs = f"{at / t:.2f}x", f"{at:.1f}"
        elif p > ha[-1][0]:
            # Past half-angle's best: faster than half-angle at any error it reaches.
            sp, hs = f"> {ha[-1][1] / t:.2f}x", f"> {ha[-1][1]:.1f} (its best, {ha[-1][0]:.2f} dB)"
        else:
            sp, hs = "below half-angle's range", "-"
        lines.append(f"| {name} | {r['spp']} | {r['slices']} | {p:.2f} | {t:.1f} | {hs} | {sp} |")
open(f"{out}/light-same-error.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
