#!/usr/bin/env bash
# Times two builds of mspp against each other on this machine, the way a speed claim is made
# here: PAIRS alternating runs of the same `mspp bench` (the order flips every pair, so drift falls
# on both), and per configuration the median of the new/old ratios of the frame medians (GPU
# timestamps), beside the same for the processes' CPU time (user + system: on a shared VM less
# noisy than the wall clock, since time stolen by the host is not charged to the process).
# Without BENCH_ARGS it times the floor issue's frame: the head CT under the bone TF at 800x600,
# 256 slices, shadowed MSPP with 8 slices per pass; BENCH_ARGS replace that scene whole.
#   scripts/speedup.sh OLD_MSPP NEW_MSPP [PAIRS] [-- BENCH_ARGS...]
# e.g. scripts/speedup.sh /tmp/mspp-old target/release/mspp 11 -- VOLUME --methods mspp ...
set -euo pipefail
[ $# -ge 2 ] || {
  echo "usage: $0 OLD_MSPP NEW_MSPP [PAIRS] [-- BENCH_ARGS...]" >&2
  exit 2
}
old="$1" new="$2" pairs=5
shift 2
if [ $# -gt 0 ] && [ "$1" != "--" ]; then
  pairs="$1"
  shift
fi
[ "${1:-}" = "--" ] && shift
if [ $# -eq 0 ]; then
  ct="$(dirname "$0")/../../shared/data/cranium_ct_256x256x108_uint16.raw"
  set -- "$ct" --spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40 \
    --size 800x600 --slices 256 --spp 8 --methods mspp --mspp-variant prefix --shadows on \
    --frames 3 --warmup 1 --rounds 1
fi
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
TIMEFORMAT='%U %S'
for r in $(seq "$pairs"); do
  order=(old new)
  [ $((r % 2)) -eq 0 ] && order=(new old)
  for b in "${order[@]}"; do
    bin="$old"
    [ "$b" = new ] && bin="$new"
    { time "$bin" bench "$@" --csv "$out/$b-$r.csv" > /dev/null 2> "$out/$b-$r.err"; } \
      2> "$out/$b-$r.time" || { cat "$out/$b-$r.err" >&2; exit 1; }
  done
done
python3 - "$out" "$pairs" << 'EOF'
import csv, statistics as st, sys
out, pairs = sys.argv[1], int(sys.argv[2])
frames, cpu = {}, {"old": [], "new": []}
for r in range(1, pairs + 1):
    for b in ("old", "new"):
        u, s = open(f"{out}/{b}-{r}.time").read().split()[-2:]
        cpu[b].append(float(u) + float(s))
        for x in csv.DictReader(open(f"{out}/{b}-{r}.csv")):
            key = ", ".join(f"{k} {x[k]}" for k in ("method", "shadows", "slices", "spp"))
            frames.setdefault(key, {"old": [], "new": []})[b].append(float(x["median_ms"]))
for key, v in frames.items():
    ratios = [n / o for n, o in zip(v["new"], v["old"])]
    print(f"{key}: old {st.median(v['old']):.1f} ms, new {st.median(v['new']):.1f} ms, "
          f"new/old median {st.median(ratios):.3f} ({' '.join(f'{x:.2f}' for x in ratios)})")
ratios = [n / o for n, o in zip(cpu["new"], cpu["old"])]
print(f"process CPU time: old {st.median(cpu['old']):.2f} s, new {st.median(cpu['new']):.2f} s, "
      f"new/old median {st.median(ratios):.3f} ({' '.join(f'{x:.2f}' for x in ratios)})")
EOF
