#!/usr/bin/env bash
# The peer, side by side: installs VTK from PyPI into a virtual environment (target/peer-venv) and
# times its CPU ray caster (unshaded and shaded) and GPU ray caster (shaded, and with volumetric
# shadows) on the shared head CT, framed and lit as the mspp bench below frames it (the README's CT
# example: camera 180,70,2.6, light 220,40, bone TF, 800x600); then times mspp on that frame
# (shadowed MSPP, 256 slices and auto, and unshadowed) in the same run. Pictures and numbers go to
# docs/results/peer/.   scripts/peer.sh [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
frames="${1:-5}"
ct=../shared/data/cranium_ct_256x256x108_uint16.raw
out=docs/results/peer
mkdir -p "$out"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
venv=target/peer-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q vtk numpy pillow
fi
# VTK renders offscreen through EGL (Mesa's llvmpipe where there is no GPU).
VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow "$venv/bin/python" scripts/peer.py "$ct" "$out" \
  --frames "$frames"
cargo build --release -q
scene=(--spacing 0.957,0.957,1.5 --tf ct-bone --camera 180,70,2.6 --light 220,40 --size 800x600)
target/release/mspp bench "$ct" "${scene[@]}" --slices 256,auto --spp 8 --methods mspp \
  --mspp-variant prefix --shadows on,off --frames "$frames" --warmup 1 --rounds 2 \
  --csv "$out/mspp.csv" 2>/dev/null
target/release/mspp render "$ct" "${scene[@]}" --slices 256 --spp 8 --out "$out/mspp-shadows.png"
target/release/mspp render "$ct" "${scene[@]}" --slices 256 --spp 8 --shadows off \
  --out "$out/mspp-unshaded.png"
"$venv/bin/python" - "$out" <<'PY'
import json, sys
from PIL import Image
out = sys.argv[1]
names = ["mspp-unshaded", "mspp-shadows", "vtk-cpu-unshaded", "vtk-cpu-shaded", "vtk-gpu-shaded", "vtk-gpu-shadows"]
ims = [Image.open(f"{out}/{n}.png").convert("RGB") for n in names]
# The head's middle part, side by side.
crops = [im.crop((200, 120, 600, 480)) for im in ims]
w = sum(c.width for c in crops)
sheet = Image.new("RGB", (w, crops[0].height))
x = 0
for c in crops:
    sheet.paste(c, (x, 0))
    x += c.width
sheet.save(f"{out}/side-by-side.png")
rows = json.load(open(f"{out}/peer.json"))["rows"]
csv = open(f"{out}/mspp.csv").read().splitlines()
print("renderer,median_ms")
for r in rows:
    print(f"{r['renderer']},{r['median_ms']}")
for line in csv[1:]:
    f = line.split(",")
    print(f"mspp shadows {f[1]} {f[2]} slices,{float(f[7]):.1f}")
PY
