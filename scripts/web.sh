#!/usr/bin/env bash
# The viewer in a web browser: builds the wasm module into web/dist (the page is
# web/dist/index.html) and serves it on localhost, printing the URL. `scripts/web.sh build` only
# builds. The wasm-bindgen CLI is installed under target/tools at exactly the version Cargo.lock
# pins (the module and the CLI must agree); nothing global is assumed but cargo and rustup.
# Serving: PORT (default 8000); any link parameter is one of `mspp render`'s options, e.g.
#   http://127.0.0.1:8000/?method=half-angle&slices=256&camera=30,20,3
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-serve}"
target=wasm32-unknown-unknown
if ! rustup target list --installed 2>/dev/null | grep -qx "$target"; then
    rustup target add "$target"
fi
version=$(awk '$0 == "name = \"wasm-bindgen\"" { getline; gsub(/version = |"/, ""); print }' Cargo.lock)
tools="target/tools/wasm-bindgen-$version"
if [ ! -x "$tools/bin/wasm-bindgen" ]; then
    echo "installing wasm-bindgen-cli $version into $tools (once)" >&2
    # No TLS stack: the CLI downloads nothing here. Built at opt-level 1: it runs for a second
    # per build, and compiles in half the time.
    CARGO_PROFILE_RELEASE_OPT_LEVEL=1 CARGO_PROFILE_RELEASE_LTO=false \
        CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16 \
        cargo install wasm-bindgen-cli --version "=$version" --no-default-features --root "$tools" --quiet
fi
cargo build --profile web --bin mspp --target "$target"
rm -rf web/dist && mkdir -p web/dist
"$tools/bin/wasm-bindgen" "target/$target/web/mspp.wasm" --target web --no-typescript \
    --out-dir web/dist --out-name mspp
cp web/index.html web/worker.js web/dist/
size=$(gzip -9 -c web/dist/mspp_bg.wasm | wc -c)
echo "built web/dist: mspp_bg.wasm $(($(stat -c %s web/dist/mspp_bg.wasm) / 1024)) KiB, $((size / 1024)) KiB gzipped" >&2
if [ "$mode" = build ]; then
    exit 0
fi
port="${PORT:-8000}"
echo "http://127.0.0.1:$port/" 
cd web/dist && exec python3 -m http.server "$port" --bind 127.0.0.1
