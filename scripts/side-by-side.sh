#!/usr/bin/env bash
# Times two builds of mspp against each other on this machine, as the brief asks of a speed
# claim: PAIRS alternating runs of the same `mspp bench` (the order flips every pair, so drift
# falls on both), and per configuration the median of the new/old ratios of the frame medians,
# beside the ratio of the processes' CPU time (user + system: on a shared VM less noisy than the
# wall clock, since time stolen by the host is not charged to the process).
#   scripts/side-by-side.sh OLD_BINARY NEW_BINARY PAIRS -- BENCH_ARGS...
# e.g. scripts/side-by-side.sh /tmp/mspp-old target/release/mspp 7 -- VOLUME --methods mspp ...
set -euo pipefail
[ $# -ge 4 ] && [ "$4" = "--" ] || {
  echo "usage: $0 OLD_BINARY NEW_BINARY PAIRS -- BENCH_ARGS..." >&2
  exit 2
}
old="$1" new="$2" pairs="$3"
shift 4
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for r in $(seq "$pairs"); do
  order=(old new)
  [ $((r % 2)) -eq 0 ] && order=(new old)
  for b in "${order[@]}"; do
    bin="$old"
    [ "$b" = new ] && bin="$new"
    /usr/bin/time -f "%U %S" -o "$out/$b-$r.time" "$bin" bench "$@" --csv "$out/$b-$r.csv" \
      > /dev/null 2> "$out/$b-$r.err" || { cat "$out/$b-$r.err" >&2; exit 1; }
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
