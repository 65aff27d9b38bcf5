#!/usr/bin/env bash
# The web page's numbers beside the desktop's, on this machine (docs/results.md, issue 23): the
# module's size (and gzipped), the time from navigation to the viewer's first frame (median of
# LOADS page loads), and frame times of the same scenes in headless Chromium (WebGPU on
# SwiftShader; the link's frames=N hook: the time between one frame's end on the GPU and the
# next's, a steady stream) and natively (`mspp bench --timer wall`: the wall clock with the
# queue drained, on this machine's Vulkan adapter: lavapipe without a GPU). Run after
# `scripts/web.sh build` and `cargo build --release`; prints a markdown table.
# Usage: scripts/web-bench.sh [FRAMES] [LOADS]
set -euo pipefail
cd "$(dirname "$0")/.."
frames="${1:-10}"
loads="${2:-5}"
dist=web/dist
[ -f "$dist/mspp_bg.wasm" ] || { echo "error: build the page first: scripts/web.sh build" >&2; exit 1; }
mspp=target/release/mspp
[ -x "$mspp" ] || { echo "error: build mspp first: cargo build --release" >&2; exit 1; }
port=$((20000 + RANDOM % 20000))
(cd "$dist" && exec python3 -m http.server "$port" --bind 127.0.0.1 >/dev/null 2>&1) &
server=$!
trap 'kill $server 2>/dev/null' EXIT
sleep 1
tmp=$(mktemp -d)
# One page load: its console lines once it has said a line starting with $2 (or an error).
page() {
    rm -rf "$tmp/profile"
    : >"$tmp/log"
    chromium --headless=new --no-sandbox --enable-unsafe-webgpu --use-angle=vulkan \
        --enable-features=Vulkan,VulkanFromANGLE,DefaultANGLEVulkan --enable-logging=stderr --v=0 \
        --no-first-run --disable-background-networking --disable-component-update --disable-sync \
        --disable-quic --window-size=1200,800 --user-data-dir="$tmp/profile" \
        "http://127.0.0.1:$port/$1" 2>"$tmp/log" >/dev/null &
    local pid=$! waited=0
    while [ "$waited" -lt 600 ] && ! grep -q "\"$2\|\"mspp-error" "$tmp/log"; do
        sleep 0.5
        waited=$((waited + 1))
    done
    kill "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
    sed -n 's/.*:CONSOLE[^]]*\] "\(mspp-[^"]*\)".*/\1/p' "$tmp/log"
}
median() { python3 -c 'import sys,statistics as s; v=[float(x) for x in sys.argv[1:]]; print(f"{s.median(v):.1f}")' "$@"; }

wasm=$(stat -c %s "$dist/mspp_bg.wasm")
gz=$(gzip -9 -c "$dist/mspp_bg.wasm" | wc -c)
js=$(stat -c %s "$dist/mspp.js")
echo "module: mspp_bg.wasm $((wasm / 1024)) KiB ($((gz / 1024)) KiB gzipped), mspp.js $((js / 1024)) KiB"

firsts=()
for _ in $(seq "$loads"); do
    l=$(page "" mspp-first-frame-ms | grep mspp-first-frame-ms || true)
    firsts+=("${l#mspp-first-frame-ms: }")
done
echo "first frame of the viewer (1200x800 window, embedded MRI head): $(median "${firsts[@]}") ms after navigation (${firsts[*]})"

echo
echo "| scene | size | browser (SwiftShader WebGPU) ms | native ($($mspp render --stats --size 8x8 --out "$tmp/x.png" | sed -n 's/^adapter: //p')) ms | browser / native |"
echo "|---|---|---|---|---|"
scenes=(
    "view-aligned, 256 slices|method=view-aligned&slices=256&shadows=off|--methods view-aligned --shadows off --slices 256"
    "half-angle, shadows, 256 slices|method=half-angle&slices=256&shadows=on|--methods half-angle --shadows on --slices 256"
    "MSPP m = 4, shadows, 256 slices|method=mspp&spp=4&slices=256&shadows=on|--methods mspp --mspp-variant prefix --spp 4 --shadows on --slices 256"
    "MSPP m = 8, shadows, 256 slices|method=mspp&spp=8&slices=256&shadows=on|--methods mspp --mspp-variant prefix --spp 8 --shadows on --slices 256"
)
for size in 128x128 800x600; do
    for s in "${scenes[@]}"; do
        IFS='|' read -r name link flags <<<"$s"
        l=$(page "?frames=$frames&size=$size&$link" mspp-frame-ms | grep mspp-frame-ms || true)
        [ -n "$l" ] || { echo "error: the page timed nothing for $link" >&2; exit 1; }
        # The first interval includes queueing the stream: dropped.
        ms=$(echo "${l#mspp-frame-ms: }" | tr ',' ' ' | cut -d' ' -f2-)
        b=$(median $ms)
        # shellcheck disable=SC2086
        MSPP_ADAPTER=gpu "$mspp" bench --size "$size" $flags --timer wall --frames "$frames" \
            --rounds 1 --csv "$tmp/n.csv" >/dev/null 2>&1
        n=$(python3 -c 'import csv,sys; r=list(csv.DictReader(open(sys.argv[1]))); print(f"{float(r[-1][\"median_ms\"]):.1f}")' "$tmp/n.csv")
        echo "| $name | $size | $b | $n | $(python3 -c "print(f'{$b/$n:.2f}')") |"
    done
done
rm -rf "$tmp"
