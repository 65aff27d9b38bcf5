#!/usr/bin/env bash
# What a cut saves (issue 20): the floor issue's frame (the head CT under the bone TF at 800x600,
# 256 slices, shadowed MSPP with 8 slices per pass) uncut and under cuts keeping part of it,
# timed ROUNDS times in a rotating order (drift falls on every cut alike), each cut's frame
# median divided by the uncut one's of the same round; the median of those ratios per cut, the
# light buffer and drawn slices beside it. Writes docs/results/cut-cost.csv.
#   scripts/cut-cost.sh [MSPP] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-target/release/mspp}" rounds="${2:-5}"
ct=../shared/data/cranium_ct_256x256x108_uint16.raw
base=("$ct" --spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40
  --size 800x600 --slices 256 --spp 8 --methods mspp --mspp-variant prefix --shadows on
  --frames 5 --warmup 1 --rounds 1)
# name|flags: the half and the quarter keep that share of the volume's box.
cuts=(
  "uncut|"
  "half (crop x 0..0.5)|--crop 0,0.5,0,1,0,1"
  "quarter (crop x 0..0.5, z 0.5..1)|--crop 0,0.5,0,1,0.5,1"
  "half (oblique plane)|--clip 0.5,0.5,0.5,1,0,0.3"
  "half (oblique plane, fragments)|--clip 0.5,0.5,0.5,1,0,0.3 --cut-by fragments"
  "six planes around the centre (geometry)|--clip 0.1568,0.4314,0.5000,1,0.2,0 --clip 0.8432,0.5000,0.4314,-1,0,0.2 --clip 0.5000,0.1568,0.4314,0,1,0.2 --clip 0.4314,0.8432,0.5000,0.2,-1,0 --clip 0.5000,0.4314,0.1568,0,0.2,1 --clip 0.5000,0.5000,0.8500,0,0,-1"
  "six planes around the centre (fragments)|--clip 0.1568,0.4314,0.5000,1,0.2,0 --clip 0.8432,0.5000,0.4314,-1,0,0.2 --clip 0.5000,0.1568,0.4314,0,1,0.2 --clip 0.4314,0.8432,0.5000,0.2,-1,0 --clip 0.5000,0.4314,0.1568,0,0.2,1 --clip 0.5000,0.5000,0.8500,0,0,-1 --cut-by fragments"
)
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
n=${#cuts[@]}
for r in $(seq "$rounds"); do
  for k in $(seq 0 $((n - 1))); do
    i=$(((k + r) % n))
    IFS='|' read -r name flags <<< "${cuts[$i]}"
    # shellcheck disable=SC2086
    "$bin" bench "${base[@]}" $flags --csv "$out/$i-$r.csv" > /dev/null 2> "$out/$i-$r.err" \
      || { cat "$out/$i-$r.err" >&2; exit 1; }
    # The same frame's light buffer and slices drawn, from --stats.
    # shellcheck disable=SC2086
    "$bin" render "$ct" --spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 \
      --light 220,40 --size 800x600 --slices 256 --spp 8 $flags --stats --out "$out/$i.png" \
      > "$out/$i.stats"
  done
done
device=$("$bin" render --size 8x8 --slices 16 --stats --out "$out/d.png" | sed -n 's/^adapter: //p')
python3 - "$out" "$rounds" "$device" "${cuts[@]}" << 'PY'
import csv, re, statistics as st, sys
out, rounds, device, cuts = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4:]
ms = {i: [float(next(csv.DictReader(open(f"{out}/{i}-{r}.csv")))["median_ms"])
          for r in range(1, rounds + 1)] for i in range(len(cuts))}
rows = []
print(f"device: {device}; medians of {rounds} rounds")
for i, c in enumerate(cuts):
    name = c.split("|")[0]
    stats = open(f"{out}/{i}.stats").read()
    light = re.search(r"light buffers: (\S+)", stats)
    slices = re.search(r"slices: (\d+)", stats)
    ratios = [a / b for a, b in zip(ms[i], ms[0])]
    rows.append((name, st.median(ms[i]), st.median(ratios), light.group(1) if light else "-"))
    print(f"{name}: {st.median(ms[i]):.1f} ms, {st.median(ratios):.3f}x uncut "
          f"({' '.join(f'{x:.2f}' for x in ratios)}), light buffer {rows[-1][3]}")
with open("docs/results/cut-cost.csv", "w") as f:
    f.write("device,cut,median_ms,ratio_to_uncut,light_buffer\n")
    for name, m, r, l in rows:
        f.write(f"{device.replace(',', ';')},{name},{m:.1f},{r:.3f},{l}\n")
PY
