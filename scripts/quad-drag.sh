#!/usr/bin/env bash
# The viewer on the head CT (its DICOM series, shown as a radiologist expects) in an 800x600
# window under Xvfb, dragged with xdotool for about five seconds in the 3D view, once with the
# 3D view alone and once in the 2x2 layout with the three slice views: how often a new picture
# came while dragging, from `--log-frames`. Needs Xvfb and xdotool (scripts/setup.sh).
# Usage: scripts/quad-drag.sh [more view flags]
set -euo pipefail
cd "$(dirname "$0")/.."
ct=../shared/data/formats/cranium_ct_dicom
bin=target/release/mspp
[ -x "$bin" ] || cargo build --release -q
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
disp=:$((60 + RANDOM % 30))
Xvfb "$disp" -screen 0 1024x768x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
sleep 1
echo "device: $($bin render synth:sphere --synth-size 8 --size 8x8 --stats --out /tmp/quad-drag-probe.png | sed -n 's/^adapter: //p')"
for layout in 3d quad; do
  log=$(mktemp)
  DISPLAY=$disp $bin view "$ct" --tf ct-bone --window 800x600 --layout "$layout" \
    --slices 256 --log-frames "$@" 2>"$log" &
  pid=$!
  sleep 12
  # The 3D view: the area right of the panel (3d), or its top-left cell (quad).
  if [ "$layout" = 3d ]; then x=600; y=300; else x=500; y=150; fi
  moves=(mousemove "$x" "$y" mousedown 1)
  for k in $(seq 1 200); do
    moves+=(mousemove $((x + (k % 20) * 4)) $((y + (k % 7) * 3)) sleep 0.025)
  done
  moves+=(mouseup 1)
  DISPLAY=$disp xdotool "${moves[@]}"
  sleep 2
  kill "$pid"
  wait "$pid" 2>/dev/null || true
  # While dragging, frames show "(preview)"; those that drew a new picture spent their UI time
  # rendering it (> 5 ms; the others only repaint egui). Times from the summed gaps; the
  # median interval between pictures.
  grep "(preview)" "$log" | awk -F'[ :,]+' '
    { t += $3; for (i = 1; i <= NF; i++) if ($i == "ui") ui = $(i + 1);
      if (ui > 5) { if (last != "") print t - last; last = t } }' | sort -n > "$log.d"
  n=$(wc -l < "$log.d")
  if [ "$n" -gt 0 ]; then
    m=$(sed -n "$(( (n + 1) / 2 ))p" "$log.d")
    awk -v n="$n" -v m="$m" -v l="$layout" 'BEGIN { printf "layout %s: %d pictures while dragging, median %.1f ms apart (%.1f a second)\n", l, n + 1, m, 1000 / m }'
  else
    echo "layout $layout: no pictures while dragging"
  fi
  rm -f "$log" "$log.d"
done
