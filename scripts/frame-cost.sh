#!/usr/bin/env bash
# What an option costs the floor issue's frame (the head CT under the bone TF at 800x600, 256
# slices, shadowed MSPP with 8 slices per pass, unless BASE_FLAGS says otherwise): each of the
# variants given (as "name|flags"; the first is the reference) timed ROUNDS times in a rotating
# order, each variant's frame median (GPU timestamps) divided by the first one's of the same round,
# the median of those ratios; the light buffer and GPU bytes beside. Writes CSV to OUT.
#   scripts/frame-cost.sh OUT.csv ROUNDS "name|flags" "name|flags" ...
#   (MSPP=path to the binary, BASE_FLAGS=flags replacing the frame's method/slices/spp)
set -euo pipefail
cd "$(dirname "$0")/.."
csv="$1" rounds="$2"
shift 2
bin="${MSPP:-target/release/mspp}"
ct=../shared/data/cranium_ct_256x256x108_uint16.raw
scene=("$ct" --spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40
  --size 800x600)
read -r -a frame <<< "${BASE_FLAGS:---slices 256 --spp 8 --methods mspp --mspp-variant prefix}"
variants=("$@")
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
n=${#variants[@]}
render_flags() { # bench's --methods and --mspp-variant are render's --method and --mspp-variant
  sed 's/--methods/--method/' <<< "$*"
}
for r in $(seq "$rounds"); do
  for k in $(seq 0 $((n - 1))); do
    i=$(((k + r) % n))
    IFS='|' read -r name flags <<< "${variants[$i]}"
    # shellcheck disable=SC2086
    "$bin" bench "${scene[@]}" "${frame[@]}" --shadows on $flags --frames 5 --warmup 1 \
      --rounds 1 --csv "$out/$i-$r.csv" > /dev/null 2> "$out/$i-$r.err" \
      || { cat "$out/$i-$r.err" >&2; exit 1; }
    if [ "$r" = 1 ]; then
      # shellcheck disable=SC2046,SC2086
      "$bin" render "${scene[@]}" $(render_flags "${frame[@]}") $flags --stats \
        --out "$out/$i.png" > "$out/$i.stats"
    fi
  done
done
device=$("$bin" render --size 8x8 --slices 16 --stats --out "$out/d.png" | sed -n 's/^adapter: //p')
python3 - "$out" "$rounds" "$device" "$csv" "${variants[@]}" << 'PY'
import csv, re, statistics as st, sys
out, rounds, device, path, variants = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5:]
ms = {i: [float(next(csv.DictReader(open(f"{out}/{i}-{r}.csv")))["median_ms"])
          for r in range(1, rounds + 1)] for i in range(len(variants))}
rows = []
print(f"device: {device}; medians of {rounds} rounds")
for i, v in enumerate(variants):
    name = v.split("|")[0]
    stats = open(f"{out}/{i}.stats").read()
    light = re.search(r"light buffers: (\S+)", stats)
    gpu = re.search(r"gpu bytes: (\d+)", stats)
    ratios = [a / b for a, b in zip(ms[i], ms[0])]
    rows.append((name, st.median(ms[i]), st.median(ratios), light.group(1) if light else "-",
                 gpu.group(1) if gpu else "-"))
    print(f"{name}: {st.median(ms[i]):.1f} ms, {st.median(ratios):.3f}x the first "
          f"({' '.join(f'{x:.2f}' for x in ratios)}), light buffer {rows[-1][3]}, "
          f"GPU bytes {rows[-1][4]}")
with open(path, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["device", "variant", "median_ms", "ratio_to_first", "light_buffer", "gpu_bytes"])
    for name, m, r, l, g in rows:
        w.writerow([device, name, f"{m:.1f}", f"{r:.3f}", l, g])
PY
