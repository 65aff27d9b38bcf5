#!/usr/bin/env bash
# The light-volume method's numbers (issue 31), printed as markdown with the device named:
#  1. accuracy against the truth beside half-angle at 64-512 slices: the MRI head at 128x128,
#     hard shadows and soft at R 0.05 and 0.2, and the blobs (bench --accuracy);
#  2. convergence: the light volume's grid and steps halved and doubled on the MRI at R 0 and
#     0.2 (256 slices): PSNR, how far (8-bit levels) each picture lies from the finest, the light's
#     bytes and its build time;
#  3. time on the head CT at 800x600, bone TF, 256 slices, alternating rounds: the camera-only
#     frame (the light kept), the frame that builds it, the same method unshadowed, MSPP m = 8
#     shadowed; and the build's time and memory on the CT and the MRI at R 0 and 0.2.
#   scripts/light-volume.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-3}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
bin=target/release/mspp
[ -x "$bin" ] || cargo build --release -q --bin mspp
out="$(mktemp -d)"
ct=(../shared/data/formats/cranium_ct_dicom)
device() { sed -n 's/.* on \(.*\), [0-9]*x[0-9]*, volume.*/\1/p' "$1" | head -1; }

echo "## 1. Accuracy against the truth (128x128)"
for scene in "mri|" "mri-soft-0.05|--soft-shadows 0.05" "mri-soft-0.2|--soft-shadows 0.2" \
  "blobs|synth:blobs" "blobs-soft-0.2|synth:blobs --soft-shadows 0.2"; do
  name=${scene%%|*}
  read -r -a flags <<< "${scene#*|}"
  "$bin" bench "${flags[@]}" --methods light-volume,half-angle --slices 64,128,256,512 \
    --shadows on --frames 1 --warmup 0 --accuracy --csv "$out/acc-$name.csv" 2>"$out/acc-$name.log"
done
echo "($(device "$out/acc-mri.log"))"
python3 - "$out" <<'EOF'
import csv, sys
out = sys.argv[1]
print("\n| scene | method | 64 | 128 | 256 | 512 |\n|---|---|---|---|---|---|")
for name in ["mri", "mri-soft-0.05", "mri-soft-0.2", "blobs", "blobs-soft-0.2"]:
    rows = list(csv.DictReader(open(f"{out}/acc-{name}.csv")))
    for m in ["light-volume", "half-angle"]:
        cells = [f"{float(r['psnr_db']):.1f}" for r in rows if r["method"] == m]
        print(f"| {name} | {m} | " + " | ".join(cells) + " |")
EOF

echo
echo "## 2. Convergence of the light volume's grid (MRI head, 256 slices, 128x128)"
# The MRI's longest side across the light is about 128 voxels: 128 texels is one a voxel.
for r in 0 0.2; do
  for g in "64 1" "128 1" "256 2" "512 4"; do
    read -r res steps <<< "$g"
    f="$out/conv-$r-$res.png"
    "$bin" render --size 128x128 --slices 256 --method light-volume --soft-shadows "$r" \
      --light-volume-res "$res" --light-volume-steps "$steps" --out "$f" --stats >"$f.log" 2>&1
  done
  "$bin" render --size 128x128 --method reference --soft-shadows "$r" --out "$out/truth-$r.png" 2>/dev/null
done
python3 - "$out" <<'EOF'
import subprocess, sys, re
out = sys.argv[1]
def cmp(metric, a, b):
    p = subprocess.run(["compare", "-metric", metric, a, b, "null:"], capture_output=True, text=True)
    return p.stderr.split()[0]
print("\n| R | texels across | steps a texel | PSNR vs truth | levels from the finest | light bytes |")
print("|---|---|---|---|---|---|")
for r in ["0", "0.2"]:
    finest = f"{out}/conv-{r}-512.png"
    for res, steps in [(64, 1), (128, 1), (256, 2), (512, 4)]:
        f = f"{out}/conv-{r}-{res}.png"
        log = open(f + ".log").read()
        b = re.search(r"light volume: (\d+) bytes", log)
        pae = float(cmp("PAE", f, finest))
        print(f"| {r} | {res} | {steps} | {cmp('PSNR', f, f'{out}/truth-{r}.png')} | "
              f"{round(pae / 257)} | {b.group(1) if b else '?'} |")
EOF

echo
echo "## 3. Time: the head CT at 800x600, bone TF, 256 slices ($rounds alternating rounds)"
for k in $(seq 1 "$rounds"); do
  for c in "lv|--methods light-volume --shadows on" "lv-off|--methods light-volume --shadows off" \
    "mspp|--methods mspp --spp 8 --shadows on" "va|--methods view-aligned --shadows off"; do
    name=${c%%|*}
    read -r -a flags <<< "${c#*|}"
    "$bin" bench "${ct[@]}" "${flags[@]}" --size 800x600 --slices 256 --frames 3 --warmup 1 \
      --csv "$out/time-$name-$k.csv" 2>"$out/time-$name-$k.log"
  done
done
echo "($(device "$out/time-lv-1.log"))"
python3 - "$out" "$rounds" <<'EOF'
import csv, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def col(name, method, key):
    v = [float(r[key]) for k in range(1, rounds + 1)
         for r in csv.DictReader(open(f"{out}/time-{name}-{k}.csv")) if r["method"] == method and r[key]]
    return statistics.median(v)
lv, built = col("lv", "light-volume", "median_ms"), col("lv", "light-volume", "build_ms")
off, mspp, va = col("lv-off", "light-volume", "median_ms"), col("mspp", "mspp", "median_ms"), col("va", "view-aligned", "median_ms")
mem = col("lv", "light-volume", "light_bytes")
print("\n| frame | ms | x the light volume's camera-only frame |\n|---|---|---|")
for what, ms in [("light volume, camera only (light kept)", lv), ("light volume, light built", built),
                 ("light volume, shadows off", off), ("MSPP m=8, shadows on", mspp),
                 ("view-aligned, shadows off", va)]:
    print(f"| {what} | {ms:.0f} | {ms / lv:.2f} |")
print(f"\ncamera-only over the unshadowed frame: {lv / off:.2f}; light volume {mem / 2**20:.0f} MiB")
EOF
rm -rf "$out"
