#!/usr/bin/env bash
# What layers cost (issue 30): frame time with 0, 1, 2 and 3 layers over the head CT at 800x600
# (the RT Dose fixture, then the same dose moved 20 mm either way as a second and third plan),
# and the MRI with and without its AAL atlas; MSPP (m = 8) beside half-angle, 256 slices,
# shadows on. The counts alternate within each round (ROUNDS rounds), so drift on a noisy
# machine falls on all alike; each cell is the median over rounds of each run's median frame,
# and the ratio is to no layers in the same rounds. Prints a markdown table; the device is
# named beside it.
#   scripts/layers-cost.sh [ROUNDS] [SIZE]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-5}" size="${2:-800x600}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
bin=target/release/mspp
[ -x "$bin" ] || cargo build --release -q --bin mspp
data=../shared/data
ct="$data/formats/cranium_ct_dicom" dose=tests/fixtures/dose/ct_dose.dcm
mri="$data/layers/ch2.nii.gz" atlas="$data/layers/aal.nii.gz,labels=$data/layers/aal.nii.txt,opacity=0.3"
out="$(mktemp -d)"
printf '1 0 0 20\n0 1 0 0\n0 0 1 0\n0 0 0 1\n' >"$out/plus.txt"
printf '1 0 0 -20\n0 1 0 0\n0 0 1 0\n0 0 0 1\n' >"$out/minus.txt"
d1="$dose,range=0:60" d2="$dose,range=0:60,transform=$out/plus.txt" d3="$dose,range=0:60,transform=$out/minus.txt"
declare -A layers=(
  [ct0]="" [ct1]="--layer $d1" [ct2]="--layer $d1 --layer $d2" [ct3]="--layer $d1 --layer $d2 --layer $d3"
  [mri0]="" [mri1]="--layer $atlas"
)
base() { case "$1" in ct*) echo "$ct" ;; *) echo "$mri --orient anatomical" ;; esac; }
for r in $(seq 1 "$rounds"); do
  for k in ct0 ct1 ct2 ct3 mri0 mri1; do
    # shellcheck disable=SC2046,SC2086
    "$bin" bench $(base "$k") ${layers[$k]} --size "$size" --methods mspp,half-angle --spp 8 \
      --slices 256 --shadows on --frames 3 --warmup 1 --csv "$out/$k-$r.csv" 2>"$out/$k-$r.log"
    echo "round $r $k done" >&2
  done
done
device="$(sed -n 's/.* on \(.*\), [0-9]*x[0-9]*, volume.*/\1/p' "$out/ct0-1.log" | head -1)"
python3 - "$out" "$rounds" "$size" "$device" <<'EOF'
import csv, statistics, sys
out, rounds, size, device = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
def cell(k, method):
    v = []
    for r in range(1, rounds + 1):
        for row in csv.DictReader(open(f"{out}/{k}-{r}.csv")):
            if row["method"] == method:
                v.append(float(row["median_ms"]))
    return statistics.median(v), v
print(f"Frame time, {size}, 256 slices, shadows on, median of {rounds} alternating rounds ({device})\n")
print("| scene | layers | MSPP m=8 ms | x no layers | half-angle ms | x no layers | GPU bytes (MSPP) |")
print("|---|---|---|---|---|---|---|")
for scene, ks in (("head CT + dose", ["ct0", "ct1", "ct2", "ct3"]), ("MRI + AAL atlas", ["mri0", "mri1"])):
    base_m, base_h = cell(ks[0], "mspp")[0], cell(ks[0], "half-angle")[0]
    for n, k in enumerate(ks):
        m, h = cell(k, "mspp")[0], cell(k, "half-angle")[0]
        gb = next(r["gpu_bytes"] for r in csv.DictReader(open(f"{out}/{k}-1.csv")) if r["method"] == "mspp")
        print(f"| {scene} | {n} | {m:.0f} | {m / base_m:.2f} | {h:.0f} | {h / base_h:.2f} | {gb} |")
EOF
